"""Replaying the learned (unperturbed) DMP through the simulator: the thesis' Figure 33.

The thesis replayed the DMP learned from the demonstration 20 times on the robot and measured
how far the ball missed the cup (mean 24.5 cm). Here each replay runs the same commanded
trajectory, ``BallInCupPolicy(demo).trajectory(None, cycle_time)``, through a fresh
:class:`~bic_ros.kuka_fri_sim.BallInCupSim` as the logic node does (move to start, reset the
ball, stream one pose per FRI cycle, hold the last pose). The simulation is deterministic, so
the only thing that differs between replays is the ball's start: replay k draws a horizontal
offset of the hanging ball, N(0, ``ball_position_noise``²) per axis, from seed k. A trial of
another simulation profile is replayed under that profile (its ``fri_sim`` parameters).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bic_ros.demo_bag import Demo
from bic_ros.kuka_fri_sim import BallInCupSim, RolloutResult, execute_trajectory
from bic_ros.params.nodes import FRI_SIM, SCHEMAS, sim_config
from bic_ros.params.profiles import DEFAULT_PROFILE, load_profile
from bic_ros.policy import PLANE_DOFS, BallInCupPolicy, CommandedTrajectory


@dataclass(frozen=True)
class Replay:
    """One replay: its seed, the signed miss in y at the first downward rim crossing (None: the ball
    never came down through the rim height), whether the ball settled in the cup, the run, and the
    miss the trial's reward measures (``|dy|``; in free space ``|(dx, dy)|``)."""

    seed: int
    crossing_distance: float | None
    ball_in_cup: bool
    result: RolloutResult
    miss: float | None


def check_replay_arguments(n_replays: int, ball_position_noise: float, hold_time: float = 0.0) -> None:
    """ValueError unless ``n_replays >= 1``, ``ball_position_noise >= 0`` and ``hold_time >= 0`` (a
    caller that writes before it replays checks first)."""
    if n_replays < 1 or not ball_position_noise >= 0 or not hold_time >= 0:
        raise ValueError(f"need n_replays >= 1, ball_position_noise >= 0 and hold_time >= 0, got "
                         f"{n_replays}, {ball_position_noise}, {hold_time}")


def replay_learned_dmp(demo: Demo, n_replays: int = 20, ball_position_noise: float = 0.005,
                       n_kernels: int = 55, hold_time: float = 1.5, cycle_time: float = 0.01,
                       profile: str = DEFAULT_PROFILE, perturbed: Sequence[str] = PLANE_DOFS
                       ) -> tuple[CommandedTrajectory, list[Replay]]:
    """Run the learned DMP ``n_replays`` times under simulation ``profile``; returns the commanded
    trajectory and the replays. ``perturbed``: the trial's DoFs (with x, free space: the x DMP too)."""
    check_replay_arguments(n_replays, ball_position_noise, hold_time)
    commanded = BallInCupPolicy(demo, n_kernels, perturbed=perturbed).trajectory(None, cycle_time)
    values = {**FRI_SIM.defaults(), **load_profile(profile, SCHEMAS).get("fri_sim", {}),
              "cycle_time": cycle_time, "ball_position_noise": ball_position_noise, "camera_enabled": False}
    replays = []
    for seed in range(n_replays):
        sim = BallInCupSim(sim_config({**values, "seed": seed}))
        try:
            sim.move_to_start(wait=True)
            sim.reset_ball()
            result = execute_trajectory(sim, commanded.positions, commanded.quaternions, hold_time=hold_time)
        finally:
            sim.close()
        crossing = result.crossing
        distance = None if crossing is None else float(crossing.distance)
        miss = None if crossing is None else float(np.hypot(crossing.distance, crossing.x_distance)
                                                   if "x" in perturbed else abs(crossing.distance))
        replays.append(Replay(seed, distance, bool(result.ball_in_cup), result, miss))
    return commanded, replays


def miss_statistics(replays: list[Replay]) -> dict:
    """Mean and spread of |miss| over the replays that crossed the rim, and the counts."""
    misses = np.array([r.miss for r in replays if r.miss is not None])
    return {"replays": len(replays), "crossed": int(misses.size),
            "in_cup": sum(r.ball_in_cup for r in replays),
            "mean_abs_miss": float(misses.mean()) if misses.size else None,
            "std_abs_miss": float(misses.std(ddof=1)) if misses.size > 1 else None,
            "min_abs_miss": float(misses.min()) if misses.size else None,
            "max_abs_miss": float(misses.max()) if misses.size else None}
