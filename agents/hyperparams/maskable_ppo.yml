# MaskablePPO (sb3-contrib) over a masked discrete grid of waypoints: no heuristic inside.
# The action is an index into DiscreteWaypoints' grid (NONE + n_directions x radii around the
# anchor, in action units); the mask is the env's batched what-if check, so the policy never
# designates a waypoint the restrictions or the collision sweep would reject.
# Same extra keys as ppo.yml, plus
#   discrete   DiscreteWaypoints arguments {n_directions, radii, include_none} (required here)
#   pretrain   behaviour-cloning warm start {demonstrator, episodes, epochs, batch_size,
#              learning_rate}: demonstrations of a registered designator mapped to the grid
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
  ent_coef: 0.01
  normalize: {norm_obs: true, norm_reward: true}
  policy_kwargs: {net_arch: [128, 128], activation_fn: tanh}
  discrete: {n_directions: 16, radii: [0.3, 0.6, 1.0], include_none: true}
  eval_freq: 50000
  eval_episodes: 10
  checkpoint_freq: 50000

TrajExt/LeaderFollow-v0: {}
TrajExt/LeaderFollowOpen-v0: {}
TrajExt/LeaderFollowCluttered-v0: {}
