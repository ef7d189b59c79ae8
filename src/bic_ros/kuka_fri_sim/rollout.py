"""Execute a whole Cartesian trajectory open loop through FRI and the impedance controller.

Separate from evaluating it (as dmpbbo separates performing a rollout from judging it): the
result holds the measured trajectory and the ground truth (first downward rim crossing, ball in
the cup after settling); a reward is computed elsewhere.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from .fri import FriState
from .ground_truth import RimCrossing
from .sim import BallInCupSim, CartesianCommand


@dataclass(frozen=True)
class RolloutResult:
    """Measured trajectory (one row per FRI cycle of the commanded path) and ground truth.

    ``peak_joint_speed_ratio`` / ``peak_joint_torque_ratio`` / ``peak_joint_position_ratio`` are
    the largest |qd|/limit, |tau_cmd|/limit and |q|/software limit per joint over the rollout
    (checked every physics step).
    """

    times: np.ndarray
    commanded_positions: np.ndarray
    positions: np.ndarray
    quaternions_xyzw: np.ndarray
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    crossing: RimCrossing | None
    ball_in_cup: bool
    safety_stop: str | None
    rejections: tuple[str, ...]
    peak_joint_speed_ratio: np.ndarray
    peak_joint_torque_ratio: np.ndarray
    peak_joint_position_ratio: np.ndarray

    @property
    def tracking_error(self) -> np.ndarray:
        """Measured minus commanded TCP position per cycle, (n, 3) m."""
        return self.positions - self.commanded_positions


def _twists(positions: np.ndarray, quaternions_wxyz: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Finite-difference TCP twists (n, 6) and their rates (n, 6) along the sampled path."""
    linear = np.gradient(positions, dt, axis=0)
    angular = np.zeros_like(positions)
    step = np.zeros(3)
    for k in range(len(positions) - 1):
        mujoco.mju_subQuat(step, quaternions_wxyz[k + 1], quaternions_wxyz[k])
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, quaternions_wxyz[k])
        angular[k] = rot.reshape(3, 3) @ step / dt
    angular[-1] = angular[-2] if len(positions) > 1 else 0.0
    twist = np.hstack([linear, angular])
    return twist, np.gradient(twist, dt, axis=0)


def execute_trajectory(sim: BallInCupSim, positions: ArrayLike, quaternions_xyzw: ArrayLike | None = None, *,
                       hold_time: float = 1.0, until_safety_stop: bool = False) -> RolloutResult:
    """Stream a sampled pose trajectory, one pose per FRI cycle, then hold the last pose.

    Performs the FRI handshake first (commanding the first pose until command mode is on),
    streams the poses, holds the final pose for ``hold_time`` and reports whether the ball is
    then settled in the cup. With ``SimConfig.feedforward`` other than "none", the commands carry
    finite-difference twists and accelerations of the path.

    Parameters
    ----------
    sim : BallInCupSim
        Typically just reset; the arm should rest near ``positions[0]``.
    positions : array (n, 3)
        Commanded TCP positions at the FRI rate, m.
    quaternions_xyzw : array (n, 4) or None
        Commanded orientations; None keeps the current measured orientation.
    hold_time : float
        Time the last pose is held afterwards, s.
    until_safety_stop : bool
        End the rollout at the cycle in which the KRC raised a safety stop (the rows and the
        peaks then end there): for a caller that needs only whether and why it stopped, such as
        the pre-flight twin, the braked rest of the path changes nothing.
    """
    p = np.asarray(positions, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
        raise ValueError(f"positions must have shape (n >= 2, 3), got {p.shape}")
    first = sim.cycle()
    if quaternions_xyzw is None:
        quats = np.tile(first.tcp_quaternion_xyzw, (len(p), 1))
    else:
        quats = np.asarray(quaternions_xyzw, dtype=float)
        if quats.shape != (len(p), 4):
            raise ValueError(f"quaternions_xyzw must have shape ({len(p)}, 4), got {quats.shape}")
    velocity = acceleration = [None] * len(p)
    if sim.config.feedforward != "none":
        velocity, acceleration = _twists(p, quats[:, [3, 0, 1, 2]], sim.config.cycle_time)
    commands = [CartesianCommand(p[k], quats[k], np.zeros(6), velocity[k], acceleration[k])
                for k in range(len(p))]
    hold = CartesianCommand(p[-1], quats[-1], np.zeros(6), np.zeros(6), np.zeros(6))
    start = CartesianCommand(p[0], quats[0], np.zeros(6), np.zeros(6), np.zeros(6))

    sim.request_command_mode()
    for _ in range(sim.fri.handshake_cycles + 1):
        if sim.cycle(start).fri_state is FriState.COMMAND:
            break
    sim.safety.reset_peaks()
    rows, rejections = [], []
    held = itertools.repeat(hold, round(hold_time / sim.config.cycle_time))
    for k, command in enumerate(itertools.chain(commands, held)):
        m = sim.cycle(command)
        if k < len(commands):
            rows.append(m)
        if m.rejection is not None:
            rejections.append(m.rejection)
        if until_safety_stop and m.safety_stop is not None:
            break
    truth = sim.ground_truth()
    return RolloutResult(
        times=np.array([r.time for r in rows]),
        commanded_positions=p[:len(rows)],
        positions=np.array([r.tcp_position for r in rows]),
        quaternions_xyzw=np.array([r.tcp_quaternion_xyzw for r in rows]),
        joint_positions=np.array([r.joint_positions for r in rows]),
        joint_velocities=np.array([r.joint_velocities for r in rows]),
        crossing=truth.crossing,
        ball_in_cup=truth.ball_settled_in_cup,
        safety_stop=sim.safety.stop_reason,
        rejections=tuple(rejections),
        peak_joint_speed_ratio=sim.safety.peak_velocity_ratio.copy(),
        peak_joint_torque_ratio=sim.safety.peak_torque_ratio.copy(),
        peak_joint_position_ratio=sim.safety.peak_position_ratio.copy(),
    )
