# PPO on the continuous BRAKE-or-GO action (trajext_gym.envs.PolarWaypoints), no heuristic inside,
# default reward. The policy's action is (gate, u, v): gate > 0.5 brakes (Algorithm 1's STOP, the
# BRAKE of maskable_ppo_brake); otherwise (u, v) is the waypoint, moved to the nearest accepted
# probe point (16 directions x 4 radii, one batched what-if check) when the env would reject it,
# so exploration noise no longer brakes. Credit as in maskable_ppo_brake: gamma 0.95, lambda 0.9.
# Then a learned shield (agents.shield) on 1,000 episodes of the final policy, in OUT/shield/.
#   polar   true, or {n_directions, radii, mode, brake_threshold}: PolarWaypoints' settings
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
  ent_coef: 0.0
  normalize: {norm_obs: true, norm_reward: true}
  policy_kwargs: {net_arch: [128, 128], activation_fn: tanh, log_std_init: -1.0}
  polar: {n_directions: 16, radii: [0.25, 0.5, 0.75, 1.0], mode: nearest, brake_threshold: 0.5}
  eval_freq: 100000
  eval_episodes: 20
  checkpoint_freq: 200000
  shield: {episodes: 1000, lookahead: 3, threshold: 0.015}

TrajExt/LeaderFollow-v0: {}
TrajExt/LeaderFollowOpen-v0: {}
TrajExt/LeaderFollowCluttered-v0: {}
