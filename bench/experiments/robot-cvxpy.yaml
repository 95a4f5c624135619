# The ReLU terms learned by gradient through a cvxpylayers layer against inverse optimization.
name: robot-cvxpy
tasks:
  robot: {}
methods:
  mpc-oracle: {}
  bilevel-cvxpy: {demo_sampling: spread}
  bilevel-learned: {demo_sampling: spread}
  e2e-rl: {}
reference: cvxpy_layers.robot
report:
  table: [travel_time_s, path_length_m, energy_j, success]
  oracle: mpc-oracle
  compare:
    method: bilevel-learned
    metrics: [travel_time_s, success]
profiles:
  smoke:
    grid:
      seed: [0]
  quick:
    # SAC at 128 hidden units (the paper: 256): an update costs a third, so the quick
    # budget (200 episodes, batch 128) fits in the time
    methods:
      bilevel-cvxpy: {hidden: 128}
      bilevel-learned: {hidden: 128}
      e2e-rl: {hidden: 128}
    grid:
      seed: [0, 1, 2, 3, 4]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
