# Ablation of the inverse solver on the AV task: the paper solves the inverse problem exactly
# (a MIP); the quick experiments use the alternating heuristic (2 restarts), since SCIP's
# branch and bound does not close the gap on AV-sized fits within the quick budget.
# fit_nodes 20 instead of the quick profile's 20000: on 20 AV demos (seed 0) one SCIP node
# takes 4-10 s after a root of several minutes (OBBT alone 287 s, then the sub-NLP
# heuristic), with the dual bound still 0, and 20000 big-M nodes on HiGHS did not end
# within 25 min; 20 nodes keep all 15 fits deterministic and under the 3000 s safety cap.
name: av-inverse-solver
description: >
  AV rebalancing on the synthetic city. bilevel-learned fits its ReLU terms to the same demos
  with the alternating heuristic, SCIP (exact, the optimality gap reported) or the big-M MIP
  (HiGHS); the fit diagnostics give loss, gap and time, the table the reward after RL.
  The fit's budgets are the quick profile's (fit_max_iter 50) but 20 branch-and-bound nodes
  (fit_nodes) for scip and bigm.
profile: quick
tasks:
  av: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {fit_nodes: 20}
  bilevel-original: {}
grid:
  seed: [0, 1, 2, 3, 4]
  bilevel-learned.solver: [alternating, scip, bigm]
report:
  table: [reward, served_demand]
  gap_closed: {oracle: mpc-oracle, original: bilevel-original, learned: bilevel-learned,
               metric: reward}
