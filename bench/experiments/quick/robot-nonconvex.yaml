# The robot under a non-convex true cost: a Gaussian repulsive field around each obstacle.
name: robot-nonconvex
profile: quick
tasks:
  robot: {nonconvex: true}
# SAC at 128 hidden units (the paper: 256): an update costs a third, so the quick
# budget (200 episodes, batch 128) fits in the time
methods:
  mpc-oracle: {}
  bilevel-learned: {demo_sampling: spread, hidden: 128}
  bilevel-original: {hidden: 128}
  e2e-rl: {hidden: 128}
grid:
  seed: [0, 1, 2, 3, 4]
reference: robot_nonconvex_cost
report:
  table: [travel_time_s, path_length_m, energy_j, success, collisions]
  oracle: mpc-oracle
  compare: {method: bilevel-learned, metrics: [travel_time_s, success]}
