# The paper's sensitivity to the number of ReLU terms (appendix "Sensitivity Analysis",
# figure relu): the FOP fitted with K terms, judged without training on the expert's own
# evaluation episodes (held out from the demos) by its distance to the expert's decisions
# at the subgoals they attain, with the fit's loss, eps0 and time per solver.
# scip is left out on AV: at the profile's node budget its fits would take days (on 20 AV
# demos a node costs 4-10 s, some nodes minutes, and the dual bound stays 0), and within 20
# nodes they return their alternating warm start (av-inverse-solver), so its cells would
# repeat the alternating ones.
name: av-relu-count
description: >
  AV rebalancing on the synthetic city. bilevel-learned fits K ReLU terms to the demos
  with each inverse solver and is evaluated held out: at each state of the expert's
  evaluation episodes its FOP decides at the subgoal the expert's action attains;
  bilevel-original is the FOP without terms.
tasks:
  av: {}
methods:
  bilevel-original: {evaluation: held-out}
  bilevel-learned: {evaluation: held-out}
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
    # Budget at quick (decided on measured fit times, before any held-out result was read):
    # at the profile's 20000 nodes the big-M MILP on seed 0 ran 1549 s at K = 2 unfinished
    # (stopped), half the 3000 s wall-clock cap, and a fit that reaches the cap gives a
    # result that depends on the machine; at 20 nodes, av-inverse-solver's budget, it took
    # 142-193 s at K = 2. So bigm gets 20 nodes here (alternating does not read fit_nodes);
    # alternating took 77, 313 and 502 s at K = 1, 2 and 3 on seed 0. Then, at 20 nodes on
    # seed 0 alone on 2 cores: alternating 95, 285, 347, 246 and 195 s at K = 1, 2, 3, 5
    # and 8; bigm 59, 183 and 332 s at K = 1, 2 and 3, and still running at K = 5 and 8
    # after 1988 and 1599 s (stopped). Five seeds of those two cells alone would be over
    # 4.9 CPU-h, past the 3 CPU-h that one experiment may take at quick, and a fit near the
    # 3000 s cap depends on the machine; so quick keeps K = 1, 2 and 3 for both solvers
    # (about 1300 s of fits a seed), and the paper profile keeps 5 and 8.
    methods:
      bilevel-learned: {fit_nodes: 20}
    grid:
      seed: [0, 1, 2, 3, 4]
      bilevel-learned.K: [1, 2, 3]
      bilevel-learned.solver: [alternating, bigm]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
      bilevel-learned.K: [1, 2, 3, 5, 8]
      bilevel-learned.solver: [alternating, bigm]
