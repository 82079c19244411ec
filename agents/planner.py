"""Receding-horizon search on environment snapshots: the ``oracle`` and ``planner`` designators.

Both search the same way at every decision:

1. **candidates** (``K = 2 + n_angles·len(radii)``, 16 by default): pursuit's own action, the
   zero action (come to rest at the anchor) and a polar grid in the action box around the
   anchor, ``a = r·(cos θ, sin θ)`` for ``θ = 2πk/n_angles`` and ``r`` in ``radii`` (with
   ``stop_action=True`` the stop component is "go", and a NONE candidate is added);
2. **prefilter**: one batched ``check_waypoints`` (the what-if query) tells which candidates
   the environment would accept; the accepted ones are rolled out, and with them *one* rejected
   candidate (the first) standing for the brake: a rejected waypoint is Algorithm 1's STOP, the
   robot drives to its stop point and restarts from rest, where every direction is reachable
   (pursuit's way of turning back). Every rejected waypoint leads to the same next state but for
   the observation's ``prev_action``, which pursuit does not read, so one stands for all. With
   ``stop_action=True`` the NONE candidate brakes without the rejection penalty and no rejected
   one is rolled out. A single option left (e.g. nothing accepted) is taken without rollouts;
3. **rollouts**: each accepted candidate is scored in a private *scratch* env (built once with the
   same config, no wrappers): restore a start state (``set_state``), step the candidate, then let
   ``pursuit`` drive for ``horizon`` more steps (fewer when a terminal step or the real episode's
   time limit comes first); the score is the discounted sum of the env's own rewards. The best
   score wins (ties: the earlier candidate, so pursuit's own action first).

The real env is used only through ``env.unwrapped.get_state()`` and the observation: the what-if
query runs on the scratch env restored to the real state (the same answer), and no rollout ever
touches the real env or its ``np_random``.

``oracle`` — **privileged, for analysis only; never train on it or report it as a policy.** Its
start state is the real snapshot itself, so its rollouts know the leader's hidden plan (the rest
of its current leg, its pauses and reversals, its future random draws): the upper reference of
what designating waypoints can achieve with this search budget.

``planner`` — the same search with the leader's future *sampled* from its model given only what
the robot observes. For each of ``samples`` start states the scratch env is restored to the real
snapshot and then the leader's hidden state is redrawn (:meth:`World.resample_leader
<trajext_gym.world.world.World.resample_leader>`): it is put at the observed position and
velocity — the last seen ones, read from the observation, when it is out of sight — and the rest
of its current leg, what follows it, the pause and yield timers, its motion model and its
generator are drawn afresh. The scratch env's ``np_random`` (which drives every later leg) is
replaced by the same fresh generator, so nothing of the real generator's future leaks in. A
standing leader walks on turning from the last heading the robot saw it walk. Each candidate's
score is the mean over the samples, the same samples for every candidate (common random
numbers). The samples come from the designator's own generator: ``reset(seed)`` reseeds it, so
a run is repeatable. What the planner still takes from the simulator is what the what-if query
already assumes known: the obstacle map, the robot's own state and dynamics.

Both are deterministic given the seed (the oracle does not use it). After each call,
``last_scores`` (``-inf`` for rejected candidates), ``last_choice``, ``last_actions``,
``last_ms`` and the running ``decisions``/``rollouts``/``total_ms`` describe the decision.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from agents.base import BaseDesignator, register, validate_action
from agents.heuristic import PursuitDesignator, PursuitParams
from trajext_gym.envs.leader_follow import EnvState, LeaderFollowEnv

__all__ = ["OracleDesignator", "PlannerDesignator", "PlannerParams"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PlannerParams:
    """Budget of :class:`OracleDesignator` and :class:`PlannerDesignator`.

    Attributes:
        n_angles: directions of the polar candidate grid in the action box.
        radii: radii of the grid, as fractions of the action box (0 < r <= 1).
        horizon: pursuit steps after the candidate's own step in each rollout (0: score the
            candidate's step alone).
        gamma: discount per step (0 < gamma <= 1).
        samples: sampled leader futures per decision (``planner`` only; ``oracle`` has one, the
            true one).
        respect_time_limit: stop the rollouts at the real episode's time limit
            (``env.spec.max_episode_steps``), after which no reward comes.
    """

    n_angles: int = 7
    radii: tuple[float, ...] = (0.4, 0.8)
    horizon: int = 8
    gamma: float = 0.95
    samples: int = 3
    respect_time_limit: bool = True

    def __post_init__(self) -> None:
        for name, minimum in (("n_angles", 1), ("horizon", 0), ("samples", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
                raise ValueError(f"PlannerParams.{name} must be an int >= {minimum}, got {value!r}")
        radii = tuple(self.radii)
        if not radii or not all(
            isinstance(r, (int, float)) and math.isfinite(r) and 0.0 < r <= 1.0 for r in radii
        ):
            raise ValueError(f"PlannerParams.radii must be in (0, 1], got {self.radii!r}")
        object.__setattr__(self, "radii", tuple(float(r) for r in radii))
        if not (isinstance(self.gamma, (int, float)) and 0.0 < self.gamma <= 1.0):
            raise ValueError(f"PlannerParams.gamma must be in (0, 1], got {self.gamma!r}")
        if not isinstance(self.respect_time_limit, bool):
            raise ValueError(
                f"PlannerParams.respect_time_limit must be a bool, got {self.respect_time_limit!r}"
            )

    @property
    def n_candidates(self) -> int:
        """K: pursuit's action, the zero action and the grid (plus NONE with ``stop_action``)."""
        return 2 + self.n_angles * len(self.radii)


