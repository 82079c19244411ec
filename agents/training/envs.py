"""The environments of a ``train.py`` run: the training VecEnv (:func:`make_envs`), the
EvalCallback's env (:func:`eval_env`) and the checks that build one env in this process first
(:func:`check_env_kwargs`, :func:`resolve_vec_env`).

Training env ``rank`` is seeded ``seed + rank``; the EvalCallback env
``5·10^5 + seed·10^3`` (``agents.cli.EVAL_CALLBACK_SEED_BASE``). The preset's training-time
wrappers (``residual``, ``discrete``, ``polar``, ``rejection_penalty``) wrap each env
(``agents.learned.TrainingWrapper``), or are applied by the native vector env
(``agents.vec_env``) where it serves the preset.
"""

from __future__ import annotations

from typing import Any

from agents.cli import EVAL_CALLBACK_SEED_BASE
from agents.training.presets import vecnormalize_kwargs


def _wrapper_kwargs(hp: dict[str, Any]) -> dict[str, Any]:
    """make_vec_env keyword arguments applying the run's training-time wrappers, if any."""
    residual = hp.get("residual") or None
    discrete = hp.get("discrete") or None
    polar = hp.get("polar") or None
    penalty = float(hp.get("rejection_penalty") or 0.0)
    if not residual and not discrete and polar is None and penalty == 0:
        return {}
    from agents.learned import TrainingWrapper

    return {"wrapper_class": TrainingWrapper(residual, penalty, discrete, polar)}


def probe_env(env_id: str, hp: dict[str, Any]) -> Any:
    """One env with the run's training wrappers, built in this process (``ValueError`` naming a
    bad ``env_kwargs`` key or wrapper setting)."""
    import gymnasium as gym

    try:
        env = gym.make(env_id, **dict(hp["env_kwargs"]))
    except (ValueError, TypeError) as exc:
        raise ValueError(f"env_kwargs rejected by {env_id}: {exc}") from None
    try:
        wrapper = _wrapper_kwargs(hp).get("wrapper_class")
        return wrapper(env) if wrapper is not None else env
    except (ValueError, TypeError) as exc:
        env.close()
        raise ValueError(f"training wrappers rejected: {exc}") from None


def check_env_kwargs(env_id: str, hp: dict[str, Any]) -> None:
    """Build one env (and its training wrappers) in this process, so that a bad ``env_kwargs``
    key is a one-line error here instead of a dead subprocess worker."""
    probe_env(env_id, hp).close()


def resolve_vec_env(env_id: str, hp: dict[str, Any], vec_env: str) -> str:
    """``--vec-env auto`` → ``native`` for a TrajExt id without a ``discrete`` or ``polar`` preset
    block (those wrap each env), else ``dummy``; an explicit ``native`` it cannot serve is a
    ``ValueError``."""
    import trajext_gym

    blocker = (
        f"env {env_id!r} is not a TrajExt id"
        if env_id not in trajext_gym.ENV_IDS
        else "the preset's discrete or polar wrapper acts per env"
        if hp.get("discrete") or hp.get("polar")
        else None
    )
    if vec_env == "auto":
        return "dummy" if blocker else "native"
    if vec_env == "native" and blocker:
        raise ValueError(f"--vec-env native: {blocker}; use dummy or subproc")
    return vec_env


def make_envs(env_id: str, n_envs: int, seed: int, hp: dict[str, Any], vec_env: str) -> Any:
    """The (possibly VecNormalize-wrapped) training VecEnv: ranks seeded ``seed + rank``."""
    from stable_baselines3.common.vec_env import VecNormalize

    import trajext_gym  # noqa: F401  (registration in this process; subprocesses import it too)

    vec_env = resolve_vec_env(env_id, hp, vec_env)
    if vec_env == "native":  # the same episodes as "dummy", stepped by the native vector env
        venv = _native_vec_env(env_id, n_envs, seed, hp)
    else:
        venv = _sb3_vec_env(env_id, n_envs, seed, hp, vec_env)
    vn = vecnormalize_kwargs(hp)
    return VecNormalize(venv, **vn) if vn is not None else venv


def _native_vec_env(env_id: str, n_envs: int, seed: int, hp: dict[str, Any]) -> Any:
    """``agents.vec_env``'s native VecEnv with the preset's env kwargs, residual and penalty."""
    from agents.vec_env import make_native_vec_env

    return make_native_vec_env(
        env_id,
        n_envs,
        seed,
        dict(hp["env_kwargs"]),
        residual=hp.get("residual") or None,
        rejection_penalty=float(hp.get("rejection_penalty") or 0.0),
    )


def _sb3_vec_env(env_id: str, n_envs: int, seed: int, hp: dict[str, Any], vec_env: str) -> Any:
    """SB3's ``make_vec_env`` on a ``dummy`` or ``subproc`` VecEnv, each env wrapped with the
    run's training wrappers (and SB3's Monitor, recording ``is_success`` for TrajExt ids)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    cls: dict[str, type[Any]] = {"dummy": DummyVecEnv, "subproc": SubprocVecEnv}
    # worker processes start fresh: "module:id" makes gymnasium import trajext_gym there first
    make_id = f"trajext_gym:{env_id}" if vec_env == "subproc" and ":" not in env_id else env_id
    return make_vec_env(
        make_id,
        n_envs=n_envs,
        seed=seed,
        env_kwargs=dict(hp["env_kwargs"]),
        vec_env_cls=cls[vec_env],
        **_wrapper_kwargs(hp),
        monitor_kwargs={"info_keywords": ("is_success",)}
        if env_id.startswith("TrajExt/")
        else None,
    )


def eval_env(env_id: str, seed: int, hp: dict[str, Any], vec_env: str, normalized: bool) -> Any:
    """The EvalCallback's env of run seed ``seed``, built like the training env (so that SB3's
    statistics sync walks the same wrappers); its VecNormalize statistics are copied from
    training before each evaluation (SB3's sync), never updated by it."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    eval_seed = EVAL_CALLBACK_SEED_BASE + seed * 10**3
    if resolve_vec_env(env_id, hp, vec_env) == "native":
        env = _native_vec_env(env_id, 1, eval_seed, hp)
    else:
        env = make_vec_env(
            env_id,
            n_envs=1,
            seed=eval_seed,
            env_kwargs=dict(hp["env_kwargs"]),
            **_wrapper_kwargs(hp),
        )
    return VecNormalize(env, training=False, norm_reward=False) if normalized else env
