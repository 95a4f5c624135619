# The paper's solve-time scaling of the inverse problem (appendix "Scalability
# Discussions", figure scaling): the fit's wall time against the problem dimension m (K = 2 terms fitted to 8 demos),
# per solver, on planted instances whose expert pays two known ReLU terms. Each fit stops on
# its deterministic budget (the profile's descents, steps and branch-and-bound nodes); the
# wall-clock cap only guards, and a fit that reaches it is marked capped in the report.
name: inverse-scaling-m
description: >
  Planted resource allocations: the expert solves the FOP with two known ReLU terms;
  bilevel-learned fits its terms to the expert's decisions with each inverse solver and
  is judged held out on the expert's own evaluation episodes.
tasks:
  planted: {}
methods:
  bilevel-learned: {evaluation: held-out, n_demos: 8, K: 2}
report:
  table: [fit.solve_time_s, heldout_relative_l1]
  figures:
    - {x: planted.m, y: fit.solve_time_s, hue: bilevel-learned.solver}
    - {x: planted.m, y: heldout_relative_l1, hue: bilevel-learned.solver}
profiles:
  smoke:
    grid:
      seed: [0]
      planted.m: [4, 8]
      bilevel-learned.solver: [alternating, bigm]
  quick:
    # Budget at quick (decided on measured fit times, before any held-out result of the
    # grid was read): SCIP's fit took 168 s at m = 5, 271 s at m = 10 and 1136 s at m = 20
    # (seed 0, 20000 nodes, every fit on its node limit with the dual bound at 0); at m = 20
    # seeds 1 and 2 were still running after 2160 s, near the 3000 s wall-clock cap, and
    # m = 50's after 18 min. A fit that reaches the cap depends on the machine's speed, so
    # quick keeps m <= 10; the paper profile (its node budget and cap) keeps 20, 50 and 100.
    grid:
      seed: [0, 1, 2]
      planted.m: [5, 10]
      bilevel-learned.solver: [alternating, scip, bigm]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
      planted.m: [5, 10, 20, 50, 100]
      bilevel-learned.solver: [alternating, scip, bigm]
