method: bilevel-learned
metric: reward
direction: maximize
value: 8028.451793247445
params:
  fit_tol: 0.0001
trials: 2
seeds:
- 1000
- 1001
