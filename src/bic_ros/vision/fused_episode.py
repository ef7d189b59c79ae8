"""One rollout as two cameras see it: each view's detector, the fused 3-D track, one outcome.

:class:`FusedVisionEpisode` is the vision node's fused mode without ROS (as
:class:`~bic_ros.vision.episode.VisionEpisode` is its one-camera mode). Each view runs its own
:class:`~bic_ros.vision.detector.EpisodeDetector` (its ball and rim pixels, its in-cup verdict);
the fused 3-D track (:mod:`~bic_ros.vision.fusion`) decides whether and where the ball came down
through the rim height: the miss vector ``(dx, dy)``.

Outcomes
--------
CROSSING
    The 3-D track's first downward crossing of the rim height, between two fused samples at most
    ``max_bridge_s`` apart; or, when the ball vanished into the cup (both views' detectors saw it
    come down), on the ballistic fit of the last fused samples. Either only if no view's own
    detector saw the ball come down more than ``crossing_time_tolerance_s`` before it and then saw
    it above the rim again, or not at all, until the track's crossing (then the track's is a later
    descent; a view that saw the ball only below its rim in between crossed early by parallax,
    :func:`seen_above_rim`). A view may lose the ball for reasons of its own (a blurred frame, the
    cup hiding it) as long as both saw it around the crossing: where both views see the ball, the
    triangulation checks they see the same ball.
NO_CROSSING
    Both views tracked the ball and neither saw it come down through the rim height.
VISION_LOST
    A view without calibration or frames (its name in the reason: there is no fallback to one
    camera, which would measure only one direction of the miss); the first way down unseen by one
    view or both for longer than ``max_bridge_s``, or seen by one view well before the track's
    crossing (a later descent is not it); or no crossing in the track while a view lost the ball
    (its reason) or saw a crossing the track lacks.

The views' own crossings are not required to agree: under the realistic Kinects (blur, dropped
frames) one view's detector often misses or mistimes a crossing the track brackets
(``docs/results/free_space/``, "The fused decision").
"""

from __future__ import annotations

import numpy as np

from bic_ros.vision.camera import CameraIntrinsics
from bic_ros.vision.detector import DetectorParams, EpisodeDetector, EpisodeResult, FrameResult, Outcome
from bic_ros.vision.episode import EpisodeClock
from bic_ros.vision.fusion import (CameraPose, FusedCrossing, FusionParams, View, ViewSample, ballistic_entry,
                                   downward_transition, first_downward_crossing, fuse_track)
from bic_ros.vision.in_cup import InCupJudge


class FusedVisionEpisode:
    """Episodes of two calibrated views, ``reference`` (whose stamps the 3-D track takes) and ``other``.

    Parameters
    ----------
    reference, other : str
        The views' names (as :meth:`update` is told them).
    params : DetectorParams
        Settings of both views' detectors.
    fusion : FusionParams
    in_cup_frames : int
        Window of each view's in-cup verdict (:class:`~bic_ros.vision.in_cup.InCupJudge`); the ball
        is in the cup when both views say so.
    """

    def __init__(self, reference: str, other: str, params: DetectorParams | None = None,
                 fusion: FusionParams | None = None, in_cup_frames: int = 10) -> None:
        if reference == other:
            raise ValueError(f"the two views need two names, got '{reference}' twice")
        self.names = (reference, other)
        self.params = DetectorParams() if params is None else params
        self.fusion = FusionParams() if fusion is None else fusion
        self.detectors: dict[str, EpisodeDetector] = {}
        self.poses: dict[str, CameraPose] = {}
        self.judges = {name: InCupJudge(in_cup_frames) for name in self.names}
        self._samples: dict[str, list[ViewSample]] = {name: [] for name in self.names}
        self.clock = EpisodeClock()  # one for both views: their time sync needs one origin
        self.episode = 0
        self.active = False

    def set_intrinsics(self, name: str, intrinsics: CameraIntrinsics) -> bool:
        """Give view ``name`` its intrinsics (the first ones count); True if they were new."""
        self._check_name(name)
        if name in self.detectors:
            return False
        self.detectors[name] = EpisodeDetector(intrinsics, self.params)
        return True

    def set_pose(self, name: str, pose: CameraPose) -> None:
        """Give view ``name`` its extrinsics (the latest count)."""
        self._check_name(name)
        self.poses[name] = pose

    def _check_name(self, name: str) -> None:
        if name not in self.names:
            raise ValueError(f"unknown view '{name}' (the views are {self.names})")

    def start(self) -> None:
        for detector in self.detectors.values():
            detector.finish()  # drop whatever was seen between episodes
        self._samples = {name: [] for name in self.names}
        self.episode += 1
        self.active = True
        for judge in self.judges.values():
            judge.reset()
        self.clock.start()

    def update(self, name: str, rgb: np.ndarray, depth: np.ndarray, stamp: float, *,
               rgb_encoding: str = "rgb8", depth_encoding: str = "32FC1") -> FrameResult:
        """Measure one registered frame pair of view ``name``; ``ValueError`` for a malformed one or
        a view without intrinsics (state unchanged)."""
        self._check_name(name)
        if name not in self.detectors:
            raise ValueError(f"view '{name}' has no camera intrinsics yet")
        frame = self.detectors[name].update(rgb, depth, self.clock.relative(stamp), rgb_encoding=rgb_encoding,
                                            depth_encoding=depth_encoding)
        detection = frame.detection
        self._samples[name].append(ViewSample(frame.stamp, detection.ball_centre, detection.rim_centre))
        self.judges[name].update(detection)
        return self.clock.absolute_frame(frame)

    def finish(self) -> dict:
        """End the episode: ``{outcome, episode, distance_m, crossing_time_s, ball_in_cup, frames,
        ball_frames, reason, miss_x_m, miss_y_m, ball_position, rim_position, predicted}``;
        ``distance_m`` is ``miss_y_m`` (the thesis' plane-constrained reward reads it), the
        positions are world metres at the crossing; the times in ``reason`` are seconds from the
        episode's first frame (:class:`~bic_ros.vision.episode.EpisodeClock`)."""
        self.active = False
        results = {name: detector.finish() for name, detector in self.detectors.items()}
        outcome, reason, crossing = self._decide(results)
        reference = results.get(self.names[0])
        frames = (0, 0) if reference is None else (reference.frames, reference.ball_frames)
        found = crossing is not None
        return {"outcome": outcome.name, "episode": self.episode,
                "distance_m": crossing.miss[1] if found else None,
                "crossing_time_s": self.clock.absolute(crossing.stamp) if found else None,
                "ball_in_cup": outcome is Outcome.CROSSING and all(j.in_cup() for j in self.judges.values()),
                "frames": frames[0], "ball_frames": frames[1], "reason": reason,
                "miss_x_m": crossing.miss[0] if found else None,
                "miss_y_m": crossing.miss[1] if found else None,
                "ball_position": list(crossing.ball) if found else None,
                "rim_position": list(crossing.rim) if found else None,
                "predicted": crossing.predicted if found else None}

    def _decide(self, results: dict[str, EpisodeResult]) -> tuple[Outcome, str, FusedCrossing | None]:
        for name in self.names:  # a view without its calibration first: nothing else can be said
            missing = ("no CameraInfo received" if name not in results else
                       "no camera pose received" if name not in self.poses else None)
            if missing is not None:
                return Outcome.VISION_LOST, f"{name}: {missing}", None
        views = {name: View(self.detectors[name].intrinsics, self.poses[name], self._samples[name])
                 for name in self.names}
        return fused_outcome(self.names, results, views, self.fusion)


