# The paper's sensitivity to the number of ReLU terms (appendix "Sensitivity Analysis",
# figure relu): the FOP fitted with K terms, judged without training on the expert's own
# evaluation episodes (held out from the demos) by its distance to the expert's decisions
# at the subgoals they attain, with the fit's loss, eps0 and time per solver.
name: robot-relu-count
description: >
  Robot navigation on the training layouts. bilevel-learned fits K ReLU terms to the
  demos with each inverse solver and is evaluated held out: at each state of the
  expert's evaluation episodes its FOP decides at the subgoal the expert's action
  attains; bilevel-original is the FOP without terms.
tasks:
  robot: {}
methods:
  bilevel-original: {evaluation: held-out}
  bilevel-learned: {evaluation: held-out, demo_sampling: spread}
report:
  table: [heldout_cosine_similarity, heldout_manhattan_distance, heldout_relative_l1]
  figures:
    - {x: bilevel-learned.K, y: heldout_cosine_similarity}
    - {x: bilevel-learned.K, y: heldout_manhattan_distance}
profiles:
  smoke:
    grid:
      seed: [0]
      bilevel-learned.K: [1, 2]
      bilevel-learned.solver: [alternating]
  quick:
    # Budget at quick (the paper-at-one-commit rule), measured before the grid ran (seed 0,
    # K = 8, 20000 nodes, beside a grid on 2 cores): SCIP's fit took 455 s and big-M's 311 s,
    # both stopped on their node limit, each far from the 3000 s cap. If a fit's time grows
    # about linearly in K, the 50 fits take about 2.5 CPU-h (at most 25 x 766 s = 5.3 if every
    # K cost as much as 8): kept whole, by seeds if it runs long. (SCIP's own best there,
    # loss 0.551, was worse than its alternating warm start's 0.500, which it returned.)
    grid:
      seed: [0, 1, 2, 3, 4]
      bilevel-learned.K: [1, 2, 3, 5, 8]
      bilevel-learned.solver: [alternating, bigm, scip]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
      bilevel-learned.K: [1, 2, 3, 5, 8]
      bilevel-learned.solver: [alternating, bigm, scip]
