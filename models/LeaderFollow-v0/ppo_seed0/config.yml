args:
  env: TrajExt/LeaderFollow-v0
  algo: ppo
  timesteps: null
  n_envs: null
  seed: 0
  out: runs/bench/ppo_s0
  hyperparams: ppo
  name: null
  resume: false
  overwrite: true
  vec_env: dummy
  normalize: null
  checkpoint_freq: null
  eval_freq: null
  threads: 1
  progress_bar: false
  verbose: 0
hyperparams:
  policy: MlpPolicy
  n_timesteps: 550000
  n_envs: 8
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs:
    net_arch:
    - 128
    - 128
    activation_fn: tanh
    log_std_init: -1.0
  env_kwargs:
    reward:
      alive: 0.7
      rejection: 0.5
  residual:
    base: pursuit
    scale: 0.25
  eval_freq: 50000
  eval_episodes: 10
  checkpoint_freq: 50000
versions:
  python: 3.11.7
  trajext_gym: 0.1.0
  gymnasium: 1.4.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