class _SnapshotSearch(BaseDesignator):
    """The search shared by ``oracle`` and ``planner``; subclasses pick the start states."""

    uses_env = True

    def __init__(
        self,
        env: gym.Env,
        params: PlannerParams | None = None,
        pursuit: PursuitParams | None = None,
        seed: int | None = None,
    ) -> None:
        super().__init__(env.action_space)
        base = env.unwrapped
        if not isinstance(base, LeaderFollowEnv):
            raise ValueError(
                f"{self.name} needs a TrajExt leader-follow env, got {type(base).__name__}"
            )
        self.params = params or PlannerParams()
        self.pursuit = PursuitDesignator(env, pursuit)
        self.codec = self.pursuit.codec
        self.config = base.config
        self._scratch: LeaderFollowEnv | None = None
        self.rng = np.random.default_rng(seed)
        dim = self.config.action_dim
        p = self.params
        ang = 2.0 * np.pi * np.arange(p.n_angles) / p.n_angles
        dirs = np.stack((np.cos(ang), np.sin(ang)), axis=1)
        grid = (np.asarray(p.radii)[:, None, None] * dirs[None, :, :]).reshape(-1, 2)
        fixed = np.concatenate((np.zeros((1, 2)), grid), axis=0)  # the zero action, the grid
        if dim == 3:
            fixed = np.concatenate((fixed, -np.ones((fixed.shape[0], 1))), axis=1)
            fixed = np.concatenate((fixed, [[0.0, 0.0, 1.0]]), axis=0)  # NONE
        self._fixed = fixed.astype(np.float32)
        self.last_actions: NDArray[np.float32] = np.zeros((0, dim), np.float32)
        self.last_scores: FloatArray = np.zeros(0)
        self.last_choice = 0
        self.last_ms = 0.0
        self.decisions = 0
        self.rollouts = 0
        self.total_ms = 0.0

    # -- bookkeeping --------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """New episode; ``seed`` reseeds the designator's own generator (planner's samples)."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)

    @property
    def ms_per_decision(self) -> float:
        """Mean wall-clock time of a decision so far [ms]."""
        return self.total_ms / self.decisions if self.decisions else 0.0

    def scratch(self) -> LeaderFollowEnv:
        """The private env the rollouts run in (same config as the real env, no wrappers)."""
        if self._scratch is None:
            self._scratch = LeaderFollowEnv(config=self.config)
        return self._scratch

    # -- the search -----------------------------------------------------------------------------
    def candidates(self, obs: NDArray[np.floating]) -> NDArray[np.float32]:
        """The ``K`` candidate actions ``(K, action_dim)``: pursuit's first, then the zero
        action and the grid (and NONE with ``stop_action``)."""
        first = self.pursuit.act(obs)
        return np.concatenate((first[None, :], self._fixed), axis=0)

    def start_states(self, state: EnvState, obs: NDArray[np.floating]) -> list[EnvState]:
        """The states every candidate is rolled out from (subclasses)."""
        raise NotImplementedError

    def act(self, obs: NDArray[np.floating], env: gym.Env | None = None) -> NDArray[np.float32]:
        real = self._require_env(env)
        t_start = time.perf_counter()
        base: Any = real.unwrapped
        if base.config != self.config:
            raise ValueError(f"{self.name} was built for another env config")
        state: EnvState = base.get_state()
        limit = None
        spec = getattr(real, "spec", None)
        if self.params.respect_time_limit and spec is not None and spec.max_episode_steps:
            limit = int(spec.max_episode_steps) - state.steps
        actions = self.candidates(obs)
        sim = self.scratch()
        sim.set_state(state)
        ok = np.asarray(sim.check_waypoints(actions).ok, dtype=bool)
        scores = np.full(actions.shape[0], -np.inf)
        options = np.flatnonzero(ok).tolist()
        if not self.config.stop_action and not ok.all():
            options = sorted((*options, int(np.flatnonzero(~ok)[0])))  # the brake (see above)
        if len(options) == 1:
            choice = options[0]
        else:
            starts = self.start_states(state, obs)
            for i in options:
                scores[i] = sum(self._rollout(s, actions[i], limit) for s in starts) / len(starts)
            choice = options[int(np.argmax(scores[options]))]
        self.last_actions, self.last_scores, self.last_choice = actions, scores, choice
        ms = 1e3 * (time.perf_counter() - t_start)
        self.last_ms = ms
        self.total_ms += ms
        self.decisions += 1
        return validate_action(actions[choice], self.action_space)

    def _rollout(self, start: EnvState, action: NDArray[np.float32], limit: int | None) -> float:
        """Discounted return of ``action`` then ``horizon`` pursuit steps from ``start``."""
        sim = self.scratch()
        sim.set_state(start)
        self.rollouts += 1
        steps = 1 + self.params.horizon
        if limit is not None:
            steps = max(1, min(steps, limit))
        gamma = self.params.gamma
        obs, reward, terminated, _, _ = sim.step(action)
        total, weight = float(reward), 1.0
        act = self.pursuit.act
        for _ in range(steps - 1):
            if terminated:
                break
            weight *= gamma
            obs, reward, terminated, _, _ = sim.step(act(obs))
            total += weight * float(reward)
        return total


