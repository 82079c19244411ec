"""Stable-Baselines3 ``VecEnv`` over the native vector env, with the training wrappers for all envs.

:class:`NativeVecEnv` adapts :class:`~trajext_gym.envs.vector.LeaderFollowVectorEnv` (N envs
stepped in one call) to SB3's ``VecEnv`` API with ``DummyVecEnv``'s semantics: an env that ends
is reset inside ``step_wait``, its info gets ``terminal_observation`` and ``TimeLimit.truncated``
(truncated and not terminated), rewards are float32, ``seed(s)`` gives env ``i`` the seed
``s + i`` at the next ``reset()``. It also does, per env and in ``DummyVecEnv``'s order, what
``train.py`` puts around each single env: SB3's ``Monitor`` bookkeeping (``info["episode"]``
with ``r`` rounded to 6 digits, ``l``, ``t`` and the ``info_keywords``) and the training-only
rejection penalty (:class:`agents.learned.RejectionPenaltyWrapper`: subtracted in float64
before the float32 cast, as there). :class:`ResidualVecWrapper` is
:class:`agents.learned.ResidualActionWrapper` over all envs: ``clip(base(obs_i) + scale ·
a_i)`` with one base designator per env, reset with its env.

So ``make_native_vec_env(env_id, n, seed, env_kwargs, residual=..., rejection_penalty=...)``
gives, transition for transition, the episodes of ``make_vec_env(env_id, n, seed,
vec_env_cls=DummyVecEnv, wrapper_class=TrainingWrapper(...), monitor_kwargs=...)`` (the tests
check observations, rewards, dones and infos bit for bit; ``episode["t"]`` is wall-clock time).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

import trajext_gym
from trajext_gym.envs.vector import LeaderFollowVectorEnv

__all__ = ["NativeVecEnv", "ResidualVecWrapper", "make_native_vec_env"]


class NativeVecEnv(VecEnv):
    """SB3 ``VecEnv`` adapter of a :class:`LeaderFollowVectorEnv` (see the module docstring).

    Args:
        venv: the native vector env; its ``autoreset_mode`` must be ``SAME_STEP`` (SB3 resets
            an ended env within the step).
        monitor_info_keywords: None for no episode bookkeeping, else the info keys SB3's
            ``Monitor(info_keywords=...)`` would copy into ``info["episode"]``.
        rejection_penalty: training-only extra penalty per rejected waypoint (>= 0).
    """

    def __init__(
        self,
        venv: LeaderFollowVectorEnv,
        monitor_info_keywords: Sequence[str] | None = None,
        rejection_penalty: float = 0.0,
    ) -> None:
        if not isinstance(venv, LeaderFollowVectorEnv):
            raise ValueError(f"venv must be a LeaderFollowVectorEnv, got {type(venv).__name__}")
        if venv.autoreset_mode is not AutoresetMode.SAME_STEP:
            raise ValueError(
                f"venv.autoreset_mode must be SAME_STEP for SB3, got {venv.autoreset_mode}"
            )
        if not (isinstance(rejection_penalty, (int, float)) and rejection_penalty >= 0):
            raise ValueError(f"rejection penalty must be >= 0, got {rejection_penalty!r}")
        self.venv = venv
        self.penalty = float(rejection_penalty)
        self.monitor_keys = None if monitor_info_keywords is None else tuple(monitor_info_keywords)
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        n = venv.num_envs
        self._actions: NDArray[Any] | None = None
        self._ep_rewards: list[list[float]] = [[] for _ in range(n)]
        self._t_start = time.time()

    # -- the VecEnv API ---------------------------------------------------------------------
    def reset(self) -> NDArray[np.float32]:
        if any(self._options):
            raise ValueError("reset options are not supported by the TrajExt environments")
        obs, infos = self.venv.reset_envs(seed=list(self._seeds))
        self.reset_infos = [info if info is not None else {} for info in infos]
        self._ep_rewards = [[] for _ in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise ValueError("step_wait() called without step_async(actions)")
        actions, self._actions = self._actions, None
        n = self.num_envs
        obs = np.empty((n, *self.observation_space.shape), dtype=np.float32)  # type: ignore[misc]
        rewards = np.zeros(n, dtype=np.float32)
        dones = np.zeros(n, dtype=bool)
        infos: list[dict[str, Any]] = []
        for i, (o, r, te, tr, info, final) in enumerate(self.venv.transitions(actions)):
            if final is not None:  # ended: SB3 wants the final step's info, the reset's obs
                terminal_obs, step_info = final
                self.reset_infos[i] = info
            else:
                terminal_obs, step_info = o, info
            rewards_i = self._ep_rewards[i]
            if self.monitor_keys is not None:
                rewards_i.append(float(r))
                if te or tr:
                    ep = {
                        "r": round(sum(rewards_i), 6),
                        "l": len(rewards_i),
                        "t": round(time.time() - self._t_start, 6),
                    }
                    for key in self.monitor_keys:
                        ep[key] = step_info[key]
                    step_info["episode"] = ep
                    self._ep_rewards[i] = []
            if self.penalty and step_info.get("restriction_failed", False):
                r = float(r) - self.penalty
            obs[i] = o
            rewards[i] = r
            dones[i] = te or tr
            step_info["TimeLimit.truncated"] = tr and not te
            if te or tr:
                step_info["terminal_observation"] = terminal_obs
            infos.append(step_info)
        return obs, rewards, dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            return [None] * self.num_envs
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self.venv.envs[i], attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for i in self._get_indices(indices):
            setattr(self.venv.envs[i], attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        return [
            getattr(self.venv.envs[i], method_name)(*method_args, **method_kwargs)
            for i in self._get_indices(indices)
        ]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        """True only for SB3's ``Monitor`` when the episode bookkeeping is on (the envs are
        bare cores otherwise)."""
        from stable_baselines3.common.monitor import Monitor

        wrapped = self.monitor_keys is not None and issubclass(wrapper_class, Monitor)
        return [wrapped for _ in self._get_indices(indices)]


class ResidualVecWrapper(VecEnvWrapper):
    """:class:`agents.learned.ResidualActionWrapper` for all envs of a ``VecEnv`` at once.

    ``executed_i = clip(base_i(obs_i) + scale · a_i, low, high)`` (float32), ``obs_i`` being
    env ``i``'s latest raw observation (its reset observation after an end); ``base_i`` is an
    observation-only designator per env, reset (with the env's seed, at ``reset()``) whenever
    its env is. A memoryless base with an ``act_batch`` (pursuit) designates for all envs in
    one call, row ``i`` being ``base_i(obs_i)`` bit for bit.

    Args:
        venv: a VecEnv of TrajExt envs (unnormalised observations: wrap VecNormalize outside).
        env: one single env of the same config (the designators read its codec).
        base: registered name of an observation-only designator.
        scale: weight of the agent's action (> 0).
    """

    def __init__(self, venv: VecEnv, env: gym.Env, base: str = "pursuit", scale: float = 0.5):
        from agents.base import make_designator

        if not scale > 0:
            raise ValueError(f"residual scale must be > 0, got {scale}")
        super().__init__(venv)
        self.bases = [make_designator(base, env) for _ in range(venv.num_envs)]
        if self.bases[0].uses_env:
            raise ValueError(f"residual base {base!r} uses the what-if query; need obs-only")
        if not isinstance(venv.action_space, gym.spaces.Box):
            raise ValueError(f"residual wrapper needs a Box action space, got {venv.action_space}")
        self.scale = float(scale)
        self._box: gym.spaces.Box = venv.action_space
        self._obs: Any = None  # the latest raw observations (num_envs, obs_dim)
        self._seeds: list[int | None] = [None] * venv.num_envs

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        seeds = self.venv.seed(seed)
        self._seeds = list(seeds)
        return seeds

    def reset(self) -> Any:
        obs = self.venv.reset()
        for base, s in zip(self.bases, self._seeds, strict=True):
            base.reset(seed=s)
        self._seeds = [None] * self.num_envs
        self._obs = obs
        self.reset_infos = self.venv.reset_infos
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        if self._obs is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        from agents.learned import combine_residual

        batched = getattr(self.bases[0], "act_batch", None)
        if batched is not None:  # a memoryless designator: one call for all envs
            base = batched(self._obs)
        else:
            base = np.stack([b(o) for b, o in zip(self.bases, self._obs, strict=True)])
        self.venv.step_async(combine_residual(base, actions, self.scale, self._box))

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        for i in np.flatnonzero(dones).tolist():
            self.bases[i].reset(seed=None)
        self._obs = obs
        self.reset_infos = self.venv.reset_infos
        return obs, rewards, dones, infos


def make_native_vec_env(
    env_id: str,
    n_envs: int,
    seed: int | None,
    env_kwargs: dict[str, Any] | None = None,
    *,
    residual: dict[str, Any] | None = None,
    rejection_penalty: float = 0.0,
    monitor_info_keywords: Sequence[str] | None = ("is_success",),
) -> VecEnv:
    """The SB3 training VecEnv of ``n_envs`` TrajExt envs over the native vector env.

    The same episodes as SB3's ``make_vec_env`` with ``DummyVecEnv``, ``Monitor(info_keywords=
    monitor_info_keywords)`` and ``agents.learned.TrainingWrapper(residual,
    rejection_penalty)``; env ``r`` is reset with ``seed + r`` at the first ``reset()``.
    ``env_id`` must be a registered TrajExt id (``ValueError`` otherwise).
    """
    if env_id not in trajext_gym.ENV_IDS:
        raise ValueError(
            f"the native vector env serves {sorted(trajext_gym.ENV_IDS)}, got {env_id!r}"
        )
    kwargs = dict(env_kwargs or {})
    venv = gym.make_vec(
        env_id,
        num_envs=n_envs,
        vectorization_mode="vector_entry_point",
        autoreset_mode=AutoresetMode.SAME_STEP,
        **kwargs,
    )
    assert isinstance(venv, LeaderFollowVectorEnv)
    out: VecEnv = NativeVecEnv(venv, monitor_info_keywords, rejection_penalty)
    if residual:
        out = ResidualVecWrapper(out, venv.envs[0], **dict(residual))
    out.seed(seed)
    return out
