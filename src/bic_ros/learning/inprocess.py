"""The rollout executor without DDS: simulator, Kinect render and detector in one process.

:class:`InProcessExecutor` performs a rollout with exactly the calls the node graph makes on the
simulator in lock-step (``/fri/clear_safety_stop``, ``/fri/move_to_start``, ``/sim/reset_ball``,
friStart, one commanded pose per measurement as :class:`~bic_ros.nodes.fri_client.TrajectoryStreamer`
answers it, friStop, ``/sim/ground_truth``), so a seed gives the graph's rollouts bit for bit
with the ground-truth reward. Every Kinect frame of the rollout reaches the detector (the graph's
best-effort image delivery may drop some), so vision-reward results agree in distribution only.
With ``fused`` (free space, issue 19) both Kinects' frames reach the vision node's fused episode.
"""

from __future__ import annotations

import time

import numpy as np

from bic_ros.kuka_fri_sim import BallInCupSim, CartesianCommand, FriState, SimConfig
from bic_ros.kuka_fri_sim.camera import KinectSpec
from bic_ros.kuka_fri_sim.sim import stamp_ns  # the stamps the graph's fri_sim node gives
from bic_ros.learning.executor import Observation, RolloutInterrupted, sample_index, sample_measured
from bic_ros.vision import CameraIntrinsics, DetectorParams, EpisodeDetector
from bic_ros.vision.episode import VisionEpisode
from bic_ros.vision.fused_episode import FusedVisionEpisode
from bic_ros.vision.fusion import CameraPose


def stamp_seconds(ns: int) -> float:
    """The seconds the vision node reads back from such a stamp."""
    return ns // 1_000_000_000 + 1e-9 * (ns % 1_000_000_000)


def camera_view(spec: KinectSpec) -> tuple[CameraIntrinsics, CameraPose]:
    """A simulated Kinect's calibration: intrinsics and extrinsics (exact: the simulator's own, as the
    fri_sim node publishes them on ``camera_info`` and the latched camera pose)."""
    return (CameraIntrinsics.from_camera_info(spec.intrinsics.ravel(), spec.width, spec.height),
            CameraPose(spec.world_to_optical, np.asarray(spec.position, dtype=float)))


