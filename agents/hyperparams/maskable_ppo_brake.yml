# MaskablePPO (sb3-contrib) over the masked waypoint grid with a BRAKE of its own: no heuristic
# inside, no demonstrations, the default reward.
# Why these settings (measured on episodes disjoint from the benchmark's, docs/results/README.md):
# * brake: true adds the BRAKE index (designate a waypoint the check rejects: Algorithm 1's STOP,
#   the only way to brake with the paper's waypoint action). Without it the policy can brake only
#   through NONE ("rest at the anchor"), which the mask removes in about 2/3 of moving states.
# * gamma 0.95, gae_lambda 0.9: a collision is decided about one decision before it (by not
#   braking), so credit is kept short (gamma 0.99 / lambda 0.95 spreads it over ~17 decisions).
# * radii 0.25-1.0 in four rings: short steps for slowing down near the leader.
# Same extra keys as maskable_ppo.yml.
default:
  policy: MlpPolicy
  n_timesteps: 2000000
  n_envs: 8
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.95
  gae_lambda: 0.9
  clip_range: 0.2
  ent_coef: 0.01
  normalize: {norm_obs: true, norm_reward: true}
  policy_kwargs: {net_arch: [128, 128], activation_fn: tanh}
  discrete: {n_directions: 16, radii: [0.25, 0.5, 0.75, 1.0], include_none: true, brake: true}
  eval_freq: 100000
  eval_episodes: 20
  checkpoint_freq: 200000

TrajExt/LeaderFollow-v0: {}
TrajExt/LeaderFollowOpen-v0: {}
TrajExt/LeaderFollowCluttered-v0: {}
