# MaskablePPO (sb3-contrib) choosing among masked corrections of pursuit's waypoint
# (agents.learned.ResidualWaypointChoice): index 0 = NONE (come to rest at the anchor), index 1 =
# pursuit's own waypoint, the others = pursuit's waypoint + a polar grid of offsets (radii in
# action units). The mask is the env's batched what-if check, so a rejected waypoint is only
# designated when no candidate is feasible. The policy starts as pursuit (behaviour cloning of
# pursuit on 30 episodes) and RL learns when to deviate. `train.py --hyperparams
# maskable_ppo_residual` picks --algo maskable_ppo from the name. Keys as in maskable_ppo.yml.
default:
  policy: MlpPolicy
  n_timesteps: 500000
  n_envs: 8
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.003
  normalize: {norm_obs: true, norm_reward: true}
  policy_kwargs: {net_arch: [128, 128], activation_fn: tanh}
  discrete: {base: pursuit, n_directions: 8, radii: [0.15, 0.4], include_none: true}
  pretrain: {demonstrator: pursuit, episodes: 30, epochs: 20, batch_size: 256, learning_rate: 1.0e-3}
  eval_freq: 50000
  eval_episodes: 10
  checkpoint_freq: 50000

TrajExt/LeaderFollow-v0: {}
TrajExt/LeaderFollowOpen-v0: {}
TrajExt/LeaderFollowCluttered-v0: {}
