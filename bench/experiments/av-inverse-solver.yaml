# Ablation of the inverse solver on the AV task: the paper solves the inverse problem exactly
# (a MIP); the quick experiments use the alternating heuristic (2 restarts), since SCIP's
# branch and bound does not close the gap on AV-sized fits within the quick budget.
# Its budgets differ from the quick profile's, so that its fits end on a deterministic
# budget inside the 3000 s safety cap. scip_lp_iterations 2.5 M: at 7d29bc7, without it, four
# of five SCIP fits took 521-896 s and seed 1's reached the cap after 19 nodes; 20 nodes took
# 1.24 M and 0.10 M simplex iterations on the demos of tuning seeds 100 and 101
# (reports/reference/scip_simplex_budget.py), and the budget is twice the larger. Measured on
# 20 AV demos, seed 0:
# fit_nodes 20 instead of 20000 (a SCIP node takes 4-10 s and the dual bound stays 0, so
# 20000 nodes would run for days; 20000 big-M nodes on HiGHS had not ended after 17 CPU-min),
# and scip_obbt off (SCIP's bound tightening of the bilinear terms probes 16k variables with
# two LPs each: over 30 min at the root, no bound tightened in the first 287 s).
name: av-inverse-solver
tasks:
  av: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
grid:
  bilevel-learned.solver: [alternating, scip, bigm]
report:
  table: [reward, served_demand]
  gap_closed:
    oracle: mpc-oracle
    original: bilevel-original
    learned: bilevel-learned
    metric: reward
profiles:
  smoke:
    description: >
      AV rebalancing on the synthetic city. bilevel-learned fits its ReLU terms to
      the same demos with the alternating heuristic, SCIP (exact, the optimality gap
      reported) or the big-M MIP (HiGHS); the fit diagnostics give loss, gap and
      time, the table the reward after RL. At smoke the fit sees 5 demos, 10
      branch-and-bound nodes (fit_nodes) and, as at quick, SCIP's bound tightening
      off (scip_obbt): with the smoke profile's 200 nodes the first 16 nodes took 8
      s and the 17th ran past the 600 s cap (4.4 million dual simplex iterations).
    methods:
      bilevel-learned: {fit_nodes: 10, scip_obbt: false, n_demos: 5}
    grid:
      seed: [0]
  quick:
    description: >
      AV rebalancing on the synthetic city. bilevel-learned fits its ReLU terms to
      the same demos with the alternating heuristic, SCIP (exact, the optimality gap
      reported) or the big-M MIP (HiGHS); the fit diagnostics give loss, gap and
      time, the table the reward after RL. The fit's budgets are the quick profile's
      (fit_max_iter 50) but 20 branch-and-bound nodes (fit_nodes) for scip and bigm,
      SCIP without its bound tightening (scip_obbt) and at most 2.5 million simplex
      iterations (scip_lp_iterations).
    methods:
      bilevel-learned: {fit_nodes: 20, scip_obbt: false, scip_lp_iterations: 2500000}
    grid:
      seed: [0, 1, 2, 3, 4]
  paper:
    description: >
      AV rebalancing on the synthetic city. bilevel-learned fits its ReLU terms to
      the same demos with the alternating heuristic, SCIP (exact, the optimality gap
      reported) or the big-M MIP (HiGHS); the fit diagnostics give loss, gap and
      time, the table the reward after RL. The paper's setting: 100 demos, the
      profile's budgets.
    methods:
      bilevel-learned: {n_demos: 100}
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
