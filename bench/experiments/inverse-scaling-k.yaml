# The paper's solve-time scaling of the inverse problem (appendix "Scalability
# Discussions", figure scaling): the fit's wall time against the number K of fitted terms (m = 10, 8 demos),
# per solver, on planted instances whose expert pays two known ReLU terms. Each fit stops on
# its deterministic budget (the profile's descents, steps and branch-and-bound nodes); the
# wall-clock cap only guards, and a fit that reaches it is marked capped in the report.
name: inverse-scaling-k
description: >
  Planted resource allocations: the expert solves the FOP with two known ReLU terms;
  bilevel-learned fits its terms to the expert's decisions with each inverse solver and
  is judged held out on the expert's own evaluation episodes.
tasks:
  planted: {m: 10}
methods:
  bilevel-learned: {evaluation: held-out, n_demos: 8}
report:
  table: [fit.solve_time_s, heldout_relative_l1]
  figures:
    - {x: bilevel-learned.K, y: fit.solve_time_s, hue: bilevel-learned.solver}
    - {x: bilevel-learned.K, y: heldout_relative_l1, hue: bilevel-learned.solver}
profiles:
  smoke:
    grid:
      seed: [0]
      bilevel-learned.K: [1, 2]
      bilevel-learned.solver: [alternating, bigm]
  quick:
    # Budget at quick (decided on measured fit times, before any result of the grid was
    # read): SCIP's fit at 20000 nodes took 258 s at K = 2 (seed 0, inverse-scaling-m's
    # m = 10 cell) and 2100 s at K = 5 (seed 0, on its node limit, beside a grid on 2 cores:
    # about 80% of a core), 70% of the 3000 s wall-clock cap; on inverse-scaling-m seeds 1
    # and 2 took twice seed 0's time where it grew, and a fit that reaches the cap gives a
    # result that depends on the machine's speed. So quick keeps K <= 3, as it keeps m <= 10;
    # the paper profile (its node budget and cap) keeps 5 and 8.
    grid:
      seed: [0, 1, 2]
      bilevel-learned.K: [1, 2, 3]
      bilevel-learned.solver: [alternating, scip, bigm]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
      bilevel-learned.K: [1, 2, 3, 5, 8]
      bilevel-learned.solver: [alternating, scip, bigm]
