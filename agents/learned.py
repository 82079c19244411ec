"""Learned designators: a thin adapter from a Stable-Baselines3 policy to :class:`Designator`.

``ppo`` loads a PPO policy written by ``train.py`` (``OUT/model.zip``) and, when the run used
``VecNormalize``, its observation statistics (``OUT/vecnormalize.pkl``; found automatically next to
the model, see :func:`find_vecnormalize`). The policy sees the observation only.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from agents.base import BaseDesignator, register

__all__ = [
    "RejectionPenaltyWrapper",
    "ResidualActionWrapper",
    "SB3Designator",
    "TrainingWrapper",
    "check_spaces",
    "find_run_config",
    "find_vecnormalize",
    "load_ppo",
]

_CHECKPOINT = re.compile(r"^(?P<prefix>.+)_(?P<steps>\d+)_steps$")


def find_vecnormalize(model_path: str | Path) -> Path | None:
    """Return the VecNormalize statistics file that belongs to ``model_path``, if any.

    Looked up in order: ``<dir>/vecnormalize.pkl`` (``train.py``'s ``model.zip`` and
    ``best/best_model.zip``), then the ``CheckpointCallback`` naming
    ``<prefix>_vecnormalize_<N>_steps.pkl`` for a checkpoint ``<prefix>_<N>_steps.zip``.
    """
    path = Path(model_path)
    match = _CHECKPOINT.match(path.stem)
    if match is not None:
        ckpt = path.with_name(f"{match['prefix']}_vecnormalize_{match['steps']}_steps.pkl")
        if ckpt.is_file():
            return ckpt
    sibling = path.with_name("vecnormalize.pkl")
    return sibling if sibling.is_file() else None


def find_run_config(model_path: str | Path) -> Path | None:
    """``config.yml`` of the ``train.py`` run that wrote ``model_path`` (its dir or the parent)."""
    path = Path(model_path).resolve()
    for folder in (path.parent, path.parent.parent):
        if (folder / "config.yml").is_file():
            return folder / "config.yml"
    return None


def residual_settings(model_path: str | Path) -> dict[str, Any] | None:
    """The ``residual`` block of the run's hyperparameters, or None (plain policy)."""
    config = find_run_config(model_path)
    if config is None:
        return None
    import yaml

    data = yaml.safe_load(config.read_text()) or {}
    residual = (data.get("hyperparams") or {}).get("residual")
    return dict(residual) if residual else None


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
    """``make_vec_env`` ``wrapper_class`` of ``train.py``: residual and/or rejection penalty.

    ``TrainingWrapper(residual={...} | None, rejection_penalty=x)(env)`` applies
    :class:`ResidualActionWrapper` (innermost, so the shaping sees the executed action's outcome)
    then :class:`RejectionPenaltyWrapper` when ``rejection_penalty > 0``.
    """

    def __init__(
        self, residual: dict[str, Any] | None = None, rejection_penalty: float = 0.0
    ) -> None:
        self.residual = dict(residual) if residual else None
        self.rejection_penalty = float(rejection_penalty)

    def __call__(self, env: gym.Env) -> gym.Env:
        if self.residual is not None:
            env = ResidualActionWrapper(env, **self.residual)
        if self.rejection_penalty > 0:
            env = RejectionPenaltyWrapper(env, self.rejection_penalty)
        return env


def combine_residual(
    base_action: NDArray[np.floating],
    correction: Any,
    scale: float,
    space: gym.spaces.Box,
) -> NDArray[np.float32]:
    """``clip(base + scale · correction)`` into ``space`` (float32)."""
    a = np.asarray(base_action, dtype=np.float64) + scale * np.asarray(correction, dtype=np.float64)
    return np.clip(a, space.low, space.high).astype(np.float32)


def check_spaces(model: BaseAlgorithm, env: gym.Env) -> None:
    """Raise ``ValueError`` unless the model's observation and action shapes match ``env``'s."""
    if model.observation_space.shape != env.observation_space.shape:
        raise ValueError(
            f"model observation shape {model.observation_space.shape} != environment "
            f"observation shape {env.observation_space.shape}"
        )
    if model.action_space.shape != env.action_space.shape:
        raise ValueError(
            f"model action shape {model.action_space.shape} != environment action shape "
            f"{env.action_space.shape}"
        )


