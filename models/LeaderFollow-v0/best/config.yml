args:
  env: TrajExt/LeaderFollow-v0
  algo: safety_critic
  timesteps: null
  n_envs: null
  seed: 0
  out: runs/bench/safety_critic_s0
  hyperparams: safety_critic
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
  n_timesteps: 60000
  n_envs: 1
  discrete:
    base: pursuit
    n_directions: 8
    radii:
    - 0.2
    - 0.5
    include_none: true
  collect:
    lookahead: 2
  fit:
    epochs: 25
    batch_size: 256
    learning_rate: 0.001
    weight_decay: 0.0001
  threshold: 0.2
  hidden:
  - 128
  - 128
  policy: MlpPolicy
  normalize: false
  env_kwargs: {}
  eval_freq: 10000
  eval_episodes: 5
  checkpoint_freq: 10000
versions:
  python: 3.11.7
  trajext_gym: 0.1.0
  gymnasium: 1.4.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
