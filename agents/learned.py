"""Learned designators: a thin adapter from a Stable-Baselines3 policy to :class:`Designator`.

:func:`load_policy` reads a model bundle written by ``train.py`` (``agents.bundle``: the model,
its ``VecNormalize`` statistics if any, and a manifest saying which algorithm and which
training-time wrappers made it), checks that the env matches what the policy was trained for,
and returns an :class:`SB3Designator` that reproduces the training-time action pipeline: a plain
policy, a residual on an observation-only heuristic (:class:`ResidualActionWrapper`), or a
masked discrete choice over the waypoint grid (``trajext_gym.envs.wrappers.DiscreteWaypoints``),
a continuous BRAKE-or-GO action mapped into the accepted waypoints (``PolarWaypoints``),
with, when the bundle has one, a learned shield that takes the grid's BRAKE index when its risk
model says contact is near (``agents.shield``). The policy sees the observation only; a discrete
policy's mask comes from the env's what-if check.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from agents._kernels import residual_clip
from agents.base import BaseDesignator
from trajext_gym.envs.wrappers import DiscreteWaypoints, PolarWaypoints

__all__ = [
    "ALGORITHMS",
    "RejectionPenaltyWrapper",
    "ResidualActionWrapper",
    "ResidualWaypointChoice",
    "SB3Designator",
    "TrainingWrapper",
    "algorithm_class",
    "discrete_wrapper",
    "load_policy",
]

ALGORITHMS: dict[str, tuple[str, str]] = {
    "ppo": ("stable_baselines3", "PPO"),
    "sac": ("stable_baselines3", "SAC"),
    "maskable_ppo": ("sb3_contrib", "MaskablePPO"),
    "fitted_q": ("agents.fitted_q", "FittedQ"),
    "safety_critic": ("agents.safety_critic", "SafetyCritic"),
}
"""``--algo`` name → (module, class) of the Stable-Baselines3 / sb3-contrib algorithm."""


def algorithm_class(name: str) -> type[BaseAlgorithm]:
    """The SB3 class of algorithm ``name`` (:data:`ALGORITHMS`); ``ValueError`` if unknown."""
    import importlib

    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; known: {sorted(ALGORITHMS)}")
    module, cls = ALGORITHMS[name]
    return getattr(importlib.import_module(module), cls)  # type: ignore[no-any-return]


class ResidualActionWrapper(gym.ActionWrapper):
    """Residual policy learning: the agent's action corrects a base designator's action.

    ``executed = clip(base(obs) + scale · agent_action, -1, 1)`` where ``base`` is an
    observation-only designator (``pursuit`` by default; it never uses the what-if query), so a
    policy trained through this wrapper still sees the observation only. With ``scale`` in
    action units; the zero agent action reproduces the base designator exactly.

    Args:
        env: the environment.
        base: registered name of an observation-only designator.
        scale: weight of the agent's action (> 0).
    """

    def __init__(self, env: gym.Env, base: str = "pursuit", scale: float = 0.5) -> None:
        super().__init__(env)
        from agents.base import make_designator

        if not scale > 0:
            raise ValueError(f"residual scale must be > 0, got {scale}")
        self.base = make_designator(base, env)
        if self.base.uses_env:
            raise ValueError(f"residual base {base!r} uses the what-if query; need obs-only")
        self.scale = float(scale)
        if not isinstance(env.action_space, gym.spaces.Box):
            raise ValueError(f"residual wrapper needs a Box action space, got {env.action_space}")
        self._box: gym.spaces.Box = env.action_space
        self._obs: NDArray[np.floating] | None = None

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.base.reset(seed=kwargs.get("seed"))
        self._obs = obs
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(self.action(action))
        self._obs = obs
        return obs, reward, terminated, truncated, info

    def action(self, action: Any) -> NDArray[np.float32]:
        if self._obs is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        return combine_residual(self.base(self._obs), action, self.scale, self._box)


def discrete_wrapper(env: gym.Env, **settings: Any) -> Any:
    """The masked discrete action wrapper a ``discrete`` preset block describes: with a ``base``
    key, :class:`ResidualWaypointChoice` around that designator's waypoint, else the fixed grid
    ``trajext_gym.envs.wrappers.DiscreteWaypoints``."""
    if "base" in settings:
        return ResidualWaypointChoice(env, **settings)
    return DiscreteWaypoints(env, **settings)


class ResidualWaypointChoice(DiscreteWaypoints):
    """Masked choice among corrections of an observation-only designator's waypoint.

    Like ``DiscreteWaypoints`` (index 0 = NONE, an action mask from one batched what-if
    check), but the candidates follow the base designator: index 1 is the base's own action
    (``pursuit`` by default), index ``2 + i·n_directions + j`` is ``clip(base + radii[i] ·
    (cos θ_j, sin θ_j))`` in action units. The corrections and NONE are masked by the env's
    what-if check; the base's own action is never masked, even when the env would reject it:
    with the 2-D action a rejected waypoint is Algorithm 1's STOP, the only way to brake and
    restart from rest in any direction, and pursuit relies on it (masking it out measured 130
    → 35 mean return over 100 episodes). So a policy that always picks index 1 *is* the base
    designator, and what RL learns is when a feasible correction or NONE beats it. The base
    sees the observation only, like the policy.

    Args:
        env: a TrajExt environment (as for ``DiscreteWaypoints``).
        base: registered name of an observation-only designator.
        n_directions, radii, include_none: the correction grid (radii in action units).
    """

    def __init__(
        self,
        env: gym.Env,
        base: str = "pursuit",
        n_directions: int = 8,
        radii: Any = (0.2, 0.5),
        include_none: bool = True,
    ) -> None:
        from agents.base import make_designator

        self.base = make_designator(base, env)
        if self.base.uses_env:
            raise ValueError(f"discrete base {base!r} uses the what-if query; need obs-only")
        # (recorded before DiscreteWaypoints.__init__: the first recording is the one kept)
        gym.utils.RecordConstructorArgs.__init__(
            self, base=base, n_directions=n_directions, radii=radii, include_none=include_none
        )
        super().__init__(env, n_directions=n_directions, radii=radii, include_none=include_none)
        self.base_name = base
        fixed = self._grid64
        start = 1 if self.include_none else 0
        dim = fixed.shape[1]
        zero = np.zeros((1, dim))
        if self.stop_action:
            zero[0, 2] = -1.0
        self._head = fixed[:start].copy()  # NONE (fixed)
        self._offsets = np.concatenate((zero, fixed[start:]), axis=0)  # base + 0, rings
        self._set_grid(np.concatenate((self._head, self._offsets), axis=0))
        self.action_space = gym.spaces.Discrete(self._grid.shape[0])

    def _set_grid(self, grid: NDArray[np.float64]) -> None:
        self._grid64 = grid
        self._grid = grid.astype(np.float32)
        self._grid.setflags(write=False)
        self._mask = None

    @property
    def base_index(self) -> int:
        """Index of the base designator's own action (1, or 0 with ``include_none=False``)."""
        return 1 if self.include_none else 0

    def _compute_mask(self, base: Any) -> NDArray[np.bool_]:
        ok = super()._compute_mask(base)
        ok[self.base_index] = True  # the base's waypoint is always allowed (see the docstring)
        return ok

    def observe(self, obs: NDArray[np.floating]) -> None:
        """Centre the corrections on the base designator's action for ``obs``."""
        a = np.asarray(self.base(obs), dtype=np.float64)
        rows = self._offsets.copy()
        rows[:, :2] = np.clip(a[None, :2] + rows[:, :2], -1.0, 1.0)
        self._set_grid(np.concatenate((self._head, rows), axis=0))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        self.base.reset(seed=seed)
        return super().reset(seed=seed, options=options)

    def __repr__(self) -> str:
        return f"<ResidualWaypointChoice(base={self.base_name!r}, radii={self.radii}){self.env}>"


