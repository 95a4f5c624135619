method: bilevel-learned
metric: reward
direction: maximize
value: 8037.7322152644665
params:
  restarts: 0
trials: 2
seeds:
- 1000
- 1001
