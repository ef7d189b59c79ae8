"""Ballistic tosses through the rim in 3-D, rendered by both Kinects, against the simulator's truth.

The fused-vision bench (``scripts/bench_vision_fused.py``) and its end-to-end test throw the ball
from a state of free flight (string slack, arm holding still) so that its centre comes down through
the rim height at a chosen miss ``(dx, dy)`` and time; the simulator renders both Kinects at their
own frame clocks and detects the true crossing every 1 ms physics step. The true ``dy`` is the
simulator's (:class:`~bic_ros.kuka_fri_sim.ground_truth.RimCrossing`); the true ``dx`` is the
flight's x at that time (the simulator's detector reports y only; before the crossing the flight is
ballistic, ``x(t) = x₀ + v_x t``, no drag in the ideal profile).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bic_ros.kuka_fri_sim.camera import KinectSpec
from bic_ros.kuka_fri_sim.sim import BallInCupSim
from bic_ros.learning.inprocess import camera_view
from bic_ros.vision.detector import DetectorParams
from bic_ros.vision.fused_episode import FusedVisionEpisode
from bic_ros.vision.fusion import FusionParams

GRAVITY = 9.81
#: Above this distance from the string's anchor the string could go taut: no free flight (string
#: 0.42 m, the anchor at the cup bottom 5 cm below the rim, a margin of 2 cm).
FREE_FLIGHT_RADIUS = 0.40
Frames = list[tuple[np.ndarray, np.ndarray, float]]


@dataclass(frozen=True)
class Toss:
    """A free flight whose centre crosses the rim height moving down at ``crossing_time`` (s after the
    start) at ``miss`` (dx, dy) from the rim centre ``rim`` (world, m)."""

    rim: tuple[float, float, float]
    miss: tuple[float, float]
    horizontal_velocity: tuple[float, float]
    drop_height: float
    crossing_time: float

    @property
    def crossing_velocity(self) -> np.ndarray:
        return np.array([*self.horizontal_velocity, -math.sqrt(2 * GRAVITY * self.drop_height)])

    def ball(self, t: float) -> np.ndarray:
        """Ball centre at ``t`` s after the start (ballistic)."""
        tau = t - self.crossing_time
        crossing = np.array(self.rim) + [self.miss[0], self.miss[1], 0.0]
        return crossing + self.crossing_velocity * tau - [0.0, 0.0, 0.5 * GRAVITY * tau * tau]

    @property
    def start_velocity(self) -> np.ndarray:
        return self.crossing_velocity + [0.0, 0.0, GRAVITY * self.crossing_time]

    def free_flight(self) -> bool:
        """The string stays slack until just after the crossing."""
        anchor = np.array(self.rim) - [0.0, 0.0, 0.05]
        return all(np.linalg.norm(self.ball(t) - anchor) <= FREE_FLIGHT_RADIUS
                   for t in np.linspace(0.0, self.crossing_time + 0.05, 30))


def random_toss(rng: np.random.Generator, rim: np.ndarray, kind: str) -> Toss:
    """A toss of ``kind``: "catch" (|miss| < 2.5 cm), "fast" (2.3-3 m/s across) or "miss" (6-25 cm
    off); the miss and the horizontal velocity point anywhere in the horizontal plane."""
    radius = rng.uniform(0.0, 0.025) if kind == "catch" else rng.uniform(0.06, 0.25)
    speed = rng.uniform(2.3, 3.0) if kind == "fast" else rng.uniform(0.0, 1.5)
    bearing, heading = rng.uniform(0.0, 2 * math.pi, size=2)
    return Toss(rim=tuple(map(float, rim)), miss=(radius * math.cos(bearing), radius * math.sin(bearing)),
                horizontal_velocity=(speed * math.cos(heading), speed * math.sin(heading)),
                drop_height=rng.uniform(0.25, 0.35) if kind == "fast" else rng.uniform(0.05, 0.3),
                crossing_time=(0.12 if kind == "fast" else 0.2) + rng.uniform(0.0, 1 / 30))


def render_toss(sim: BallInCupSim, toss: Toss, seed: int) -> tuple[dict[str, Frames], tuple | None]:
    """Both Kinects' frames ``{camera: [(rgb, depth, stamp), ...]}`` of one toss and the true
    ``(t_c, dx, dy)`` (None: the simulator saw no downward crossing)."""
    sim.reset(seed)
    start = sim.time
    sim.data.qpos[sim.index.ball_qpos] = np.concatenate([toss.ball(0.0), [1.0, 0.0, 0.0, 0.0]])
    sim.data.qvel[sim.index.ball_dof] = np.concatenate([toss.start_velocity, [0.0, 0.0, 0.0]])
    frames: dict[str, Frames] = {spec.name: [] for spec in sim.config.cameras}
    for _ in range(round((toss.crossing_time + 0.15) / sim.config.cycle_time)):
        for frame in sim.cycle(None).frames:
            frames[frame.camera].append((frame.rgb, frame.depth, frame.time))
    truth = sim.ground_truth().crossing
    if truth is None:
        return frames, None
    dx = toss.ball(truth.time - start)[0] - toss.rim[0]
    return frames, (truth.time, float(dx), truth.distance)


def undisturbed(toss: Toss, truth: tuple | None, tolerance_m: float = 0.002) -> bool:
    """The simulator's crossing is the planned one (within ``tolerance_m`` in y and the time the ball
    takes to fall that far): nothing (the cup's outside, the string) touched the ball before it, so
    the flight's x is the true one."""
    if truth is None:
        return False
    time, _, dy = truth
    fall_time = tolerance_m / math.sqrt(2 * GRAVITY * toss.drop_height)
    return abs(dy - toss.miss[1]) <= tolerance_m and abs(time - toss.crossing_time) <= max(fall_time, 0.001)


def measure_fused(frames: dict[str, Frames], specs: tuple[KinectSpec, KinectSpec],
                  params: DetectorParams | None = None, fusion: FusionParams | None = None,
                  clock_offset_s: float = 0.0, drop: tuple[str, ...] = ()) -> dict:
    """The fused episode of one toss's frames (the first spec is the reference view).

    ``clock_offset_s`` is added to the second camera's stamps (an error of its clock against the
    first's); the views named in ``drop`` get no frames (a lost camera).
    """
    episode = FusedVisionEpisode(specs[0].name, specs[1].name, params, fusion)
    for spec in specs:
        intrinsics, pose = camera_view(spec)
        episode.set_intrinsics(spec.name, intrinsics)
        episode.set_pose(spec.name, pose)
    episode.start()
    offsets = {specs[0].name: 0.0, specs[1].name: clock_offset_s}
    stream = sorted(((stamp + offsets[name], name, rgb, depth) for name in offsets if name not in drop
                     for rgb, depth, stamp in frames[name]), key=lambda item: item[:2])  # arrival order
    for stamp, name, rgb, depth in stream:
        episode.update(name, rgb, depth, stamp)
    return episode.finish()