def fused_outcome(names: tuple[str, str], results: dict[str, EpisodeResult], views: dict[str, View],
                  fusion: FusionParams) -> tuple[Outcome, str, FusedCrossing | None]:
    """The outcome of an episode of two calibrated views (the module docstring's rules): ``names``
    (reference first), each view's detector result and its samples."""
    for name in names:
        if results[name].frames == 0:
            return Outcome.VISION_LOST, f"{name}: {results[name].reason}", None
    track = fuse_track(views[names[0]], views[names[1]], fusion)
    transition = downward_transition(track)
    crossed = [name for name in names if results[name].outcome is Outcome.CROSSING]
    crossing = None
    if transition is not None:
        crossing = first_downward_crossing(track, fusion)
        if crossing is None:
            gap = transition[1].stamp - transition[0].stamp
            return (Outcome.VISION_LOST, f"the ball went below the rim height unseen by a view: no joint "
                    f"sighting for {gap:.3f} s (at most {fusion.max_bridge_s:.3f} s can be bridged)", None)
    elif len(crossed) == len(names):  # both saw it come down, or vanish into the cup
        crossing = ballistic_entry(track, fusion)
    if crossing is not None:
        for name in names:  # the track's crossing is the first way down only if no view saw one before
            seen = results[name].crossing
            if (seen is not None and seen.stamp < crossing.stamp - fusion.crossing_time_tolerance_s
                    and seen_above_rim(views[name], seen.stamp, crossing.stamp) is not False):
                return (Outcome.VISION_LOST, f"{name} saw the ball come down at {seen.stamp:.3f} s, the 3-D "
                        f"track only at {crossing.stamp:.3f} s (the first way down not seen by both views)",
                        None)
        return Outcome.CROSSING, "ball crossed the rim height moving down", crossing
    for name in names:
        if results[name].outcome is Outcome.VISION_LOST:
            return Outcome.VISION_LOST, f"{name}: {results[name].reason}", None
    if crossed:
        return (Outcome.VISION_LOST, f"no crossing in the fused 3-D track ({', '.join(crossed)} saw one; "
                "too few joint sightings)", None)
    return Outcome.NO_CROSSING, "ball never came down through the rim height", None


def seen_above_rim(view: View, start: float, end: float) -> bool | None:
    """Whether ``view`` saw the ball above its rim in its image between ``start`` and ``end``
    (exclusive): True if in any frame, False if it saw the ball only below, None if not at all.

    A view's own crossing is the ball's image height passing its rim's. A ball far in front of or
    beyond the cup, seen from a camera above or below the rim, looks higher or lower than it is
    (parallax), so that crossing can come well before the 3-D track's on the same way down
    (``docs/results/kinect/``: 59 and 86 ms in the free-space run at 1d1f7e2). A later descent
    needs the ball to rise above the rim again first, which the view then sees.
    """
    between = [s for s in view.samples if start < s.stamp < end and s.ball is not None and s.rim is not None]
    if not between:
        return None
    return any(s.rim[1] - s.ball[1] > 0 for s in between)
