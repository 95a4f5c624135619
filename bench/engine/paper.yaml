# The paper's tables and figures, in its order, each with the experiment that reproduces it
# (bench/experiments/<profile>/<experiment>.yaml) and the claim its section checks:
#   better: {a: method, b: method, metric: name}   a ahead of b (the metric's direction);
#           by: a grid axis tests it also at each value of the axis
#   flat: {metric: name, over: grid axis, method: name, within: fraction}
#         the method's means over the axis stay within that fraction of their largest
#   none: a text (a figure or table without a testable claim: what to read in it)
# and optionally the table of the report that the index shows (table: a metric, or
# decision-time; default: the claim's metric, else the report's first metric table).
- title: AV rebalancing, the main table (Table "AV rebalancing and mobile robot navigation")
  experiment: av-main
  claim: {better: {a: bilevel-learned, b: bilevel-original, metric: reward}}
- title: Supply chain inventory, the main table
  experiment: scim-main
  claim: {better: {a: bilevel-learned, b: bilevel-original, metric: reward}}
- title: Mobile robot navigation, the main table
  experiment: robot-main
  claim: {better: {a: bilevel-learned, b: bilevel-original, metric: travel_time_s}}
- title: Decision time per step, AV (the FOP against MPC)
  experiment: av-main
  table: decision-time
  claim: {none: "per-step time of each method"}
- title: Decision time per step, SCIM
  experiment: scim-main
  table: decision-time
  claim: {none: "per-step time of each method"}
- title: Decision time per step, robot
  experiment: robot-main
  table: decision-time
  claim: {none: "per-step time of each method"}
- title: Terminal-cost baselines on AV (appendix C.3.1)
  experiment: av-terminal-cost
  claim: {better: {a: bilevel-learned, b: impc-bilevel, metric: reward}}
- title: Distance of the rebalancing flows to MPC
  experiment: av-distance
  claim: {better: {a: bilevel-learned, b: bilevel-original, metric: cosine_similarity}}
- title: Data efficiency against imitation learning, AV
  experiment: av-imitation
  claim: {none: "the table by N: the learned lower level at N = 100 against imitation at N = 100, 500, 2000"}
- title: Data efficiency against imitation learning, SCIM (beyond the paper)
  experiment: scim-imitation
  claim: {none: "the table by N"}
- title: Data efficiency against imitation learning, robot (beyond the paper)
  experiment: robot-imitation
  claim: {none: "the table by N"}
- title: Bi-level-cvxpy on AV
  experiment: av-cvxpy
  claim: {better: {a: bilevel-learned, b: bilevel-cvxpy, metric: reward}}
- title: Bi-level-cvxpy on SCIM
  experiment: scim-cvxpy
  claim: {better: {a: bilevel-learned, b: bilevel-cvxpy, metric: reward}}
- title: Bi-level-cvxpy on the robot
  experiment: robot-cvxpy
  claim: {better: {a: bilevel-learned, b: bilevel-cvxpy, metric: travel_time_s}}
- title: Mobile robot navigation under a non-convex true cost
  experiment: robot-nonconvex
  claim: {better: {a: bilevel-learned, b: bilevel-original, metric: travel_time_s}}
- title: Robot reward shaping (c_u = 0.01, 0.05, 0.1)
  experiment: robot-reward-shaping
  claim: {better: {a: bilevel-learned, b: bilevel-original, metric: travel_time_s, by: c_u}}
- title: Sensitivity to the number of ReLU terms, AV (figure relu)
  experiment: av-relu-count
  claim: {flat: {metric: heldout_cosine_similarity, over: bilevel-learned.K, method: bilevel-learned, within: 0.05}}
- title: Sensitivity to the number of ReLU terms, SCIM
  experiment: scim-relu-count
  claim: {flat: {metric: heldout_cosine_similarity, over: bilevel-learned.K, method: bilevel-learned, within: 0.05}}
- title: Sensitivity to the number of ReLU terms, robot
  experiment: robot-relu-count
  claim: {flat: {metric: heldout_cosine_similarity, over: bilevel-learned.K, method: bilevel-learned, within: 0.05}}
- title: Sensitivity to noise in the demos, AV (figure noise)
  experiment: av-demo-noise
  claim: {flat: {metric: heldout_cosine_similarity, over: bilevel-learned.demo_noise, method: bilevel-learned, within: 0.05}}
- title: Sensitivity to noise in the demos, SCIM
  experiment: scim-demo-noise
  claim: {flat: {metric: heldout_cosine_similarity, over: bilevel-learned.demo_noise, method: bilevel-learned, within: 0.05}}
- title: Sensitivity to noise in the demos, robot
  experiment: robot-demo-noise
  claim: {flat: {metric: heldout_cosine_similarity, over: bilevel-learned.demo_noise, method: bilevel-learned, within: 0.05}}