class RejectionPenaltyWrapper(gym.Wrapper):
    """Training-only reward shaping: subtract ``penalty`` on every step whose waypoint was rejected.

    Reads ``info["restriction_failed"]`` (TrajExt environments). Unlike the environment's own
    ``reward.rejection`` weight it is not bounded by ``reward.alive`` (the environment validates
    ``alive >= rejection + stop + smoothness``), so a rejection can be made dearer without also
    inflating the per-step bonus. Evaluation (``evaluate.py``) never applies it.

    Args:
        env: a TrajExt environment.
        penalty: extra reward subtracted per rejected waypoint (>= 0).
    """

    def __init__(self, env: gym.Env, penalty: float) -> None:
        super().__init__(env)
        if not penalty >= 0:
            raise ValueError(f"rejection penalty must be >= 0, got {penalty}")
        self.penalty = float(penalty)

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        if info.get("restriction_failed", False):
            reward = float(reward) - self.penalty
        return obs, reward, terminated, truncated, info


class TrainingWrapper:
    """``make_vec_env`` ``wrapper_class`` of ``train.py``: the training-time wrappers of a run.

    ``TrainingWrapper(residual=..., discrete=..., rejection_penalty=x, polar=...)(env)``
    applies, inside out: :class:`ResidualActionWrapper` (``residual={base, scale}``), the masked
    discrete grid (``discrete={n_directions, radii, include_none, brake}``,
    ``trajext_gym.envs.wrappers.DiscreteWaypoints``) or the continuous BRAKE-or-GO action
    (``polar={n_directions, radii}``, ``trajext_gym.envs.wrappers.PolarWaypoints``), then
    :class:`RejectionPenaltyWrapper` when ``rejection_penalty > 0`` (outermost, so the shaping
    sees the executed action's outcome). The three action wrappers exclude each other. A bundle's manifest stores these settings; :func:`load_policy` reapplies them.
    """

    def __init__(
        self,
        residual: dict[str, Any] | None = None,
        rejection_penalty: float = 0.0,
        discrete: dict[str, Any] | None = None,
        polar: dict[str, Any] | None = None,
    ) -> None:
        if sum(bool(x) for x in (residual, discrete, polar)) > 1:
            raise ValueError("residual, discrete and polar exclude each other")
        self.residual = dict(residual) if residual else None
        self.discrete = dict(discrete) if discrete else None
        self.polar = dict(polar) if polar else None
        self.rejection_penalty = float(rejection_penalty)

    def __call__(self, env: gym.Env) -> gym.Env:
        if self.residual is not None:
            env = ResidualActionWrapper(env, **self.residual)
        if self.discrete is not None:
            env = discrete_wrapper(env, **self.discrete)
        if self.polar is not None:
            env = PolarWaypoints(env, **self.polar)
        if self.rejection_penalty > 0:
            env = RejectionPenaltyWrapper(env, self.rejection_penalty)
        return env


