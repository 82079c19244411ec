# Plain PPO (no residual): the policy's action is the waypoint action itself. Kept for comparison;
# on LeaderFollow-v0 it stays below pursuit after 300k steps (collisions with the reversing leader).
# Same keys as ppo.yml.
default:
  policy: MlpPolicy
  n_timesteps: 400000
  n_envs: 8
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  normalize: {norm_obs: true, norm_reward: true}
  policy_kwargs: {net_arch: [128, 128], activation_fn: tanh, log_std_init: -0.5}
  env_kwargs: {reward: {collision: 30.0, leader_lost: 30.0}}
  eval_freq: 50000
  eval_episodes: 10
  checkpoint_freq: 50000
