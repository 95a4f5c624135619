# Ablation of the inverse solver on the AV task: the paper solves the inverse problem exactly
# (a MIP); the quick experiments use the alternating heuristic (2 restarts), since SCIP's
# branch and bound does not close the gap on AV-sized fits within the quick budget.
name: av-inverse-solver
description: >
  AV rebalancing on the synthetic city. bilevel-learned fits its ReLU terms to the same demos
  with the alternating heuristic, SCIP (exact, the optimality gap reported) or the big-M MIP
  (HiGHS); the fit diagnostics give loss, gap and time, the table the reward after RL.
  At smoke the fit sees 5 demos, 10 branch-and-bound nodes (fit_nodes) and, as at quick,
  SCIP's bound tightening off (scip_obbt): with the smoke profile's 200 nodes the first 16
  nodes took 8 s and the 17th ran past the 600 s cap (4.4 million dual simplex iterations).
profile: smoke
tasks:
  av: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {n_demos: 5, fit_nodes: 10, scip_obbt: false}
  bilevel-original: {}
grid:
  seed: [0]
  bilevel-learned.solver: [alternating, scip, bigm]
report:
  table: [reward, served_demand]
  gap_closed: {oracle: mpc-oracle, original: bilevel-original, learned: bilevel-learned,
               metric: reward}