class SB3Designator(BaseDesignator):
    """Wrap any SB3 model (``.predict``) as a designator.

    Args:
        model: a loaded SB3 algorithm whose observation/action spaces match ``env``'s.
        env: the environment the designator acts in (spaces are checked against the model's).
        vecnormalize: observation statistics used in training, or None; they are frozen
            (``training=False``) and rewards are not normalised.
        residual: ``{"base": name, "scale": s}`` when the policy was trained as a residual on an
            observation-only designator (:class:`ResidualActionWrapper`); None for a plain one.
        deterministic: act with the policy's mean action (default) instead of sampling.
        name: the designator's table name.

    Raises:
        ValueError: the model's spaces do not match the environment's.
    """

    uses_env = False

    def __init__(
        self,
        model: BaseAlgorithm,
        env: gym.Env,
        vecnormalize: VecNormalize | None = None,
        *,
        deterministic: bool = True,
        name: str = "ppo",
        residual: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(env.action_space)
        check_spaces(model, env)
        self.residual_base: Any = None
        self.residual_scale = 0.0
        if residual:
            from agents.base import make_designator

            unknown = sorted(set(residual) - {"base", "scale"})
            if unknown:
                raise ValueError(f"unknown residual key(s) {unknown}; known: base, scale")
            self.residual_base = make_designator(residual.get("base", "pursuit"), env)
            self.residual_scale = float(residual.get("scale", 0.5))
        if vecnormalize is not None:
            vecnormalize.training = False
            vecnormalize.norm_reward = False
        self.model = model
        self.vecnormalize = vecnormalize
        self.deterministic = deterministic
        self.name = name

    def act(self, obs: NDArray[np.floating], env: gym.Env | None = None) -> NDArray[np.float32]:
        """Return the policy's action for ``obs`` (clipped to the action space by SB3)."""
        x = np.asarray(obs, dtype=np.float32)[None, :]
        if self.vecnormalize is not None:
            x = np.asarray(self.vecnormalize.normalize_obs(x), dtype=np.float32)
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


def load_ppo(
    model_path: str | Path,
    env: gym.Env,
    *,
    vecnormalize_path: str | Path | None = None,
    deterministic: bool = True,
    seed: int | None = None,
) -> SB3Designator:
    """Load a PPO designator from ``model_path`` (and its VecNormalize statistics).

    When the run's ``config.yml`` (next to the model or one level up) has a ``residual`` block,
    the policy is applied as a residual on that base designator, as in training.

    Args:
        model_path: a ``.zip`` written by ``train.py`` (model, best model or checkpoint).
        env: the environment to act in.
        vecnormalize_path: explicit statistics file; default :func:`find_vecnormalize`.
        deterministic: use the mean action.
        seed: seeds the policy's sampling (only matters with ``deterministic=False``).

    Raises:
        ValueError: missing model/statistics file or mismatched spaces.
    """
    path = Path(model_path)
    if not path.is_file():
        raise ValueError(f"model file not found: {path}")
    model = PPO.load(path, device="cpu")
    check_spaces(model, env)
    if seed is not None:
        model.set_random_seed(seed)
    stats = Path(vecnormalize_path) if vecnormalize_path is not None else find_vecnormalize(path)
    vecnorm: VecNormalize | None = None
    if stats is not None:
        if not stats.is_file():
            raise ValueError(f"VecNormalize statistics file not found: {stats}")
        # VecNormalize.load needs a VecEnv for its space checks; a view on `env` is enough
        # (it is never stepped through this wrapper).
        vecnorm = VecNormalize.load(str(stats), DummyVecEnv([lambda: env]))
    return SB3Designator(
        model, env, vecnorm, deterministic=deterministic, residual=residual_settings(path)
    )


@register("ppo")
def _make_ppo(env: gym.Env, *, model_path: str | Path, seed: int | None = None, **kw: Any) -> Any:
    return load_ppo(model_path, env, seed=seed, **kw)
