# Case A with beta held at 1 (no eq 40): the exploration never shrinks as the rewards grow.
# Run with 8 trials (case A's seeds 1-8) and a 100-rollout limit to fit this 2-core machine's budget;
# case A's trials on the same seeds all ended (converged or failed) within 61 rollouts.
extends: table2_case_a.yaml
trials: 8
rollouts: 100
name: ablation_no_beta_annealing
baseline: table2_case_a
description: case A with beta fixed at 1 (no eq 40 annealing)
set:
  power.anneal_beta: false
