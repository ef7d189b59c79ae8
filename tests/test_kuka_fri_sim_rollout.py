"""Open-loop execution of a Cartesian trajectory through FRI and the controller."""

import numpy as np
import pytest

from bic_ros.kuka_fri_sim.rollout import execute_trajectory
from bic_ros.kuka_fri_sim.sim import BallInCupSim, SimConfig
from bic_ros.kuka_fri_sim.trajectory import minimum_jerk_strokes


def stroke(sim, dy=0.1, duration=0.4):
    start = sim.reset().tcp_position
    return minimum_jerk_strokes(start, [(duration, [0.0, dy, 0.0]), (0.1, [0.0, 0.0, 0.0])],
                                sim.config.cycle_time)


def test_pose_only_law_lags_behind_a_moving_setpoint_and_feedforward_removes_it():
    errors = {}
    for mode in ("none", "full"):
        sim = BallInCupSim(SimConfig(feedforward=mode))
        path = stroke(sim)
        result = execute_trajectory(sim, path, hold_time=0.2)
        assert result.positions.shape == path.shape and result.safety_stop is None
        assert not result.rejections
        errors[mode] = np.abs(result.tracking_error[:, 1]).max()
        np.testing.assert_allclose(result.positions[-1], path[-1], atol=2e-3)
    lag_bound = 2 * 0.7 * np.sqrt(sim.controller.cartesian_inertia[1, 1] / 5000) * 1.875 * 0.1 / 0.4
    assert 0.3 * lag_bound < errors["none"] < 1.5 * lag_bound  # ramp lag D v / K
    assert errors["full"] < 0.1 * errors["none"]


def test_no_crossing_when_the_ball_never_rises_and_shape_errors():
    sim = BallInCupSim()
    result = execute_trajectory(sim, stroke(sim, dy=0.02), hold_time=0.1)
    assert result.crossing is None and not result.ball_in_cup
    assert np.all(result.peak_joint_speed_ratio < 1.0)
    with pytest.raises(ValueError, match="positions"):
        execute_trajectory(sim, np.zeros((5, 2)))
    with pytest.raises(ValueError, match="quaternions"):
        execute_trajectory(sim, np.zeros((5, 3)), np.zeros((4, 4)))


def test_a_rollout_until_the_safety_stop_is_the_whole_rollout_up_to_the_stop():
    sim = BallInCupSim()
    start = sim.reset().tcp_position
    # 30 cm in 0.2 s: A-joints far past their rated speeds, the KRC stops the arm
    path = minimum_jerk_strokes(start, [(0.2, [0.0, 0.3, 0.0]), (0.5, [0.0, 0.0, 0.0])],
                                sim.config.cycle_time)
    whole = execute_trajectory(sim, path, hold_time=0.3)
    sim.reset()
    cut = execute_trajectory(sim, path, hold_time=0.3, until_safety_stop=True)
    n = len(cut.times)
    assert cut.safety_stop == whole.safety_stop is not None
    assert 0 < n < len(path) and cut.tracking_error.shape == (n, 3)
    for name in ("times", "positions", "quaternions_xyzw", "joint_positions", "joint_velocities"):
        np.testing.assert_array_equal(getattr(cut, name), getattr(whole, name)[:n])
    # it ends in the cycle the stop was raised in: the commands after it were refused, none of its own
    refused = [r for r in whole.rejections if r.startswith("safety stop active")]
    assert len(refused) == len(path) - n + round(0.3 / sim.config.cycle_time) and not cut.rejections
    np.testing.assert_array_less(cut.peak_joint_speed_ratio, whole.peak_joint_speed_ratio + 1e-12)
