strokes:
- - 0.25008
  - 0.01324
  - -0.04556
  - 0.08163
- - 0.57685
  - -0.0816
  - -0.1762
  - -0.04688
- - 0.69725
  - -0.00166
  - 0.17947
  - 0.094
- - 0.27264
  - 0.01436
  - 0.00581
  - 0.0072
- - 0.31993
  - -0.01145
  - -0.02208
  - -0.08205
hold_time: 1.0
meta:
  found_by: scripts/find_teacher_path.py --profile realistic --free-space --nominal-evals
    1500 --robust-evals 0 --test-trials 20
  seed: 1
  method: 'CMA-ES through demonstrate(): stage 1 nominal only (no stage 2)'
  profile: realistic
  free_space: true
  hand: the realistic profile's teacher parameters
  rollouts: 1643
  wall_time_s: 2155.5
  search_cost:
    nominal_stage_1: -0.965
    robust_last_generation_median: null
  nominal:
    ball_in_cup: true
    rim_distance_m: 0.0018
    peak_cup_speed_mps: 1.106
    peak_cup_acceleration_mps2: 12.46
    ball_entry_speed_mps: 0.659
    peak_joint_speed_ratio:
    - 0.539
    - 0.674
    - 0.561
    - 0.867
    - 0.329
    - 0.946
    - 0.622
  success_rate:
    eps 0%: 0.2
    eps 1%: 0.0
    eps 2%: 0.0
    eps 3%: 0.0
    eps 5%: 0.0
    hand K x 0.75: 0.0
    hand K x 1.25: 0.1
    feedback delay + 50 ms: 0.0
  success_test: '20 trials per eps (10 per hand variation): stroke parameters x (1
    + eps N(0,1)), fresh tremor seed, ball offset std 0.001 m'
