# The paper's terminal-cost baselines on AV (appendix C.3.1, table av_terminal_cost_baselines):
# a quadratic terminal cost on the idle distribution after dispatch, fitted to the expert's
# cost-to-go (value-approx) or identified from its decisions by inverse KKT (inverse-mpc),
# acting alone or under the upper level (impc-bilevel), against the learned ReLU terms.
name: av-terminal-cost
description: >
  AV rebalancing on the synthetic city. value-approx and inverse-mpc act alone: the
  one-step FOP plus a quadratic terminal cost, fitted to the expert's cost-to-go or to
  its decisions; impc-bilevel trains the A2C-GNN over the FOP with inverse-mpc's
  terminal cost in place of bilevel-learned's ReLU terms (the same demos and RL budget);
  the expert MPC is the oracle.
tasks:
  av: {}
methods:
  mpc-oracle: {}
  no-rebalancing: {}
  value-approx: {}
  inverse-mpc: {}
  impc-bilevel: {}
  bilevel-learned: {}
reference: av_terminal_cost_baselines
report:
  table: [reward, served_demand]
  oracle: mpc-oracle
  compare:
    method: bilevel-learned
    metrics: [reward, served_demand]
profiles:
  smoke:
    grid:
      seed: [0]
  quick:
    grid:
      seed: [0, 1, 2, 3, 4]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