- title: Learning from noisy demos beats the noisy demonstrator (+1.7% on AV)
  experiment: av-noisy-demos
  claim: {better: {a: bilevel-learned, b: noisy-expert, metric: reward, by: demo_noise}}
- title: Solve-time scaling against the dimension m (figure scaling)
  experiment: inverse-scaling-m
  claim: {none: "fit time per solver against m; where a solver reaches its budget"}
- title: Solve-time scaling against the number of terms K
  experiment: inverse-scaling-k
  claim: {none: "fit time per solver against K"}
- title: Solve-time scaling against the number of demos T
  experiment: inverse-scaling-t
  claim: {none: "fit time per solver against T"}
- title: Terminal-cost baselines on SCIM (beyond the paper)
  experiment: scim-terminal-cost
  claim: {none: "value-approx and inverse-mpc as shares of the oracle"}
- title: Terminal-cost baselines on the robot (beyond the paper)
  experiment: robot-terminal-cost
  claim: {none: "value-approx and inverse-mpc: success and travel time"}
- title: Terminal-cost variants on AV, horizon and stage cost (beyond the paper)
  experiment: av-terminal-variants
  claim: {none: "planning over N steps of the expert's model against the one-step controllers"}
- title: Imitation of the robot's subgoal against its action (beyond the paper)
  experiment: robot-imitation-target
  claim: {none: "the imitation target: the subgoal against the action"}
- title: AV on ten public cities (beyond the paper)
  experiment: av-cities
  table: pivot
  claim: {none: "the gap closed city by city, with the seeds on which bilevel-learned beats bilevel-original"}
- title: SCIM on the public one-factory presets (beyond the paper)
  experiment: scim-presets
  table: pivot
  claim: {none: "the gap closed preset by preset, with the seeds on which bilevel-learned beats bilevel-original, and the S-type rule at its own and at the public levels"}
- title: LQR, a task with a known optimum (beyond the paper)
  experiment: lqr-main
  claim: {none: "the regret of each method against the known optimum"}
- title: "Ablation: AV subgoal share"
  experiment: av-subgoal-share
  claim: {none: "the paper's share 1 against 0.5"}
- title: "Ablation: what the AV subgoal places (why AV differs, a)"
  experiment: av-subgoal-form
  claim: {none: "the paper's joint program against the public AMoD code's matched order, and the next step's available vehicles"}
- title: "Ablation: the AV demos' expert (why AV differs, b)"
  experiment: av-demo-expert
  claim: {none: "the MPC on the realized demand (the paper's) against the MPC on the expected rates"}
- title: "Ablation: where the AV demos come from (why AV differs, c)"
  experiment: av-demo-sampling
  claim: {none: "the first 20 expert steps against 20 spread over the demo episodes"}
- title: "Ablation: the AV stability weight (why AV differs, d)"
  experiment: av-stability-weight
  claim: {none: "bilevel-original at l = 0 against bilevel-learned's l = 0.01"}
- title: "Ablation: the AV RL budget (why AV differs, e)"
  experiment: av-rl-budget
  claim: {none: "the paper's 10000 A2C episodes at Adam 5e-5 against quick's 1000 at 1e-3"}
- title: "Ablation: the AV episode length (why AV differs, f)"
  experiment: av-episode-length
  claim: {none: "20 steps against the paper's 50"}
- title: "Ablation: AV number of demos"
  experiment: av-n-demos
  claim: {none: "20 against the paper's 100 demos"}
- title: "Ablation: AV inverse solver"
  experiment: av-inverse-solver
  claim: {none: "scip against alternating and bigm on the same demos"}
- title: "Ablation: SCIM store shelf cost"
  experiment: scim-shelf-cost
  claim: {none: "0.5 against 1.0"}
- title: "Ablation: SCIM tracking weights"
  experiment: scim-tracking-weights
  claim: {none: "estimated (the paper's) against fixed"}
- title: "Ablation: SCIM tracking penalty"
  experiment: scim-tracking-penalty
  claim: {none: "L1 (the paper's) against squared"}
- title: "Ablation: SCIM demo labels"
  experiment: scim-demo-labels
  claim: {none: "the expert's own orders (the paper's) against the neutral ones"}
- title: "Ablation: robot mirrored demos"
  experiment: robot-demo-mirror
  claim: {none: "raw demos (the paper's) against mirrored"}
- title: "Ablation: robot expert weights"
  experiment: robot-expert-weights
  claim: {none: "the expert paying the reward's c_u against the earlier 0.01"}
- title: "Ablation: value-approx sampled states"
  experiment: av-value-samples
  claim: {none: "the expert's states plus perturbed ones against the expert's states only"}
