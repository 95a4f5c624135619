# Sensitivity to the control-effort weight c_u of the reward (and of the FOP).
name: robot-reward-shaping
tasks:
  robot: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {demo_sampling: spread}
  bilevel-original: {}
  e2e-rl: {}
grid:
  c_u: [0.01, 0.05, 0.1]
reference: robot_reward_shaping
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
      bilevel-learned: {hidden: 128}
      bilevel-original: {hidden: 128}
      e2e-rl: {hidden: 128}
    grid:
      seed: [0, 1, 2, 3, 4]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
