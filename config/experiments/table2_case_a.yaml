# Thesis 6.3, Table 2 case A: 11 initial rollouts before the first update, importance sampling over
# the 8 best, 55 kernels per DMP, y and z perturbed (110 parameters), correlated noise (eqs 37-41)
# with beta annealing (eq 40), reward from the camera; 14 independent trials.
# Every experiment learns from the same demonstration, shipped in the repository (data/demos/README.md:
# recorded once with the simulated teacher, bringup.py --record-only), so A, B and the ablations
# start alike on any checkout: `shipped` is data/demos/teacher_demo under the ideal profile and
# data/demos/teacher_demo_realistic (the realistic teacher's) under `profile: realistic`.
name: table2_case_a
case: A
description: thesis case A, 11 initial rollouts
trials: 14
first_seed: 1
rollouts: 150
reward: vision
demo: shipped
set:
  logic.n_kernels: 55           # y and z perturbed: logic.yaml's perturbed_dofs default. (It cannot be
                                # passed here: bringup writes -p perturbed_dofs:=[y,z] and rcl reads y as a bool.)
  logic.n_best: 8
  logic.initial_rollouts: 11
  logic.success_streak: 5       # converged: 5 successes in a row
  logic.failure_window: 10      # failed: 10 counted rollouts in a row outside the 8 best
  logic.success_judge: vision   # success = the camera sees a downward crossing, then the ball in the cup
  power.noise: correlated
  power.algorithm: power
  power.anneal_beta: true
