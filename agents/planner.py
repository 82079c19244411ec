"""Receding-horizon search on environment snapshots: the ``oracle`` and ``planner`` designators.

Both search the same way at every decision:

1. **candidates** (``K = 2 + n_angles·len(radii)``, 16 by default): pursuit's own action, the
   zero action (come to rest at the anchor) and a polar grid in the action box around the
   anchor, ``a = r·(cos θ, sin θ)`` for ``θ = 2πk/n_angles`` and ``r`` in ``radii`` (with
   ``stop_action=True`` the stop component is "go", and a NONE candidate is added); with
   ``candidates="grid"`` pursuit's action is left out (the action set of a discrete policy
   the search labels, :func:`agents.imitation.dagger`);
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
generator are drawn afresh — by default (``sampler="informed"``, :data:`PLANNER_DEFAULTS`)
conditioned on what the robot has seen of the current leg or pause (its length so far, a
walked-back leg being followed by a walk), every motion model getting at least one sample,
weighted by its probability. The scratch env's ``np_random`` (which drives every later leg) is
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

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from agents.base import BaseDesignator, register, validate_action
from agents.heuristic import PursuitDesignator, PursuitParams
from trajext_gym._portable import unit_vectors, weighted_sums
from trajext_gym.envs.leader_follow import EnvState, LeaderFollowEnv

__all__ = ["PLANNER_DEFAULTS", "OracleDesignator", "PlannerDesignator", "PlannerParams"]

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
        sampler: ``planner`` only: ``"plain"`` redraws the leader's current leg from scratch;
            ``"informed"`` conditions it on what was seen of it (the length walked or paused
            so far, a walked-back leg being followed by a walk) and gives every motion model at
            least one sample, weighted by its probability (:meth:`PlannerDesignator.sample_plan`).
        allocation: how the samples beyond one per model are shared (``"proportional"`` to the
            models' probabilities, or ``"equal"``), sampler ``"informed"`` only.
        aggregate: a candidate's score over the samples: ``"mean"``, ``"min"`` or
            ``"mean-std"`` (mean − ``risk_weight`` · standard deviation).
        terminal_penalty, terminal_per_step: charged to a rollout that ends in a terminal step
            (a fixed amount, plus an amount per step left to the time limit).
        candidates: ``"pursuit+grid"`` (pursuit's own action first, then the zero action and the
            grid) or ``"grid"`` (the zero action and the grid only: the candidate set of a
            ``DiscreteWaypoints(n_directions=n_angles, radii=radii, brake=True)`` policy, so the
            search can label a learned one's decisions; pursuit still drives the rollouts).
        snap: ``(n_directions, radii)`` of a ``DiscreteWaypoints`` grid, or None: pursuit's
            candidate is replaced by the nearest point of that grid (its zero action included),
            so that with a grid containing this one's (e.g. ``(16, (0.25, 0.5, 0.75, 1.0))``
            with ``n_angles=8, radii=(0.5, 1.0)``) every decision is exactly one of that
            grid's actions (or BRAKE): the teacher of a discrete policy.
    """

    n_angles: int = 7
    radii: tuple[float, ...] = (0.4, 0.8)
    horizon: int = 8
    gamma: float = 0.95
    samples: int = 3
    respect_time_limit: bool = True
    sampler: str = "plain"
    allocation: str = "proportional"
    aggregate: str = "mean"
    risk_weight: float = 1.0
    terminal_penalty: float = 0.0
    terminal_per_step: float = 0.0
    candidates: str = "pursuit+grid"
    snap: tuple[int, tuple[float, ...]] | None = None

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

        if self.sampler not in ("plain", "informed"):
            raise ValueError(f"PlannerParams.sampler: {self.sampler!r}")
        if self.aggregate not in ("mean", "min", "mean-std"):
            raise ValueError(f"PlannerParams.aggregate: {self.aggregate!r}")
        if self.allocation not in ("proportional", "equal"):
            raise ValueError(f"PlannerParams.allocation: {self.allocation!r}")
        if self.candidates not in ("pursuit+grid", "grid"):
            raise ValueError(f"PlannerParams.candidates: {self.candidates!r}")
        if self.snap is not None:
            try:
                n_dirs, snap_radii = self.snap
                snap = (int(n_dirs), tuple(float(r) for r in snap_radii))
            except (TypeError, ValueError):
                raise ValueError(
                    f"PlannerParams.snap must be (n_directions, radii), got {self.snap!r}"
                ) from None
            if snap[0] < 1 or not snap[1] or not all(0.0 < r <= 1.0 for r in snap[1]):
                raise ValueError(f"PlannerParams.snap: bad grid {self.snap!r}")
            object.__setattr__(self, "snap", snap)

    @property
    def n_candidates(self) -> int:
        """K: pursuit's action (not with ``candidates="grid"``), the zero action and the grid
        (plus NONE with ``stop_action``)."""
        return int(self.candidates == "pursuit+grid") + 1 + self.n_angles * len(self.radii)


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
        dirs = unit_vectors(ang)
        grid = (np.asarray(p.radii)[:, None, None] * dirs[None, :, :]).reshape(-1, 2)
        fixed = np.concatenate((np.zeros((1, 2)), grid), axis=0)  # the zero action, the grid
        if dim == 3:
            fixed = np.concatenate((fixed, -np.ones((fixed.shape[0], 1))), axis=1)
            fixed = np.concatenate((fixed, [[0.0, 0.0, 1.0]]), axis=0)  # NONE
        self._fixed = fixed.astype(np.float32)
        self._snap_points: FloatArray | None = None
        if p.snap is not None:
            n_dirs, snap_radii = p.snap
            th = 2.0 * np.pi * np.arange(n_dirs) / n_dirs
            ring = unit_vectors(th)
            pts = (np.asarray(snap_radii)[:, None, None] * ring[None, :, :]).reshape(-1, 2)
            self._snap_points = np.concatenate((np.zeros((1, 2)), np.clip(pts, -1.0, 1.0)))
        self.last_actions: NDArray[np.float32] = np.zeros((0, dim), np.float32)
        self.last_scores: FloatArray = np.zeros(0)
        self.last_choice = 0
        self.last_weights: FloatArray = np.zeros(0)
        self.last_returns: FloatArray = np.zeros((0, 0))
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
        """The ``K`` candidate actions ``(K, action_dim)``: pursuit's first (not with
        ``candidates="grid"``), then the zero action and the grid (and NONE with
        ``stop_action``)."""
        if self.params.candidates == "grid":
            return self._fixed.copy()
        first = self.pursuit.act(obs)
        if self._snap_points is not None:
            d2 = ((self._snap_points - first[None, :2].astype(np.float64)) ** 2).sum(axis=1)
            first = first.copy()
            first[:2] = self._snap_points[int(np.argmin(d2))]
        return np.concatenate((first[None, :], self._fixed), axis=0)

    def start_states(self, state: EnvState, obs: NDArray[np.floating]) -> list[EnvState]:
        """The states every candidate is rolled out from (subclasses); their weights (summing to
        1) are left in ``last_weights``."""
        raise NotImplementedError

    def observe(self, state: EnvState, obs: NDArray[np.floating]) -> None:
        """Called at every decision, the scratch env restored to the real state (subclasses)."""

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
        self.observe(state, obs)
        ok = np.asarray(sim.check_waypoints(actions).ok, dtype=bool)
        scores = np.full(actions.shape[0], -np.inf)
        options = np.flatnonzero(ok).tolist()
        if not self.config.stop_action and not ok.all():
            options = sorted((*options, int(np.flatnonzero(~ok)[0])))  # the brake (see above)
        if len(options) == 1:
            choice = options[0]
        else:
            starts = self.start_states(state, obs)
            returns = np.array(
                [[self._rollout(s, actions[i], limit) for s in starts] for i in options]
            )
            self.last_returns = returns
            wts = self.last_weights
            agg = self.params.aggregate
            mean = weighted_sums(returns, wts)
            if agg == "mean":
                scores[options] = mean
            elif agg == "min":
                scores[options] = returns.min(axis=1)
            else:
                var = weighted_sums((returns - mean[:, None]) ** 2, wts)
                std = np.sqrt(np.maximum(var, 0.0))
                scores[options] = mean - self.params.risk_weight * std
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
        total, weight, taken = float(reward), 1.0, 1
        act = self.pursuit.act
        while taken < steps and not terminated:
            weight *= gamma
            obs, reward, terminated, _, _ = sim.step(act(obs))
            total += weight * float(reward)
            taken += 1
        if terminated:
            p = self.params
            rest = max(limit - taken, 0) if limit is not None else 0
            total -= weight * (p.terminal_penalty + p.terminal_per_step * rest)
        return total


