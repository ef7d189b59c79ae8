"""FRI remote side: stream a Cartesian trajectory, one commanded pose per FRI cycle.

This is the role of the thesis' OROCOS component: every measurement on ``/fri/tcp_pose`` is
answered on ``/fri/command_pose`` with the same stamp. Request command mode first, then
:meth:`TrajectoryStreamer.start`: it answers the newest measurement at once and every later one
on arrival. While the handshake runs the answer is the trajectory's first pose; once
``/fri/state`` reports command mode (stamped ``s_c``, the first measurement in command mode) the
answer to the measurement stamped ``s`` is sample ``(s - s_c) / cycle``. Sample 0 also answers
``s_c`` itself, so the answer to every cycle is the same whether the state report or the
measurement of ``s_c`` arrives first, and it is known before ``s_c + cycle`` arrives (the state
subscription is served first). After the last sample the streamer is done: in lock-step it stops
answering, so the simulator waits (paused) for monitor mode instead of running on for as many
cycles as the remote takes to ask for it; in real time it holds the last pose, as FRI needs an
answer every cycle. The measured poses are kept for evaluation.
"""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.qos import QoSProfile

from bic_ros.learning.executor import sample_index
from bic_ros.nodes.hot_path import SubscriptionWait
from bic_ros.nodes.messages import report_values
from bic_ros.nodes.qos import LATCHED

RELIABLE = QoSProfile(depth=10)
#: Lock-step: how long the hot path waits for the next measurement after an answer before it
#: returns to the executor (s of wall time; the simulator answers a cycle in ~1 ms without the
#: Kinect, up to ~10 ms with frames to render).
MEASUREMENT_WAIT_S = 0.02


def stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class TrajectoryStreamer:
    """Answer FRI measurements with poses of ``positions`` (n, 3) / ``quaternions`` (n, 4) x,y,z,w."""

    def __init__(self, node):
        self.node = node
        self._pub = node.create_publisher(PoseStamped, "/fri/command_pose", RELIABLE)
        # created first: when both are ready the executor serves the state before the measurement
        self._state_sub = node.create_subscription(DiagnosticArray, "/fri/state", self._on_state, LATCHED)
        self._measurement_sub = node.create_subscription(PoseStamped, "/fri/tcp_pose", self._on_measurement,
                                                         RELIABLE)
        self._next_measurement = SubscriptionWait(node, [self._state_sub, self._measurement_sub])
        self.fri_state = None
        self.fri_values: dict[str, str] = {}
        self._positions = None
        self._done = False
        self.last_measurement: PoseStamped | None = None
        self.measured: list[tuple[int, np.ndarray, np.ndarray]] = []

    @property
    def cycle_ns(self) -> int:
        return int(round(float(self.fri_values.get("cycle_time", "0.01")) * 1e9))

    @property
    def lock_step(self) -> bool:
        return self.fri_values.get("lock_step", "true") == "true"

    def start(self, positions, quaternions_xyzw) -> None:
        """Answer the newest measurement now and every later one; call after requesting command mode."""
        p, q = np.asarray(positions, float), np.asarray(quaternions_xyzw, float)
        if p.ndim != 2 or p.shape[1] != 3 or q.shape != (p.shape[0], 4) or p.shape[0] == 0:
            raise ValueError(f"trajectory must be (n, 3) positions and (n, 4) quaternions, "
                             f"got {p.shape}, {q.shape}")
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
            raise ValueError("trajectory contains NaN or inf")
        self._positions, self._quaternions = p, q
        self._command_since_ns = None
        self._done = False
        self.measured = []
        if self.last_measurement is not None:
            # the cycle the simulator awaits (if this one is stale, it ignores the answer and the
            # awaited measurement, still on its way, is answered when it arrives)
            self._answer(self.last_measurement)

    def stop(self) -> None:
        self._positions = None

    @property
    def streaming(self) -> bool:
        return self._positions is not None

    def samples_sent(self) -> int:
        """Trajectory samples answered in command mode so far."""
        if self._command_since_ns is None or self.last_measurement is None:
            return 0
        return 1 + (stamp_ns(self.last_measurement.header.stamp) - self._command_since_ns) // self.cycle_ns

    def done(self) -> bool:
        """Every sample was answered and the measurement after the last one has arrived."""
        return self.streaming and self._done

    def _on_state(self, msg: DiagnosticArray):
        _, self.fri_state, self.fri_values = report_values(msg)
        if self.fri_state == "command" and self.streaming and self._command_since_ns is None:
            self._command_since_ns = stamp_ns(msg.header.stamp)

    def _on_measurement(self, msg: PoseStamped):
        self._measurement(msg)
        while self._streaming_in_lock_step() and self._next_measurement.wait(MEASUREMENT_WAIT_S):
            self._take_next()

    def _measurement(self, msg: PoseStamped):
        if self.last_measurement is not None:
            stamp, last = stamp_ns(msg.header.stamp), stamp_ns(self.last_measurement.header.stamp)
            if stamp < last or (stamp == last and self.streaming):
                return  # a cycle is answered once: a repeated or out-of-order sample is dropped
            # not streaming, a sample of the same cycle is newer news: the simulator's scene reset
            # (/sim/reset_ball) moves the arm to its start state between two cycles
        self.last_measurement = msg
        if self.streaming:
            self._answer(msg)

    def _streaming_in_lock_step(self) -> bool:
        return self.streaming and not self._done and self.lock_step

    def _take_next(self):
        """The hot path: take what arrived on the state and measurement subscriptions outside the
        executor (see :mod:`bic_ros.nodes.hot_path`), states first, as the executor serves them,
        then one measurement, which is answered at once."""
        while (state := SubscriptionWait.take(self._state_sub)) is not None:
            self._on_state(state[0])
        if (measurement := SubscriptionWait.take(self._measurement_sub)) is not None:
            self._measurement(measurement[0])

    def _answer(self, msg: PoseStamped):
        s = stamp_ns(msg.header.stamp)
        p, o = msg.pose.position, msg.pose.orientation
        if self.measured and s - self.measured[-1][0] != self.cycle_ns:
            self.measured = []  # the first was a stale measurement: keep the run of answered cycles
        self.measured.append((s, np.array([p.x, p.y, p.z]), np.array([o.x, o.y, o.z, o.w])))
        index = sample_index(s, self._command_since_ns, self.cycle_ns)
        if index >= len(self._positions):
            self._done = True
            if self.lock_step:
                return
            index = len(self._positions) - 1
        cmd = PoseStamped()
        cmd.header.stamp, cmd.header.frame_id = msg.header.stamp, "world"
        cmd.pose.position.x, cmd.pose.position.y, cmd.pose.position.z = map(float, self._positions[index])
        q = cmd.pose.orientation
        q.x, q.y, q.z, q.w = map(float, self._quaternions[index])
        self._pub.publish(cmd)