class InProcessExecutor:
    """Perform rollouts on an in-process :class:`BallInCupSim` (see the module docstring).

    Parameters
    ----------
    config : SimConfig
        The simulator's configuration (the fri_sim node's parameters); ``camera_enabled`` decides
        whether frames are rendered and measured.
    vision : DetectorParams, optional
        The vision node's detector settings.
    in_cup_frames : int
        Frames the ball must be seen inside the cup at the end (the vision node's parameter).
    compared_vision : DetectorParams, optional
        A second detector fed the same frames, for comparing detector settings on identical
        rollouts: its outcome is the vision outcome's ``compared`` entry (never the reward).
    fused : bool
        Measure with both Kinects fused (the vision node's ``fused``; needs ``config.side_camera``).

    Attributes
    ----------
    cpu_time : dict
        CPU seconds (``time.process_time``) spent so far in the Kinect render (``render``) and in
        the detector (``detector``): the floor of a vision-reward experiment's time.
    """

    def __init__(self, config: SimConfig, vision: DetectorParams | None = None,
                 in_cup_frames: int = 10, compared_vision: DetectorParams | None = None,
                 fused: bool = False) -> None:
        self.sim = BallInCupSim(config)
        self.sim.reset(config.seed)  # as the fri_sim node does at start-up
        self.cycle_time = config.cycle_time
        self._cycle_ns = stamp_ns(config.cycle_time)
        self.vision: VisionEpisode | FusedVisionEpisode | None = None
        self.compared: VisionEpisode | FusedVisionEpisode | None = None
        self.cpu_time = {"render": 0.0, "detector": 0.0}
        side = (config.side_camera.name,) if fused and config.side_camera is not None else ()
        self._views = (config.camera.name, *side)  # the Kinects whose frames the vision measures
        if fused and config.camera_enabled:
            if config.side_camera is None:
                raise ValueError("fused vision needs the simulator's second Kinect (side_camera)")
            self.vision = self._fused_episode(config, vision, in_cup_frames)
            if compared_vision is not None:
                self.compared = self._fused_episode(config, compared_vision, in_cup_frames)
        elif config.camera_enabled:
            spec = config.camera
            intrinsics = CameraIntrinsics.from_camera_info(spec.intrinsics.ravel(), spec.width, spec.height)
            self.vision = VisionEpisode(EpisodeDetector(intrinsics, vision or DetectorParams()),
                                        in_cup_frames)
            if compared_vision is not None:
                self.compared = VisionEpisode(EpisodeDetector(intrinsics, compared_vision), in_cup_frames)
        elif compared_vision is not None:
            raise ValueError("compared_vision needs the simulator's camera (camera_enabled)")

    @staticmethod
    def _fused_episode(config: SimConfig, params: DetectorParams | None, in_cup_frames: int
                       ) -> FusedVisionEpisode:
        episode = FusedVisionEpisode(config.camera.name, config.side_camera.name, params,
                                     in_cup_frames=in_cup_frames)
        for spec in config.cameras:
            intrinsics, pose = camera_view(spec)
            episode.set_intrinsics(spec.name, intrinsics)
            episode.set_pose(spec.name, pose)
        return episode

    def perform(self, positions: np.ndarray, quaternions_xyzw: np.ndarray, use_vision: bool,
                rollout: int) -> Observation:
        if use_vision and self.vision is None:
            raise ValueError("vision was asked for but the simulator's camera is off (camera_enabled)")
        sim = self.sim
        sim.clear_safety_stop()
        sim.move_to_start(wait=True)
        m = sim.reset_ball(rollout)
        if use_vision:
            self.vision.start()
            if self.compared is not None:
                self.compared.start()
        sim.request_command_mode()
        stamps, measured = [], []
        command_since, aborted = None, None
        while True:
            s = stamp_ns(m.time)
            stamps.append(s)
            measured.append(m.tcp_position)
            if command_since is not None and m.fri_state is not FriState.COMMAND:
                aborted = m.fri_event  # the KRC left command mode (a safety stop): the rollout ends
                break
            index = sample_index(s, command_since, self._cycle_ns)
            if index >= len(positions):
                break  # the measurement after the last sample: the streamer is done
            command = CartesianCommand(position=np.asarray(positions[index], dtype=float),
                                       quaternion_xyzw=np.asarray(quaternions_xyzw[index], dtype=float))
            m = sim.cycle(command, render=False)  # the frames are rendered below (the same pixels), timed
            if use_vision:
                self._see(sim)
            if command_since is None and m.fri_state is FriState.COMMAND:
                command_since = stamp_ns(m.time)
        sim.request_monitor_mode()
        truth = sim.ground_truth_report()
        seen = self.vision.finish() if use_vision else None
        if seen is not None and self.compared is not None:
            seen = {**seen, "compared": self.compared.finish()}
        if aborted and not truth["safety_stop"]:
            raise RolloutInterrupted(f"FRI left command mode: {aborted}")
        measured_t, measured_yz = sample_measured(stamps, measured, self.cycle_time)
        return Observation(vision=seen, ground_truth=truth, aborted=aborted, measured_t=measured_t,
                           measured_yz=measured_yz, sim_time=round(truth["time"] - stamps[0] * 1e-9, 6))

    def _see(self, sim: BallInCupSim) -> None:
        """Render the cycle's Kinect frames and hand them to the detector, counting the CPU time of each."""
        started = time.process_time()
        frames = sim.render_frames()
        rendered = time.process_time()
        fused = len(self._views) == 2
        for frame in frames:
            if frame.camera not in self._views:
                continue  # a second Kinect rendered for someone else: one-camera vision sees the first
            stamp = stamp_seconds(stamp_ns(frame.time))
            view = (frame.camera,) if fused else ()
            self.vision.update(*view, frame.rgb, frame.depth, stamp)
            if self.compared is not None:  # the same pixels: a cheap comparison on identical rollouts
                self.compared.update(*view, frame.rgb, frame.depth, stamp)
        self.cpu_time["render"] += rendered - started
        self.cpu_time["detector"] += time.process_time() - rendered

    def close(self) -> None:
        self.sim.close()