class OracleDesignator(_SnapshotSearch):
    """**Privileged** receding-horizon search on the true environment state (module docstring).

    Not a policy: its rollouts know the leader's hidden plan and future draws. Use it as an
    upper reference in analyses; never as a training target or a reported result of a method.
    """

    name = "oracle"

    def start_states(self, state: EnvState, obs: NDArray[np.floating]) -> list[EnvState]:
        return [state]


class PlannerDesignator(_SnapshotSearch):
    """Receding-horizon search over sampled leader futures, from the observation (module
    docstring): the leader's hidden state is redrawn in each of ``params.samples`` copies."""

    name = "planner"

    def __init__(
        self,
        env: gym.Env,
        params: PlannerParams | None = None,
        pursuit: PursuitParams | None = None,
        seed: int | None = None,
    ) -> None:
        super().__init__(env, params, pursuit, seed)
        self._leader_heading: float | None = None

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self._leader_heading = None

    def observed_leader(self, obs: NDArray[np.floating]) -> tuple[FloatArray, FloatArray]:
        """The leader's position [m] and velocity [m/s] in the world frame as the observation
        gives them (the last seen ones when it is out of sight), using the robot's own pose.

        Call with the scratch env restored to the real state (the robot's pose is read there).
        """
        sim = self.scratch()
        d = self.codec.decode(obs)
        h = sim.heading
        c, s = math.cos(h), math.sin(h)
        rot = np.array(((c, -s), (s, c)))
        position = sim.robot_position + rot @ d["leader_position"]
        velocity = rot @ d["leader_velocity"]
        return position, velocity

    def start_states(self, state: EnvState, obs: NDArray[np.floating]) -> list[EnvState]:
        sim = self.scratch()  # (act restored it to ``state``: the robot's pose is read there)
        position, velocity = self.observed_leader(obs)
        vx, vy = velocity.tolist()
        if math.hypot(vx, vy) > 1e-6:  # (a standing leader's observed velocity is exactly 0)
            self._leader_heading = math.atan2(vy, vx)
        out = []
        for seed in self.rng.integers(0, 2**63 - 1, size=self.params.samples).tolist():
            sim.set_state(state)
            g = np.random.default_rng(seed)
            sim.np_random = g  # the env passes it to the leader at every step
            sim.world.resample_leader(position, velocity, g, heading=self._leader_heading)
            out.append(sim.get_state())
        return out


def _factory(cls: type[_SnapshotSearch]) -> Any:
    def make(
        env: gym.Env,
        *,
        seed: int | None = None,
        params: PlannerParams | None = None,
        pursuit: PursuitParams | None = None,
    ) -> _SnapshotSearch:
        return cls(env, params, pursuit, seed)

    return make


register("oracle")(_factory(OracleDesignator))
register("planner")(_factory(PlannerDesignator))