class OracleDesignator(_SnapshotSearch):
    """**Privileged** receding-horizon search on the true environment state (module docstring).

    Not a policy: its rollouts know the leader's hidden plan and future draws. Use it as an
    upper reference in analyses; never as a training target or a reported result of a method.
    """

    name = "oracle"

    def start_states(self, state: EnvState, obs: NDArray[np.floating]) -> list[EnvState]:
        self.last_weights = np.ones(1)
        return [state]


_SAME_VELOCITY = 1e-3  # [m/s] observed velocities closer than this (per component): one leg
_REVERSE_TOL = 0.35  # [rad] a new leg within this of the previous one's heading + pi: a reversal
_W_TOP = float(np.nextafter(1.0, 0.0))  # a length draw ``w`` giving the longest leg / pause


class _Prescribed(np.random.Generator):
    """A PCG64 generator whose first ``random`` draws are the given values, then its own stream.

    It hands :meth:`Leader.resample <trajext_gym.world.leader.Leader.resample>` chosen values
    for its documented first draws (the model, ``u``, ``w``); every later draw is the bit
    generator's own. A snapshot of an env holding it copies the bit generator only
    (``EnvState``), i.e. a plain generator continuing the same stream.
    """

    def __init__(self, seed: int, head: list[float]) -> None:
        super().__init__(np.random.PCG64(seed))
        self._head = head

    def random(self, size: Any = None, dtype: Any = np.float64, out: Any = None) -> Any:  # type: ignore[override]
        head = self._head
        if not head or out is not None:
            return super().random(size, dtype, out)
        if size is None:
            return head.pop(0)
        n = int(np.prod(size))
        values = [head.pop(0) if head else float(super().random()) for _ in range(n)]
        return np.asarray(values, dtype=dtype).reshape(size)

    @property
    def prescribed_left(self) -> int:
        """Prescribed draws not consumed yet."""
        return len(self._head)


