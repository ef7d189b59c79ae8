"""Demonstration bags: rosbag2 (MCAP) files written atomically and read back as DMP-ready arrays.

Writing (:class:`DemoBagWriter`) goes to ``.<name>.partial/<name>/`` and is moved to ``<name>/``
only after the MCAP footer and ``metadata.yaml`` are written (the bag keeps its final file name,
``<name>.mcap``), so an interrupted recording leaves either
a complete bag of what was recorded or no bag at the final path — never a corrupt one. Messages
are stored as the CDR bytes received from DDS (``raw=True`` subscriptions), which is what
``ros2 bag`` stores too.

Reading (:func:`load_demo`) turns the TCP pose topic of a bag into time, position and orientation
arrays, stamped by the messages' header time, with one clear :class:`DemoBagError` for a missing
path, a file that is not a complete bag, a bag without the pose topic or without messages.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

POSE_TOPIC = "/fri/tcp_pose"
POSE_TYPE = "geometry_msgs/msg/PoseStamped"
_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


class DemoBagError(ValueError):
    """A demonstration bag that cannot be used, with the reason."""


class DemoBagWriter:
    """Write one demonstration bag; ``close()`` publishes it at ``path``, ``discard()`` drops it.

    Parameters
    ----------
    path : path-like
        Final bag directory; must not exist yet.
    topics : dict
        ``{topic: message type name}`` of the connections to record, e.g.
        ``{"/fri/tcp_pose": "geometry_msgs/msg/PoseStamped"}``.
    """

    def __init__(self, path, topics: dict[str, str]):
        self.path = Path(path)
        if self.path.exists():
            raise DemoBagError(f"bag path {self.path} already exists")
        self._partial = self.path.with_name(f".{self.path.name}.partial")
        shutil.rmtree(self._partial, ignore_errors=True)  # a crashed earlier attempt
        self._partial.mkdir(parents=True)
        # rosbags names the storage file after its directory: write it under the final name
        self._writer = Writer(self._partial / self.path.name, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._connections = {t: self._writer.add_connection(t, ty, typestore=_TYPESTORE) for t, ty in topics.items()}
        self.counts = dict.fromkeys(topics, 0)

    def write(self, topic: str, timestamp_ns: int, cdr: bytes) -> None:
        """Append the serialized message ``cdr`` received at ``timestamp_ns`` on ``topic``."""
        self._writer.write(self._connections[topic], int(timestamp_ns), cdr)
        self.counts[topic] += 1

    def close(self) -> Path:
        """Finish the bag and move it to its final path; returns that path."""
        self._writer.close()
        (self._partial / self.path.name).rename(self.path)
        self._partial.rmdir()
        return self.path

    def discard(self) -> None:
        """Drop everything written (e.g. nothing was recorded)."""
        try:
            self._writer.close()
        finally:
            shutil.rmtree(self._partial, ignore_errors=True)


@dataclass(frozen=True)
class Demo:
    """A demonstrated TCP trajectory: ``t`` (P,) s from the first sample, ``position`` (P, 3) m,
    ``orientation`` (P, 4) unit quaternions (x, y, z, w), all in the ``world`` frame."""

    t: np.ndarray
    position: np.ndarray
    orientation: np.ndarray
    frame_id: str
    bag: Path

    @property
    def rate_hz(self) -> float:
        return (len(self.t) - 1) / (self.t[-1] - self.t[0]) if len(self.t) > 1 else 0.0

    def trimmed(self, speed_threshold: float = 0.02, tau_factor: float = 1.05) -> "Demo":
        """The samples of the movement itself: the span the DMP learns (section 3.2).

        Onset/offset are where the TCP speed crosses ``speed_threshold`` × its peak; the kept
        span is τ = ``tau_factor`` × (offset − onset), as
        :func:`bic_ros.dmp.demonstration.movement_timing` places it. Time restarts at 0.
        """
        from bic_ros.dmp.demonstration import movement_timing

        speed = np.linalg.norm(np.gradient(self.position, self.t, axis=0), axis=1)
        timing = movement_timing(self.t, speed, speed_threshold, tau_factor)
        keep = (self.t >= timing.start - 1e-9) & (self.t <= timing.start + timing.tau + 1e-9)
        return Demo(t=self.t[keep] - self.t[keep][0], position=self.position[keep],
                    orientation=self.orientation[keep], frame_id=self.frame_id, bag=self.bag)


def load_demo(bag, pose_topic: str = POSE_TOPIC) -> Demo:
    """Read the TCP poses of a demonstration bag.

    Raises
    ------
    DemoBagError
        If the path does not exist, is not a complete rosbag2 bag, has no ``pose_topic`` of type
        ``geometry_msgs/msg/PoseStamped``, or that topic has fewer than two messages.
    """
    bag = Path(bag)
    if not bag.exists():
        raise DemoBagError(f"demonstration bag {bag} does not exist")
    if bag.is_file() and bag.parent.joinpath("metadata.yaml").is_file():
        bag = bag.parent  # the user pointed at the .mcap inside the bag directory
    try:
        reader = Reader(bag)
        reader.open()
    except Exception as err:  # rosbags raises several types for truncated/corrupt bags
        raise DemoBagError(f"{bag} is not a complete rosbag2 bag ({err})") from None
    try:
        connections = [c for c in reader.connections if c.topic == pose_topic]
        if not connections:
            topics = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
            raise DemoBagError(f"bag {bag} has no topic {pose_topic} (topics: {topics})")
        if any(c.msgtype != POSE_TYPE for c in connections):
            raise DemoBagError(f"{pose_topic} in {bag} is a {connections[0].msgtype}, expected {POSE_TYPE}")
        stamps, positions, orientations, frame = [], [], [], ""
        try:
            for conn, _, raw in reader.messages(connections=connections):
                msg = _TYPESTORE.deserialize_cdr(raw, conn.msgtype)
                stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
                p, q = msg.pose.position, msg.pose.orientation
                positions.append((p.x, p.y, p.z))
                orientations.append((q.x, q.y, q.z, q.w))
                frame = msg.header.frame_id
        except Exception as err:
            raise DemoBagError(f"bag {bag} is corrupt: {err}") from None
    finally:
        reader.close()
    if len(stamps) < 2:
        raise DemoBagError(f"bag {bag} has {len(stamps)} message(s) on {pose_topic}; a demonstration needs at least 2")
    t = np.asarray(stamps)
    if np.any(np.diff(t) <= 0):
        raise DemoBagError(f"pose stamps in {bag} are not strictly increasing")
    return Demo(t=t - t[0], position=np.asarray(positions), orientation=np.asarray(orientations), frame_id=frame, bag=bag)
