# `make demo`-sized preset (a few minutes on 2 CPU cores): residual PPO on pursuit, short budget.
# Same keys as ppo.yml.
default:
  policy: MlpPolicy
  n_timesteps: 30000
  n_envs: 4
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  normalize: {norm_obs: true, norm_reward: true}
  policy_kwargs: {net_arch: [64, 64], activation_fn: tanh, log_std_init: -1.0}
  env_kwargs: {reward: {alive: 0.5, rejection: 0.3}}
  residual: {base: pursuit, scale: 0.25}
  eval_freq: 10000
  eval_episodes: 5
  checkpoint_freq: 10000
