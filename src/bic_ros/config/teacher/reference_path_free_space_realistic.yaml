strokes:
- - 0.22246
  - -0.00113
  - -0.01384
  - 0.08453
- - 0.57977
  - -0.05542
  - -0.1992
  - -0.00022
- - 0.54214
  - -0.07907
  - 0.11692
  - 0.04851
- - 0.46427
  - 0.00021
  - -0.06385
  - 0.05091
- - 0.26912
  - -0.06125
  - -0.02082
  - -0.05823
hold_time: 1.0
meta:
  found_by: scripts/find_teacher_path.py --profile realistic --free-space --max-joint-speed
    0.8 --nominal-evals 1500 --robust-evals 0 --test-trials 20
  seed: 1
  method: 'CMA-ES through demonstrate(): stage 1 nominal only (no stage 2)'
  profile: realistic
  free_space: true
  hand: the realistic profile's teacher parameters
  rollouts: 1643
  wall_time_s: 1079.8
  search_cost:
    nominal_stage_1: -0.9852
    robust_last_generation_median: null
  nominal:
    ball_in_cup: true
    rim_distance_m: 0.0011
    peak_cup_speed_mps: 1.123
    peak_cup_acceleration_mps2: 10.87
    ball_entry_speed_mps: 0.2
    peak_joint_speed_ratio:
    - 0.561
    - 0.604
    - 0.561
    - 0.589
    - 0.252
    - 0.649
    - 0.659
  success_rate:
    eps 0%: 0.35
    eps 1%: 0.3
    eps 2%: 0.1
    eps 3%: 0.05
    eps 5%: 0.05
    hand K x 0.75: 0.0
    hand K x 1.25: 0.0
    feedback delay + 50 ms: 0.0
  success_test: '20 trials per eps (10 per hand variation): stroke parameters x (1
    + eps N(0,1)), fresh tremor seed, ball offset std 0.001 m'
