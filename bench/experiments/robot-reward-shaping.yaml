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
    # Budget at quick (the paper-at-one-commit rule: decide it before a run of more than
    # about 3 CPU-h): estimated 4.3 CPU-h from the stage times of all 135 stages (the paper
    # index's list), about 2.2 h on 2 workers. Kept whole: its axes are the paper's three
    # values of c_u, each a column of the printed table, and every method; it has no K,
    # noise level or demo count to thin that would not change a method's own cells. So it
    # runs first in a working session, or by seeds ([0, 1, 2], then [3, 4], each part its
    # own name, its report data committed; the whole rendered from the parts' data with
    # `bench report --from PART --from PART --name robot-reward-shaping --out DIR`).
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
