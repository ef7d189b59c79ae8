strokes:
- - 0.43103
  - -0.07888
  - 0.21288
  - 0.09929
- - 0.66428
  - 0.07799
  - -0.23179
  - -0.03159
- - 0.68059
  - -0.06813
  - 0.29564
  - 0.00342
- - 0.35446
  - 0.01189
  - -0.0946
  - 0.18507
- - 0.26566
  - -0.0582
  - -0.02857
  - -0.06495
hold_time: 1.0
meta:
  found_by: scripts/find_teacher_path.py --free-space --nominal-evals 1500 --robust-evals
    0 --test-trials 20
  seed: 1
  method: 'CMA-ES through demonstrate(): stage 1 nominal only (no stage 2)'
  profile: ideal
  free_space: true
  hand: the ideal profile's teacher parameters
  rollouts: 1643
  wall_time_s: 714.2
  search_cost:
    nominal_stage_1: -0.9767
    robust_last_generation_median: null
  nominal:
    ball_in_cup: true
    rim_distance_m: -0.0091
    peak_cup_speed_mps: 1.3
    peak_cup_acceleration_mps2: 13.05
    ball_entry_speed_mps: 0.285
    peak_joint_speed_ratio:
    - 0.803
    - 0.692
    - 0.817
    - 0.89
    - 0.244
    - 0.624
    - 0.824
  success_rate:
    eps 0%: 0.8
    eps 1%: 0.4
    eps 2%: 0.2
    eps 3%: 0.1
    eps 5%: 0.1
    hand K x 0.75: 0.0
    hand K x 1.25: 0.9
    feedback delay + 50 ms: 1.0
  success_test: '20 trials per eps (10 per hand variation): stroke parameters x (1
    + eps N(0,1)), fresh tremor seed, ball offset std 0.001 m'