def combine_residual(
    base_action: NDArray[np.floating],
    correction: Any,
    scale: float,
    space: gym.spaces.Box,
) -> NDArray[np.float32]:
    """``clip(base + scale · correction)`` into ``space`` (float32): the sum in float64, for
    one action ``(d,)`` or rows ``(N, d)`` (shapes broadcast), in one compiled call
    (:func:`agents._kernels.residual_clip`)."""
    b, c = np.asarray(base_action), np.asarray(correction)
    if b.shape != c.shape:
        b, c = (np.array(x) for x in np.broadcast_arrays(b, c))
    d = space.shape[0]
    out = np.empty(b.shape, dtype=np.float32)
    if b.ndim == 2:
        residual_clip(b, c, float(scale), space.low, space.high, out)
    else:
        rows = (-1, d)
        residual_clip(
            b.reshape(rows), c.reshape(rows), float(scale), space.low, space.high, out.reshape(rows)
        )
    return out


class SB3Designator(BaseDesignator):
    """Wrap an SB3 model (``.predict``) as a designator, with its training-time action pipeline.

    Args:
        model: a loaded SB3 algorithm whose observation space is the env's.
        env: the environment the designator acts in.
        vecnormalize: observation statistics used in training, or None; they are frozen
            (``training=False``) and rewards are not normalised.
        residual: ``{"base": name, "scale": s}`` when the policy was trained as a residual on an
            observation-only designator (:class:`ResidualActionWrapper`).
        discrete: the ``DiscreteWaypoints`` settings when the policy chooses among a masked grid
            of waypoints (the mask is the env's batched what-if check, as in training).
        polar: the ``PolarWaypoints`` settings when the policy's continuous action is BRAKE or a
            GO mapped into the accepted waypoints (the env's what-if check, as in training).
        shield: a risk model (``agents.safety_critic.RiskModel``) and its threshold: when the
            predicted risk of the raw observation exceeds the threshold, the designator brakes
            instead of asking the policy (``agents.shield``): the grid's BRAKE index (the grid
            needs ``brake=True``) or the polar action's brake.
        deterministic: act with the policy's mode instead of sampling.
        name: the designator's table name.
    """

    def __init__(
        self,
        model: BaseAlgorithm,
        env: gym.Env,
        vecnormalize: VecNormalize | None = None,
        *,
        deterministic: bool = True,
        name: str = "ppo",
        residual: dict[str, Any] | None = None,
        discrete: dict[str, Any] | None = None,
        shield: tuple[Any, float] | None = None,
        polar: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(env.action_space)
        self.polar = PolarWaypoints(env, **polar) if polar else None
        self.residual_base: Any = None
        self.residual_scale = 0.0
        self.grid: Any = None
        if residual:
            from agents.base import make_designator

            self.residual_base = make_designator(residual.get("base", "pursuit"), env)
            self.residual_scale = float(residual.get("scale", 0.5))
        if discrete:
            self.grid = discrete_wrapper(env, **discrete)
        if (
            shield is not None
            and self.polar is None
            and getattr(self.grid, "brake_index", None) is None
        ):
            raise ValueError(
                "a shield needs a BRAKE of the policy's own: a discrete grid with brake=True or "
                "a polar action"
            )
        self.shield = shield
        if vecnormalize is not None:
            vecnormalize.training = False
            vecnormalize.norm_reward = False
        self.uses_env = self.grid is not None or self.polar is not None
        self.model = model
        self.vecnormalize = vecnormalize
        self.deterministic = deterministic
        self.name = name

    def act(self, obs: NDArray[np.floating], env: gym.Env | None = None) -> NDArray[np.float32]:
        """The policy's action for ``obs`` in the env's action space."""
        x = np.asarray(obs, dtype=np.float32)[None, :]
        if self.vecnormalize is not None:
            x = np.asarray(self.vecnormalize.normalize_obs(x), dtype=np.float32)
        if self.grid is not None:
            self.grid.observe(obs)
            masks = self.grid.masks_for(self._require_env(env))
            if self.shield is not None and self.shield[0].risk(obs)[0] > self.shield[1]:
                i = int(self.grid.brake_index)
            else:
                index, _ = self.model.predict(
                    x, deterministic=self.deterministic, action_masks=masks[None, :]
                )
                i = int(np.asarray(index).reshape(-1)[0])
            self.last_brake = i == self.grid.brake_index
            return self.grid.action_for(i, masks)
        if self.polar is not None:
            if self.shield is not None and self.shield[0].risk(obs)[0] > self.shield[1]:
                action = np.ones(3, dtype=np.float32)  # the gate at its top: BRAKE
            else:
                action, _ = self.model.predict(x, deterministic=self.deterministic)
            wp = self.polar.action_on(np.asarray(action).reshape(-1), self._require_env(env))
            self.last_brake = self.polar.last_brake
            return wp
        action, _ = self.model.predict(x, deterministic=self.deterministic)
        a = np.asarray(action, dtype=np.float32).reshape(self.action_space.shape)
        if self.residual_base is not None:
            return combine_residual(
                self.residual_base(obs), a, self.residual_scale, self.action_space
            )
        return np.clip(a, self.action_space.low, self.action_space.high)

    def reset(self, seed: int | None = None) -> None:
        if self.residual_base is not None:
            self.residual_base.reset(seed=seed)
        base = getattr(self.grid, "base", None)
        if base is not None:
            base.reset(seed=seed)


def load_policy(
    path: str | Path,
    env: gym.Env,
    *,
    deterministic: bool = True,
    seed: int | None = None,
) -> SB3Designator:
    """Load the model bundle at ``path`` (a bundle directory or its ``model.zip``) for ``env``.

    The bundle is verified (manifest, file hashes: ``agents.bundle.read_bundle``) and the env
    checked against the training env (spaces, robot settings: ``check_env_matches``) before any
    file is unpickled. The designator is named after the manifest's ``designator``.

    Raises:
        ValueError: an incomplete, corrupt or inconsistent bundle, an env it was not trained
            for, or a model file that does not load; one line naming the problem.
    """
    from agents.bundle import check_env_matches, read_bundle

    bundle = read_bundle(path)
    check_env_matches(bundle, env)
    model = _load_algorithm(bundle, seed)
    wrappers = bundle.manifest["wrappers"]
    return SB3Designator(
        model,
        env,
        _load_statistics(bundle, env),
        deterministic=deterministic,
        name=bundle.name,
        residual=wrappers.get("residual"),
        discrete=wrappers.get("discrete"),
        shield=_load_shield(bundle, env),
        polar=wrappers.get("polar"),
    )


def _load_algorithm(bundle: Any, seed: int | None) -> BaseAlgorithm:
    """The bundle's model, whose spaces must be its manifest's (``ValueError`` otherwise)."""
    from agents.bundle import space_dict

    m = bundle.manifest
    cls = algorithm_class(m["algo"])
    try:
        model = cls.load(bundle.model_path, device="cpu")
    except Exception as exc:  # a zip that hashes right but does not load (e.g. saved corrupt)
        raise ValueError(f"{bundle.model_path}: cannot be loaded as {m['algo']} ({exc})") from None
    if (
        space_dict(model.observation_space) != m["observation_space"]
        or space_dict(model.action_space) != m["action_space"]
    ):
        raise ValueError(f"{bundle.model_path}: the model's spaces differ from its manifest")
    if seed is not None:
        model.set_random_seed(seed)
    return model


def _load_statistics(bundle: Any, env: gym.Env) -> VecNormalize | None:
    """The bundle's ``VecNormalize`` statistics, or None when it has none."""
    stats = bundle.vecnormalize_path
    if stats is None:
        return None
    # VecNormalize.load needs a VecEnv for its space checks; a view on `env` is enough
    # (it is never stepped through this wrapper).
    try:
        return VecNormalize.load(str(stats), DummyVecEnv([lambda: env]))
    except Exception as exc:
        raise ValueError(f"{stats}: cannot be loaded ({exc})") from None


def _load_shield(bundle: Any, env: gym.Env) -> tuple[Any, float] | None:
    """The bundle's shield (risk model, threshold), or None when it has none."""
    if bundle.shield_path is None:
        return None
    from agents.safety_critic import RiskModel

    try:
        risk = RiskModel.load(bundle.shield_path)
    except Exception as exc:
        raise ValueError(f"{bundle.shield_path}: cannot be loaded ({exc})") from None
    if risk.observation_space.shape != env.observation_space.shape:
        raise ValueError(
            f"{bundle.shield_path}: the shield reads observations of shape "
            f"{risk.observation_space.shape}, the env gives {env.observation_space.shape}"
        )
    return risk, float(bundle.manifest["wrappers"]["shield"]["threshold"])
