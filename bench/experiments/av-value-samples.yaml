# Ablation of value-approx's fit: the expert's own states plus states off its path
# (perturbed_states, the default 100, as the method's source samples them) against the
# expert's states only (0, this project's earlier default), and an intercept per time step
# (value_intercept per-step, the default, chosen by `bench tune` on the tuning seeds: the
# study is in reports/reference/av-value-samples-quick/tune/) against the source's single V.
name: av-value-samples
description: >
  AV rebalancing on the synthetic city. value-approx fits its quadratic terminal cost to
  the expert's cost-to-go at the states the expert's decisions lead to, with or without
  100 states reached by perturbed decisions (noise 0.3 of the action's scale, the expert
  acting after them), with one intercept or one per time step; the controller acts
  alone. no-rebalancing is the floor, the expert the oracle.
tasks:
  av: {}
methods:
  mpc-oracle: {}
  no-rebalancing: {}
  value-approx: {}
grid:
  value-approx.perturbed_states: [100, 0]
  value-approx.value_intercept: [per-step, one]
reference: av_terminal_cost_baselines
report:
  table: [reward, served_demand]
  oracle: mpc-oracle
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
