# From scratch in about 10 minutes on 2 cores: maskable_ppo_brake for 1M steps, then a learned
# shield (agents.shield) fitted on 1,000 episodes of the final policy, written to OUT/shield/.
# Evaluate OUT/shield (the shielded policy) or OUT (the policy alone). Measured on 2026-12-24
# (docs/results/README.md): 6.7-10.8 min per run, +39.5 [+28.9, +50.0] over pursuit on
# LeaderFollow-v0 with 0.21 collisions against pursuit's 0.42 (200 held-out episodes, 3 seeds).
#   shield  {episodes, lookahead, threshold, epochs}: agents.shield.ShieldArgs' settings
default:
  policy: MlpPolicy
  n_timesteps: 1000000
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
  shield: {episodes: 1000, lookahead: 3, threshold: 0.015}

TrajExt/LeaderFollow-v0: {}
TrajExt/LeaderFollowOpen-v0: {}
TrajExt/LeaderFollowCluttered-v0: {}
