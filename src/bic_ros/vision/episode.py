"""One rollout as the camera sees it: the detector's outcome and the in-cup verdict, as a report.

:class:`VisionEpisode` is the part of the vision node that is not ROS: episodes are started and
finished per rollout, frames fed in between; :meth:`VisionEpisode.finish` gives the outcome and
its values (the ``/vision/episode`` answer), so the node graph and the in-process executor
report a rollout identically.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from bic_ros.vision.detector import EpisodeDetector, FrameResult, Outcome
from bic_ros.vision.in_cup import InCupJudge


class EpisodeClock:
    """An episode's time: seconds from its first frame, counted in whole microseconds.

    Frame stamps are the clock of the node or process, which runs on from its start (the
    simulator's sim time); a trial resumed in a new process starts it again at 0. In those seconds
    the episode's arithmetic (the Kalman filter's steps, the views' time sync, the ballistic arc
    of the crossing) rounds differently 2000 s into a trial than 20 s into it, so a resumed trial's
    rewards differed from the uninterrupted one's in the last bit, and its θ drifted apart from
    there. Counted from the episode's first frame in whole microseconds (the simulator stamps its
    frames in whole µs, ``stamp_ns``; a real camera's stamps lose what lies below one), the same
    frames give the same numbers whenever they ran. Reported times are the clock's again
    (:meth:`absolute`).

    >>> clock = EpisodeClock()
    >>> clock.relative(1234.5), clock.relative(1234.5 + 1 / 30), clock.absolute(0.25)
    (0.0, 0.033333, 1234.75)
    """

    def __init__(self) -> None:
        self.origin: float | None = None

    def start(self) -> None:
        """A new episode: its first frame will be time 0."""
        self.origin = None

    def relative(self, stamp: float) -> float:
        """``stamp`` (the clock's seconds) as seconds from the episode's first frame, in whole µs."""
        if self.origin is None:
            self.origin = float(stamp)
        return round((float(stamp) - self.origin) * 1e6) / 1e6

    def absolute(self, seconds: float) -> float:
        """Seconds from the episode's first frame as the clock's seconds."""
        return seconds if self.origin is None else self.origin + seconds

    def absolute_frame(self, frame: FrameResult) -> FrameResult:
        """A detector's frame result with its stamps in the clock's seconds (logs, overlays)."""
        crossing = None if frame.crossing is None else \
            replace(frame.crossing, stamp=self.absolute(frame.crossing.stamp))
        return replace(frame, stamp=self.absolute(frame.stamp), crossing=crossing)


class VisionEpisode:
    """Episodes of an :class:`EpisodeDetector` (None until the camera's intrinsics are known)."""

    def __init__(self, detector: EpisodeDetector | None = None, in_cup_frames: int = 10) -> None:
        self.detector = detector
        self.judge = InCupJudge(in_cup_frames)
        self.clock = EpisodeClock()
        self.episode = 0
        self.active = False

    def start(self) -> None:
        if self.detector is not None:
            self.detector.finish()  # drop whatever was seen between episodes
        self.episode += 1
        self.active = True
        self.judge.reset()
        self.clock.start()

    def update(self, rgb: np.ndarray, depth: np.ndarray, stamp: float, *, rgb_encoding: str = "rgb8",
               depth_encoding: str = "32FC1") -> FrameResult:
        """Measure one registered frame pair; ``ValueError`` for a malformed one (state unchanged)."""
        frame = self.detector.update(rgb, depth, self.clock.relative(stamp), rgb_encoding=rgb_encoding,
                                     depth_encoding=depth_encoding)
        self.judge.update(frame.detection)
        return self.clock.absolute_frame(frame)

    def finish(self) -> dict:
        """End the episode: ``{outcome, episode, distance_m, crossing_time_s, ball_in_cup, frames,
        ball_frames, reason}``."""
        self.active = False
        if self.detector is None:
            outcome, reason, crossing, frames = Outcome.VISION_LOST, "no CameraInfo received", None, (0, 0)
        else:
            result = self.detector.finish()
            outcome, reason, crossing, frames = result.outcome, result.reason, result.crossing, \
                (result.frames, result.ball_frames)
        return {"outcome": outcome.name, "episode": self.episode,
                "distance_m": None if crossing is None else float(crossing.distance_m),
                "crossing_time_s": None if crossing is None else self.clock.absolute(float(crossing.stamp)),
                "ball_in_cup": outcome is Outcome.CROSSING and self.judge.in_cup(),
                "frames": frames[0], "ball_frames": frames[1], "reason": reason}
