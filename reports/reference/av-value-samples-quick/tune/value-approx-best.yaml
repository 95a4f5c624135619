method: value-approx
metric: reward
direction: maximize
value: 4575.884312517347
params:
  value_intercept: per-step
  perturbed_states: 100
trials: 6
seeds:
- 1000
- 1001
