# PPO with no heuristic inside: the policy's action is the waypoint action itself. It starts as a
# DAgger clone of pursuit (agents.imitation.dagger: 8 rounds of 20 episodes, the policy's own
# states labelled by pursuit), then PPO fine-tunes it with a small step size. Compare ppo_plain
# (the same without the warm start). Keys as in ppo.yml, plus
#   pretrain  {method: bc | dagger, demonstrator, episodes, iterations, epochs, batch_size,
#             learning_rate}: imitation warm start of the policy and its critic
default:
  policy: MlpPolicy
  n_timesteps: 300000
  n_envs: 8
  n_steps: 256
  batch_size: 256
  n_epochs: 5
  learning_rate: 1.0e-4
  gamma: 0.95
  gae_lambda: 0.95
  clip_range: 0.1
  ent_coef: 0.0
  normalize: {norm_obs: true, norm_reward: true}
  policy_kwargs: {net_arch: [256, 256], activation_fn: tanh, log_std_init: -1.6}
  pretrain: {method: dagger, demonstrator: pursuit, episodes: 20, iterations: 8, epochs: 20, batch_size: 256, learning_rate: 1.0e-3}
  eval_freq: 50000
  eval_episodes: 10
  checkpoint_freq: 50000

TrajExt/LeaderFollow-v0: {}
TrajExt/LeaderFollowOpen-v0: {}
TrajExt/LeaderFollowCluttered-v0: {}
