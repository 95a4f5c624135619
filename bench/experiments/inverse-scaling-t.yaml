# The paper's solve-time scaling of the inverse problem (appendix "Scalability
# Discussions", figure scaling): the fit's wall time against the number T of demos (m = 10, K = 2),
# per solver, on planted instances whose expert pays two known ReLU terms. Each fit stops on
# its deterministic budget (the profile's descents, steps and branch-and-bound nodes); the
# wall-clock cap only guards, and a fit that reaches it is marked capped in the report.
# Budget at quick: the grid keeps T = 32. Before it ran, SCIP's fits at T = 32 took 1031 s
# (seed 0), 1431 s and 1758 s (seeds 1 and 2, side by side on 2 workers), every one on its
# node limit: under 60% of the 3000 s cap, which the other scaling grids keep clear of.
name: inverse-scaling-t
description: >
  Planted resource allocations: the expert solves the FOP with two known ReLU terms;
  bilevel-learned fits its terms to the expert's decisions with each inverse solver and
  is judged held out on the expert's own evaluation episodes.
tasks:
  planted: {m: 10}
methods:
  bilevel-learned: {evaluation: held-out, K: 2}
report:
  table: [fit.solve_time_s, heldout_relative_l1]
  figures:
    - {x: bilevel-learned.n_demos, y: fit.solve_time_s, hue: bilevel-learned.solver}
    - {x: bilevel-learned.n_demos, y: heldout_relative_l1, hue: bilevel-learned.solver}
profiles:
  smoke:
    grid:
      seed: [0]
      bilevel-learned.n_demos: [4, 8]
      bilevel-learned.solver: [alternating, bigm]
  quick:
    grid:
      seed: [0, 1, 2]
      bilevel-learned.n_demos: [4, 8, 16, 32]
      bilevel-learned.solver: [alternating, scip, bigm]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
      bilevel-learned.n_demos: [4, 8, 16, 32, 64]
      bilevel-learned.solver: [alternating, scip, bigm]