PLANNER_DEFAULTS = PlannerParams(horizon=5, samples=5, sampler="informed")
"""The ``planner``'s default budget (chosen on validation episodes, ``docs/results``): five
informed samples of the leader's future, rollouts of 1 + 5 steps."""


class PlannerDesignator(_SnapshotSearch):
    """Receding-horizon search over sampled leader futures, from the observation (module
    docstring): the leader's hidden state is redrawn in each of ``params.samples`` copies
    (default :data:`PLANNER_DEFAULTS`)."""

    name = "planner"

    def __init__(
        self,
        env: gym.Env,
        params: PlannerParams | None = None,
        pursuit: PursuitParams | None = None,
        seed: int | None = None,
    ) -> None:
        super().__init__(env, params or PLANNER_DEFAULTS, pursuit, seed)
        w = self.config.world_config
        self._cum_models = np.cumsum(w.leader_model_probs).tolist()
        self._forget()

    def _forget(self) -> None:
        self._leader_heading: float | None = None  # (sampler "plain")
        self._heading_seen: float | None = None  # heading of the last leg seen moving [rad]
        self._t_seen: float | None = None  # the last decision time the leader was seen [s]
        self._visible = False
        self._moving = False
        self._position = np.zeros(2)
        # the moving leg seen now: velocity, first seen (time, position), the last time the
        # leader was seen before (the leg began in (t_before, t_first]), kind "walk"/"reverse"
        self._leg: tuple[tuple[float, float], float, FloatArray, float | None, str] | None = None
        self._stand: tuple[float, float | None] | None = None  # standing since (t, t_before)

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self._forget()

    def observed_leader(self, obs: NDArray[np.floating]) -> tuple[FloatArray, FloatArray]:
        """The leader's position [m] and velocity [m/s] in the world frame as the observation
        gives them (the last seen ones when it is out of sight), using the robot's own pose.

        Call with the scratch env restored to the real state (the robot's pose is read there).
        """
        sim = self.scratch()
        d = self.codec.decode(obs)
        h = sim.heading
        c, s = math.cos(h), math.sin(h)
        (px, py), (vx, vy) = d["leader_position"].tolist(), d["leader_velocity"].tolist()
        rx, ry = sim.robot_position.tolist()
        position = np.array((rx + (c * px - s * py), ry + (s * px + c * py)))
        velocity = np.array((c * vx - s * vy, s * vx + c * vy))
        return position, velocity

    def observe(self, state: EnvState, obs: NDArray[np.floating]) -> None:
        """Track the leader's current leg (or pause) through the observations.

        Called at every decision with the scratch env restored to the real state. A leg is
        recognised by its velocity (constant along a leg; the same velocity after a wait for
        the robot is the same leg resumed); a new leg heading back (within 0.35 rad of the
        last heading + pi) is a reversal's leg walked back.
        """
        t = float(state.t)
        t_before = self._t_seen
        self._visible = bool(self.codec.decode(obs)["leader_visible"][0] > 0.5)
        if not self._visible:
            return  # (the observation repeats the last seen values: nothing new)
        self._t_seen = t
        position, velocity = self.observed_leader(obs)
        self._position = position
        vx, vy = velocity.tolist()
        self._moving = math.hypot(vx, vy) > 1e-6  # (a standing leader's velocity is exactly 0)
        if not self._moving:
            if self._stand is None:
                self._stand = (t, t_before)
            return
        self._stand = None
        leg = self._leg
        if (
            leg is not None
            and abs(leg[0][0] - vx) <= _SAME_VELOCITY
            and abs(leg[0][1] - vy) <= _SAME_VELOCITY
        ):
            return
        heading = math.atan2(vy, vx)
        kind = "walk"
        if self._heading_seen is not None:
            turn = (heading - self._heading_seen) % (2.0 * math.pi)
            if abs(turn - math.pi) <= _REVERSE_TOL:
                kind = "reverse"
        self._heading_seen = heading
        self._leg = ((vx, vy), t, position.copy(), t_before, kind)

    def sample_plan(self, state: EnvState) -> list[tuple[list[float], float]]:
        """Per sample: the prescribed first draws of its :meth:`Leader.resample` and its weight.

        Call after :meth:`observe` of the decision.
        """
        S = self.params.samples
        rng = self.rng
        w = self.config.world_config
        per_leg = w.leader_mix == "per_leg"
        t = float(state.t)
        # what is known of the current leg (or pause): elapsed part, its bounds, its kind
        lengths: tuple[float, float] | None = None
        elapsed = gap = 0.0
        walk_only = False
        if not self._visible:
            pass  # (nothing known of the leader's leg now)
        elif self._moving and self._leg is not None:
            (vx, vy), t_first, p_first, t_before, kind = self._leg
            if t_before is not None or t_first == 0.0:  # (else: when it began is unknown)
                speed = math.hypot(vx, vy)
                elapsed = float(np.hypot(*(self._position - p_first)))
                gap = speed * (t_first - t_before) if t_before is not None else 0.0
                lengths = w.leader_reverse_length if kind == "reverse" else w.leader_leg_length
                walk_only = kind == "reverse" and per_leg
        elif not self._moving and self._stand is not None:
            t_first, t_before = self._stand
            if t_before is not None or t_first == 0.0:
                elapsed = t - t_first
                gap = (t_first - t_before) if t_before is not None else 0.0
                lengths = w.leader_pause
        # model strata: (u0 interval, probability) of every model that can come
        cum = [0.0, *self._cum_models]
        cum[-1] = 1.0
        strata = [(cum[k], cum[k + 1]) for k in range(len(cum) - 1) if cum[k + 1] > cum[k]]
        if walk_only:
            strata = strata[:1]
        probs = [hi - lo for lo, hi in strata]
        if S < len(strata):  # fewer samples than models: one stratum of width 1/S each
            strata = [(k / S, (k + 1) / S) for k in range(S)]
            probs, counts = [1.0] * S, [1] * S
        else:
            counts = [1] * len(strata)
            for j in range(S - len(strata)):
                if self.params.allocation == "equal":  # the rarer models first
                    order = sorted(range(len(strata)), key=lambda i: probs[i])
                    k = order[j % len(strata)]
                else:
                    k = max(range(len(strata)), key=lambda i: probs[i] / counts[i])
                counts[k] += 1
        plan: list[tuple[list[float], float]] = []
        for (lo, hi), prob, n in zip(strata, probs, counts, strict=True):
            order = rng.permutation(n)
            for k in range(n):
                u0 = lo + (hi - lo) * (k + float(rng.random())) / n
                head = [u0]
                v = (int(order[k]) + float(rng.random())) / n
                if lengths is not None:
                    a = elapsed + gap * float(rng.random())
                    l_lo, l_hi = lengths
                    if a < l_hi:
                        start = max(l_lo, a)
                        rest = start + v * (l_hi - start) - a
                        d_lo, d_hi = w.leader_leg_length if self._moving else w.leader_pause
                        top = d_lo + (d_hi - d_lo) * _W_TOP
                        head += [min(rest / top, _W_TOP), _W_TOP]
                plan.append((head, prob / n))
        return plan

    def start_states(self, state: EnvState, obs: NDArray[np.floating]) -> list[EnvState]:
        sim = self.scratch()  # (act restored it to ``state``: the robot's pose is read there)
        position, velocity = self.observed_leader(obs)
        vx, vy = velocity.tolist()
        if math.hypot(vx, vy) > 1e-6:  # (a standing leader's observed velocity is exactly 0)
            self._leader_heading = math.atan2(vy, vx)
        heading = self._leader_heading if self.params.sampler == "plain" else self._heading_seen
        out = []
        seeds = self.rng.integers(0, 2**63 - 1, size=self.params.samples).tolist()
        if self.params.sampler == "plain":
            plan: list[tuple[list[float], float]] = [([], 1.0)] * len(seeds)
        else:
            plan = self.sample_plan(state)
        weights = []
        for seed, (head, weight) in zip(seeds, plan, strict=True):
            sim.set_state(state)
            g: np.random.Generator = (
                _Prescribed(seed, list(head)) if head else np.random.default_rng(seed)
            )
            sim.np_random = g  # the env passes it to the leader at every step
            sim.world.resample_leader(position, velocity, g, heading=heading)
            if isinstance(g, _Prescribed) and g.prescribed_left:
                raise RuntimeError("Leader.resample no longer draws model, u, w first")
            out.append(sim.get_state())
            weights.append(weight)
        w = np.asarray(weights)
        self.last_weights = w / w.sum()
        return out


def _factory(cls: type[_SnapshotSearch]) -> Any:
    def make(
        env: gym.Env,
        *,
        seed: int | None = None,
        params: PlannerParams | dict[str, Any] | None = None,
        pursuit: PursuitParams | None = None,
    ) -> _SnapshotSearch:
        if isinstance(params, dict):  # (e.g. from a YAML preset; defaults: the class's own)
            base = PLANNER_DEFAULTS if cls is PlannerDesignator else PlannerParams()
            unknown = sorted(set(params) - set(PlannerParams.__dataclass_fields__))
            if unknown:
                raise ValueError(f"{cls.name}: unknown PlannerParams keys {unknown}")
            params = dataclasses.replace(base, **params)
        return cls(env, params, pursuit, seed)

    return make


register("oracle")(_factory(OracleDesignator))
register("planner")(_factory(PlannerDesignator))
