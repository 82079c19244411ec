"""The RLlib PPO configuration of a resolved preset and its env creator.

* :func:`make_env` is the env creator registered with ``ray.tune.registry.register_env``: it
  imports ``trajext_gym`` in the env-runner process (a bare id is unknown there), makes
  ``gym.make(env_id, **env_kwargs)`` and applies the training-time wrappers of the preset
  (``agents.learned.TrainingWrapper``: residual on pursuit, rejection penalty).
* :func:`build_config` turns a resolved ``train_rllib.py`` preset into a ``PPOConfig`` (new API
  stack).
"""

from __future__ import annotations

from typing import Any

__all__ = ["ENV_NAME", "MODEL_KEYS", "RLLIB_KEYS", "build_config", "env_config", "make_env"]

ENV_NAME = "trajext_rllib"
"""Name under which :func:`make_env` is registered with Tune (``env_config`` holds the id)."""
RLLIB_KEYS: dict[str, type | tuple[type, ...]] = {
    "lr": float,
    "gamma": float,
    "lambda_": float,
    "clip_param": float,
    "vf_clip_param": float,
    "entropy_coeff": float,
    "vf_loss_coeff": float,
    "kl_coeff": float,
    "kl_target": float,
    "grad_clip": float,
    "use_kl_loss": bool,
    "num_epochs": int,
    "minibatch_size": int,
    "train_batch_size_per_learner": int,
}
"""``PPOConfig.training`` keywords a preset may set, with their type."""
MODEL_KEYS: dict[str, type | tuple[type, ...]] = {
    "fcnet_hiddens": list,
    "fcnet_activation": str,
    "vf_share_layers": bool,
}
"""``DefaultModelConfig`` fields a preset's ``model`` block may set."""


def make_env(config: Any) -> Any:
    """Env creator for ``register_env``: ``config`` holds ``env_id``, ``env_kwargs``,
    ``residual`` and ``rejection_penalty`` (the training-time wrappers)."""
    import gymnasium as gym

    import trajext_gym  # noqa: F401  (registers the ids in this env-runner process)
    from agents.learned import TrainingWrapper

    env = gym.make(str(config["env_id"]), **dict(config.get("env_kwargs") or {}))
    residual = config.get("residual") or None
    penalty = float(config.get("rejection_penalty") or 0.0)
    return TrainingWrapper(residual, penalty)(env)


def env_config(env_id: str, hp: dict[str, Any]) -> dict[str, Any]:
    """The ``env_config`` of :func:`make_env` for a resolved preset."""
    return {
        "env_id": env_id,
        "env_kwargs": dict(hp.get("env_kwargs") or {}),
        "residual": hp.get("residual") or None,
        "rejection_penalty": float(hp.get("rejection_penalty") or 0.0),
    }


def build_config(
    env_id: str,
    hp: dict[str, Any],
    *,
    seed: int,
    num_env_runners: int,
    envs_per_runner: int,
) -> Any:
    """A ``PPOConfig`` (new API stack, one local learner) for a resolved preset."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from ray.tune.registry import register_env

    register_env(ENV_NAME, make_env)
    training = {k: hp[k] for k in RLLIB_KEYS if k in hp}
    fragment = hp.get("rollout_fragment_length", "auto")
    config = (
        PPOConfig()
        .environment(ENV_NAME, env_config=env_config(env_id, hp))
        .env_runners(
            num_env_runners=num_env_runners,
            num_envs_per_env_runner=envs_per_runner,
            num_cpus_per_env_runner=1,
            rollout_fragment_length=fragment,
        )
        .learners(num_learners=0)
        .training(**training)
        .rl_module(model_config=DefaultModelConfig(**dict(hp.get("model") or {})))
        .debugging(seed=seed)
    )
    return config
