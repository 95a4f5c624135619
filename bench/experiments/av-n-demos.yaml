# Ablation of the number of expert decisions the AV inverse problem fits: the paper's
# Inv-Bi-level uses N = 100 (its data-efficiency table); the quick experiments use 20, as an
# inverse problem five times smaller.
name: av-n-demos
description: >
  AV rebalancing on the synthetic city. bilevel-learned fits its ReLU terms to the first
  n_demos expert decisions (steps of the MPC's demo episodes); bilevel-original and the
  MPC oracle are the references.
tasks:
  av: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
report:
  table: [reward, served_demand]
  gap_closed:
    oracle: mpc-oracle
    original: bilevel-original
    learned: bilevel-learned
    metric: reward
profiles:
  smoke:
    grid:
      seed: [0]
      bilevel-learned.n_demos: [20, 40]
  quick:
    methods:
      # the fit budget of av-imitation (its tuning study), so that the two share these stages
      bilevel-learned: {fit_tol: 0.001}
    grid:
      seed: [0, 1, 2, 3, 4]
      bilevel-learned.n_demos: [20, 100]
  paper:
    methods:
      bilevel-learned: {solver: scip}
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
      bilevel-learned.n_demos: [20, 100]
