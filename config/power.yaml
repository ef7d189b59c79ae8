# PoWER node (python -m bic_ros.nodes.power_node); n_best and n_initial come from the logic's init request
power:
  ros__parameters:
    algorithm: power            # power | pi2 | erwr | vpg | enac
    noise: correlated           # must match the logic node's
    beta_mode: shrink           # shrink: Sigma = gamma R^-1 / beta (the thesis' text); literal: gamma beta R^-1 (eq 39)
    anneal_beta: true           # beta from eq 40 over the j best rewards
    n_best: 8
    n_initial: 0
    batch_size: 1               # rollouts per update: 1 for PoWER (Algorithm 4); PI2/eRWR/VPG/eNAC weigh a batch
    n_reuse: 0                  # PI2 only: best earlier rollouts that join each batch
    beta_growth: 1.0            # beta *= this after every update (not with anneal_beta, which sets it from eq 40)
    state_file: ""              # set by bringup to <run_dir>/power_state.npz
    seed: 0
