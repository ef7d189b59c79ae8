# The last three seeds of config/experiments/ablation_pi2_realistic.yaml, run again from their start
# on a new host after the first run's results directory was lost (README.md, "The PI² ablation").
# The same experiment name, so its trials land in the same results directory layout.
extends: ../../../../config/experiments/ablation_pi2_realistic.yaml
name: ablation_pi2_realistic
baseline: table2_case_a_realistic
description: case A realistic with power.algorithm=pi2 (batches of 10, 5 reused, beta x1.1 per update)
trials: 3
seeds: [12, 13, 14]
