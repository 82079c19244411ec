# PPO presets for train.py, RL-Zoo style: a `default` block, then per-env-id blocks that override it
# (dict values such as env_kwargs / policy_kwargs / normalize are merged key by key).
# Keys: every PPO constructor argument (n_steps, batch_size, learning_rate — a float or
# "lin_<x>" for a linear decay to 0 —, gamma, ...), plus
#   policy           SB3 policy name
#   n_timesteps      total environment steps (CLI --timesteps overrides)
#   n_envs           parallel environments (CLI --n-envs overrides)
#   normalize        false, true, or VecNormalize kwargs {norm_obs, norm_reward, clip_obs, ...}
#   env_kwargs       keyword arguments of gymnasium.make (LeaderFollowConfig / WorldConfig fields)
#   eval_freq        EvalCallback period [total env steps]; 0 disables it
#   eval_episodes    episodes per EvalCallback evaluation
#   checkpoint_freq  CheckpointCallback period [total env steps]
#   residual         false, or {base: pursuit, scale: S}: the executed action is
#                    clip(pursuit(obs) + S * policy(obs)) — residual policy learning on the
#                    observation-only pursuit heuristic (the policy still sees the observation only)
#   rejection_penalty  training-only extra penalty per rejected waypoint (default 0), applied by
#                    a wrapper (agents.learned.RejectionPenaltyWrapper) outside the env's reward
#                    weights; evaluate.py never applies it
# policy_kwargs.activation_fn is a name: tanh, relu, elu, leaky_relu.
#
# Default: residual PPO on pursuit, 550k steps (~14 min on the shared 2-core machine with the
# pre-numba env; ~5 min now: 1,930 steps/s measured for 50k steps, 1,890 for 1.5M); the
# EvalCallback's best/best_model.zip is the benchmarked policy. Plain PPO (ppo_plain.yml) stays far
# below pursuit within this budget: it keeps running into the leader (docs/results/README.md).
default:
  policy: MlpPolicy
  n_timesteps: 550000
  n_envs: 8
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: {norm_obs: true, norm_reward: true}
  policy_kwargs: {net_arch: [128, 128], activation_fn: tanh, log_std_init: -1.0}
  # training-only reward shaping (evaluation uses the default weights): a dearer rejection,
  # and a larger alive bonus to keep every non-terminal step >= 0 (the env validates it)
  env_kwargs: {reward: {alive: 0.7, rejection: 0.5}}
  residual: {base: pursuit, scale: 0.25}
  eval_freq: 50000
  eval_episodes: 10
  checkpoint_freq: 50000

TrajExt/LeaderFollow-v0: {}
TrajExt/LeaderFollowOpen-v0: {}
TrajExt/LeaderFollowCluttered-v0: {}
