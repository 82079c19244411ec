script: train.py
args:
  env: TrajExt/LeaderFollow-v0
  algo: ppo
  timesteps: null
  n_envs: null
  seed: 2
  out: /tmp/polar/final/ppo_polar_seed2
  hyperparams: ppo_polar
  name: null
  resume: false
  overwrite: true
  vec_env: auto
  normalize: null
  checkpoint_freq: null
  eval_freq: null
  threads: 1
  progress_bar: false
  verbose: 0
hyperparams:
  policy: MlpPolicy
  n_timesteps: 1000000
  n_envs: 8
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.95
  gae_lambda: 0.9
  clip_range: 0.2
  ent_coef: 0.0
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs:
    net_arch:
    - 128
    - 128
    activation_fn: tanh
    log_std_init: -1.0
  polar:
    n_directions: 16
    radii:
    - 0.25
    - 0.5
    - 0.75
    - 1.0
    mode: nearest
    brake_threshold: 0.5
  eval_freq: 100000
  eval_episodes: 20
  checkpoint_freq: 200000
  shield:
    episodes: 1000
    lookahead: 3
    threshold: 0.015
    epochs: 25
  env_kwargs: {}
versions:
  python: 3.11.7
  trajext_gym: 0.1.0
  gymnasium: 1.4.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
