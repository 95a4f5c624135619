# Ablation of the inverse solver on the AV task: the paper solves the inverse problem exactly
# (a MIP); the quick experiments use the alternating heuristic (2 restarts), since SCIP's
# branch and bound does not close the gap on AV-sized fits within the quick budget.
name: av-inverse-solver
description: >
  AV rebalancing on the synthetic city. bilevel-learned fits its ReLU terms to the same demos
  with the alternating heuristic, SCIP (exact, the optimality gap reported) or the big-M MIP
  (HiGHS); the fit diagnostics give loss, gap and time, the table the reward after RL.
  At smoke the fit sees 5 demos and, as at quick, 20 branch-and-bound nodes (fit_nodes) with
  SCIP's bound tightening off (scip_obbt): the smoke profile's 200 SCIP nodes ran past the
  600 s cap on 5 AV demos.
profile: smoke
tasks:
  av: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {n_demos: 5, fit_nodes: 20, scip_obbt: false}
  bilevel-original: {}
grid:
  seed: [0]
  bilevel-learned.solver: [alternating, scip, bigm]
report:
  table: [reward, served_demand]
  gap_closed: {oracle: mpc-oracle, original: bilevel-original, learned: bilevel-learned,
               metric: reward}
