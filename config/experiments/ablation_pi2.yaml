# Case A with PI2 (Algorithm 5, episodic: one terminal reward per rollout, no time basis) in the
# PoWER node, with the settings the via-point benchmark uses for PI2 (src/bic_ros/power/via_point.py):
# batches of 10 rollouts around one theta, the 5 best earlier rollouts reused in every update,
# beta *= 1.1 per update (Sigma = gamma R^-1 / beta shrinks, as beta annealing does for PoWER).
# logic.initial_rollouts has no effect on PI2 (it is PoWER's n_initial). Same seeds as case A.
# Run with 8 trials (case A's seeds 1-8) and a 100-rollout limit to fit this 2-core machine's budget;
# case A's trials on the same seeds all ended (converged or failed) within 61 rollouts.
extends: table2_case_a.yaml
trials: 8
rollouts: 100
name: ablation_pi2
baseline: table2_case_a
description: case A with power.algorithm=pi2 (batches of 10, 5 reused, beta x1.1 per update)
set:
  power.algorithm: pi2
  power.anneal_beta: false
  power.batch_size: 10
  power.n_reuse: 5
  power.beta_growth: 1.1
