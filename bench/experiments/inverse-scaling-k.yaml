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
    grid:
      seed: [0, 1, 2]
      bilevel-learned.K: [1, 2, 3, 5]
      bilevel-learned.solver: [alternating, scip, bigm]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
      bilevel-learned.K: [1, 2, 3, 5, 8]
      bilevel-learned.solver: [alternating, scip, bigm]
