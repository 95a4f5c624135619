# Sensitivity to the control-effort weight c_u of the reward (and of the FOP).
name: robot-reward-shaping
profile: paper
tasks:
  robot: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {demo_sampling: spread}
  bilevel-original: {}
  e2e-rl: {}
grid:
  seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  c_u: [0.01, 0.05, 0.1]
reference: robot_reward_shaping
report:
  table: [travel_time_s, path_length_m, energy_j, success]
  oracle: mpc-oracle
  compare: {method: bilevel-learned, metrics: [travel_time_s, success]}
