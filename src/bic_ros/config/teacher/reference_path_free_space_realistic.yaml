strokes:
- - 0.23701
  - -0.02856
  - 0.00465
  - 0.05337
- - 0.55203
  - 0.03615
  - -0.14593
  - 0.00709
- - 0.59376
  - 0.01156
  - 0.23716
  - -0.05368
- - 0.48036
  - 0.05999
  - -0.12061
  - 0.02577
- - 0.27087
  - -0.01459
  - -0.05942
  - 0.01263
hold_time: 1.0
meta:
  found_by: scripts/find_teacher_path.py --profile realistic --free-space --max-joint-speed
    0.8 --max-joint-position 0.8 --nominal-evals 1500 --robust-evals 0 --test-trials
    20
  seed: 1
  method: 'CMA-ES through demonstrate(): stage 1 nominal only (no stage 2)'
  profile: realistic
  free_space: true
  hand: the realistic profile's teacher parameters
  rollouts: 1643
  wall_time_s: 1232.1
  search_cost:
    nominal_stage_1: -0.9777
    robust_last_generation_median: null
  nominal:
    ball_in_cup: true
    rim_distance_m: -0.0116
    peak_cup_speed_mps: 1.19
    peak_cup_acceleration_mps2: 13.81
    ball_entry_speed_mps: 0.212
    peak_joint_speed_ratio:
    - 0.557
    - 0.471
    - 0.51
    - 0.747
    - 0.222
    - 0.685
    - 0.636
  success_rate:
    eps 0%: 0.15
    eps 1%: 0.0
    eps 2%: 0.0
    eps 3%: 0.0
    eps 5%: 0.0
    hand K x 0.75: 0.0
    hand K x 1.25: 0.0
    feedback delay + 50 ms: 0.0
  success_test: '20 trials per eps (10 per hand variation): stroke parameters x (1
    + eps N(0,1)), fresh tremor seed, ball offset std 0.001 m'
