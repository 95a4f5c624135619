# Ablation of the inverse solver on the AV task: the paper solves the inverse problem exactly
# (a MIP); the quick experiments use the alternating heuristic (2 restarts), since SCIP's
# branch and bound does not close the gap on AV-sized fits within the quick budget.
name: av-inverse-solver
description: >
  AV rebalancing on the synthetic city. bilevel-learned fits its ReLU terms to the same demos
  with the alternating heuristic, SCIP (exact, the optimality gap reported) or the big-M MIP
  (HiGHS); the fit diagnostics give loss, gap and time, the table the reward after RL.
  The paper's setting: 100 demos, the profile's budgets.
profile: paper
tasks:
  av: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {n_demos: 100}
  bilevel-original: {}
grid:
  seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  bilevel-learned.solver: [alternating, scip, bigm]
report:
  table: [reward, served_demand]
  gap_closed: {oracle: mpc-oracle, original: bilevel-original, learned: bilevel-learned,
               metric: reward}
