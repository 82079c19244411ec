# A learned safety critic on pursuit (agents.safety_critic; Recovery-RL style shielding):
# an MLP learns P(contact with the leader within `lookahead` decisions | observation) from
# pursuit's own episodes; the designator follows pursuit and designates NONE (come to rest at the
# anchor) when the predicted risk exceeds `threshold`. Observation only at run time.
#   n_timesteps  decisions of pursuit episodes to label (episodes are played until reached)
#   n_envs       1
#   discrete     the candidate grid (agents.learned.ResidualWaypointChoice; base and NONE used)
#   collect      {lookahead}
#   fit          {epochs, batch_size, learning_rate, weight_decay}
#   threshold, hidden  SafetyCritic arguments (threshold chosen on validation seeds, see
#                docs/results/README.md)
default:
  n_timesteps: 60000
  n_envs: 1
  discrete: {base: pursuit, n_directions: 8, radii: [0.2, 0.5], include_none: true}
  collect: {lookahead: 2}
  fit: {epochs: 25, batch_size: 256, learning_rate: 1.0e-3, weight_decay: 1.0e-4}
  threshold: 0.2
  hidden: [128, 128]

TrajExt/LeaderFollow-v0: {}
TrajExt/LeaderFollowOpen-v0: {}
TrajExt/LeaderFollowCluttered-v0: {}
