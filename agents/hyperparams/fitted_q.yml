# Fitted Monte-Carlo Q (agents.fitted_q): one step of policy iteration on pursuit, learned.
# Behaviour episodes (pursuit, or the best candidate with probability oracle_mix) are branched at
# every decision through the env snapshot: each candidate of the grid below (NONE, pursuit's
# waypoint, pursuit's waypoint + offsets) is stepped and then driven by pursuit for `horizon`
# steps; an MLP learns the candidates' discounted returns from the observation alone. It acts
# with pursuit's waypoint unless another candidate's predicted value is higher by `margin`.
#   n_timesteps   states to collect (behaviour decisions; each costs one rollout per feasible
#                 candidate)
#   n_envs        1 (collection is sequential)
#   discrete      the candidate grid (agents.learned.ResidualWaypointChoice; `base` required)
#   collect       {horizon, gamma, oracle_mix}
#   fit           {epochs, batch_size, learning_rate, weight_decay}
#   margin, hidden  FittedQ arguments
default:
  n_timesteps: 12000
  n_envs: 1
  discrete: {base: pursuit, n_directions: 8, radii: [0.2, 0.5], include_none: true}
  collect: {horizon: 8, gamma: 0.95, oracle_mix: 0.5}
  fit: {epochs: 60, batch_size: 256, learning_rate: 1.0e-3, weight_decay: 1.0e-5}
  margin: 0.0
  hidden: [256, 256]

TrajExt/LeaderFollow-v0: {}
TrajExt/LeaderFollowOpen-v0: {}
TrajExt/LeaderFollowCluttered-v0: {}
