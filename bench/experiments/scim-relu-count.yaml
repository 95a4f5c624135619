# The paper's sensitivity to the number of ReLU terms (appendix "Sensitivity Analysis",
# figure relu): the FOP fitted with K terms, judged without training on the expert's own
# evaluation episodes (held out from the demos) by its distance to the expert's decisions
# at the subgoals they attain, with the fit's loss, eps0 and time per solver.
name: scim-relu-count
description: >
  SCIM, two warehouses and six stores. bilevel-learned fits K ReLU terms to the demos
  with each inverse solver and is evaluated held out: at each state of the expert's
  evaluation episodes its FOP decides at the subgoal the expert's action attains;
  bilevel-original is the FOP without terms.
tasks:
  scim: {}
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
    # Budget at quick (the paper-at-one-commit rule), decided on measured fits before the
    # grid ran (seed 0, 20000 nodes, beside a grid on 2 cores): SCIP at K = 1 ran its 20000
    # nodes in 345 s and returned its alternating warm start's loss; at K = 8 it explored
    # 97 nodes (9.7 M simplex iterations) before the 3000 s wall-clock cap stopped it, so its
    # cells would either repeat the alternating ones or depend on the machine's speed, and
    # its 25 fits would take the grid far past 3 CPU-h. scip is left out, as on AV
    # (av-relu-count). Big-M stays: 3 s at K = 1, 65 s at K = 2 and 1619 s at K = 8 (each
    # stopped on optimality or its node limit, K = 8 at about half the cap), so its 25 fits
    # take about 3-3.6 CPU-h: the grid runs by seeds (parts, each its own name, committed in
    # reports/reference/parts/, the whole rendered from the parts with `bench report --from
    # PART --from PART`); seed 0's part took 27 min 38 s on 2 workers, big-M 615, 1096 and
    # 1025 s at K = 3, 5 and 8. On seed 1 big-M's K = 5 and 8 fits both reached the 3000 s
    # cap (their first 27 min alone, then beside a test run), and a fit that reaches the cap
    # gives a result that depends on the machine's speed; so quick keeps K = 1, 2 and 3 for
    # both solvers, as on AV (av-relu-count), and the paper profile keeps 5 and 8 and scip.
    # (This cut was made on seed 1's fit times, after seed 0's part, K = 5 and 8 included,
    # had been rendered; it follows AV's rule, a cost, not those numbers.)
    grid:
      seed: [0, 1, 2, 3, 4]
      bilevel-learned.K: [1, 2, 3]
      bilevel-learned.solver: [alternating, bigm]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
      bilevel-learned.K: [1, 2, 3, 5, 8]
      bilevel-learned.solver: [alternating, bigm, scip]
