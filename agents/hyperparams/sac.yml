# SAC (Stable-Baselines3) on the continuous waypoint action, no heuristic inside.
# 4 envs, one gradient step per vectorised step: 150k env steps = 37.5k updates, a few minutes on
# 2 CPU cores. Same extra keys as ppo.yml (residual works too).
default:
  policy: MlpPolicy
  n_timesteps: 150000
  n_envs: 4
  learning_rate: 3.0e-4
  buffer_size: 200000
  learning_starts: 5000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  normalize: {norm_obs: true, norm_reward: false}
  policy_kwargs: {net_arch: [256, 256], activation_fn: relu}
  eval_freq: 25000
  eval_episodes: 10
  checkpoint_freq: 25000

TrajExt/LeaderFollow-v0: {}
TrajExt/LeaderFollowOpen-v0: {}
TrajExt/LeaderFollowCluttered-v0: {}
