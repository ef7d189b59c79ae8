"""Recorder node: kinesthetic demonstrations into rosbag2 (MCAP) bags (thesis Figure 24).

Flow per demonstration: move the arm to the predefined start pose (``/fri/move_to_start``),
in simulation let the ball hang at rest (``/sim/reset_ball``, skipped when absent), make it compliant
(``/fri/teaching_mode`` true: in the y-z plane only, or in x, y and z with the fri_sim node's
free-space ``teaching_stiffness``, bringup ``--free-space``), record the measured TCP
pose, joint states and wrench as received (raw CDR) until stopped, make the arm stiff again and
publish the bag. Started and stopped by the ``~/start`` / ``~/stop`` services, or, with
``interactive:=true``, by ENTER and ctrl+C in the terminal, which then offers another demo.

Each demonstration is its own bag ``<bag_dir>/<prefix>_<YYYYmmdd_HHMMSS>_<n>``, written as
``ros2 bag record`` writes it (the publishers' offered QoS and type hash, receive times as log
times); see :mod:`bic_ros.demo_bag` for why an interrupted recording never leaves a corrupt bag.
"""

from __future__ import annotations

import os
import select
import signal
import sys
import time
from pathlib import Path

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from bic_ros.demo_bag import BagTopic, DemoBagWriter, ReceiveClock, leading_stamp_ns
from bic_ros.ros_env import bic_ros_home
from bic_ros.nodes._main import run_node
from bic_ros.nodes._parameters import declare_parameters
from bic_ros.params.nodes import RECORDER
from bic_ros.nodes.qos import LATCHED

RECORDED_TYPES = {PoseStamped: "geometry_msgs/msg/PoseStamped", JointState: "sensor_msgs/msg/JointState",
                  WrenchStamped: "geometry_msgs/msg/WrenchStamped"}
TICK = 0.05  # s: longest the main thread waits in C before it can act on a signal (StopSignals)


def offered_qos(profile) -> dict:
    """An rclpy ``QoSProfile`` as rosbag2 (metadata version 9) writes an offered QoS profile."""
    def duration(d):
        sec, nsec = divmod(d.nanoseconds, 1_000_000_000)
        return {"sec": sec, "nsec": nsec}
    return {"history": profile.history.name.lower(), "depth": profile.depth,
            "reliability": profile.reliability.name.lower(), "durability": profile.durability.name.lower(),
            "deadline": duration(profile.deadline), "lifespan": duration(profile.lifespan),
            "liveliness": profile.liveliness.name.lower(),
            "liveliness_lease_duration": duration(profile.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": profile.avoid_ros_namespace_conventions}


def agreed_type_hash(endpoints) -> str:
    """The type hash all ``endpoints`` announce, ``""`` if none does or they conflict (as rosbag2)."""
    hashes = {str(e.topic_type_hash) for e in endpoints if e.topic_type_hash.version != 0}
    return hashes.pop() if len(hashes) == 1 else ""


#: How often the node looks for the FRI services before it says it is idle, s.
DISCOVERY_PERIOD_S = 0.1


class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__("recorder", **kwargs)
        params = declare_parameters(self, RECORDER)
        self.bag_dir = Path(params["bag_dir"] or bic_ros_home() / "bags").expanduser()
        self.prefix = params["prefix"]
        self.pose_topic = params["pose_topic"]
        self.joint_topic = params["joint_topic"]
        self.wrench_topic = params["wrench_topic"]
        self.interactive = params["interactive"]
        self._writer: DemoBagWriter | None = None
        self.stiffening = None  # the pending "leave teaching mode" call of the last finish()
        self._count = 0
        self.last_bag: Path | None = None
        self._state_pub = self.create_publisher(String, "~/state", LATCHED)
        self._bag_pub = self.create_publisher(String, "~/bag", LATCHED)
        self._move_client = self.create_client(Trigger, "/fri/move_to_start")
        self._teach_client = self.create_client(SetBool, "/fri/teaching_mode")
        self._reset_ball_client = self.create_client(Trigger, "/sim/reset_ball")
        qos = QoSProfile(depth=1000)  # a 100 Hz stream may arrive in bursts in lock-step mode
        for topic, msg_type in ((self.pose_topic, PoseStamped), (self.joint_topic, JointState),
                                (self.wrench_topic, WrenchStamped)):
            self.create_subscription(msg_type, topic, self._recorder_for(topic), qos, raw=True)
        self._topics = {self.pose_topic: RECORDED_TYPES[PoseStamped],
                        self.joint_topic: RECORDED_TYPES[JointState],
                        self.wrench_topic: RECORDED_TYPES[WrenchStamped]}
        self._receive_clock = ReceiveClock(sim=self.get_parameter("use_sim_time").value)
        # when each /clock sample arrived, in order (the node's clock keeps only the last)
        if self._receive_clock.sim:
            self.create_subscription(Clock, "/clock", self._on_clock, qos, raw=True)
        self.create_service(Trigger, "~/start", self._on_start)
        self.create_service(Trigger, "~/stop", self._on_stop)
        # 'idle' means a start can begin: a launcher that waits for it (bringup) must not race a
        # slower fri_sim, whose services this node may discover after the launcher does
        self.state = ""
        # on the steady clock: with use_sim_time a paused lock-step simulation publishes no /clock
        self._discovery = self.create_timer(DISCOVERY_PERIOD_S, self._await_fri,
                                            clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self._await_fri()

    def _await_fri(self) -> None:
        missing = self.missing_fri_services()
        waiting = self.state == "" or self.state.startswith("waiting for ")
        if not missing:
            self._discovery.cancel()
            if waiting:  # not if a start came in meanwhile: its outcome is the state then
                self._set_state("idle")
        elif self.state == "":
            self._set_state(f"waiting for {', '.join(missing)}")

    # -- recording ---------------------------------------------------------------------------
    def _on_clock(self, cdr: bytes, info: dict):
        self._receive_clock.on_clock(info["received_timestamp"], leading_stamp_ns(cdr))

    def _recorder_for(self, topic):
        def record(cdr: bytes, info: dict):
            if self._writer is not None:
                log_ns = self._receive_clock.log_time(topic, info["received_timestamp"],
                                                      leading_stamp_ns(cdr))
                self._writer.write(topic, log_ns, info["source_timestamp"], cdr)
        return record

    def _bag_topics(self) -> list[BagTopic]:
        """The recorded topics with what their publishers offer now (rosbag2 asks at subscription time)."""
        topics = []
        for name, type_name in self._topics.items():
            endpoints = self.get_publishers_info_by_topic(name)
            topics.append(BagTopic(name, type_name, tuple(offered_qos(e.qos_profile) for e in endpoints),
                                   agreed_type_hash(endpoints)))
        return topics

    def _set_state(self, state: str):
        self.state = state
        self._state_pub.publish(String(data=state))
        self.get_logger().info(f"state: {state}")

    def _call(self, client, request, what: str, then):
        """Call ``client`` without blocking the executor; ``then()`` runs on success; returns the future.

        (rclpy 7 cannot resume a callback that awaits another service on the same executor, so
        the sequence is chained through done-callbacks and reported on ``~/state``.)
        """
        if not client.service_is_ready():
            raise RuntimeError(f"service {client.srv_name} is not available ({what})")

        def done(future):
            error = future.exception() or (None if future.result().success else future.result().message)
            if error is not None:
                self.get_logger().error(f"{what} failed: {error}")
                self._set_state(f"failed: {what}: {error}")
            else:
                then()
        future = client.call_async(request)
        future.add_done_callback(done)
        return future

    def begin(self) -> None:
        """Move to start, switch to teaching mode, then open a new bag (state 'recording')."""
        if self.state in ("moving_to_start", "recording"):
            raise RuntimeError(f"already {self.state.replace('_', ' ')}")
        self._set_state("moving_to_start")
        def teach():
            self._call(self._teach_client, SetBool.Request(data=True), "switching to teaching mode",
                       then=self._open_bag)

        def settle_ball():  # simulation only: the ball hangs at rest before the demonstration
            if self._reset_ball_client.service_is_ready():
                self._call(self._reset_ball_client, Trigger.Request(), "resetting the ball", then=teach)
            else:
                teach()
        try:
            self._call(self._move_client, Trigger.Request(), "moving to the start pose", then=settle_ball)
        except RuntimeError as err:
            self._set_state(f"failed: {err}")
            raise

    def _open_bag(self):
        self._count += 1
        name = f"{self.prefix}_{time.strftime('%Y%m%d_%H%M%S')}_{self._count}"
        self._writer = DemoBagWriter(self.bag_dir / name, self._bag_topics())
        self._set_state("recording")

    def finish(self) -> str:
        """Make the arm stiff again and close the bag (or drop it if fewer than 2 poses arrived)."""
        writer, self._writer = self._writer, None
        if writer is None:
            raise RuntimeError("not recording")
        self.stiffening = None
        if self._teach_client.service_is_ready():
            self.stiffening = self._call(self._teach_client, SetBool.Request(data=False),
                                         "leaving teaching mode", then=lambda: None)
        poses = writer.counts[self.pose_topic]
        if poses < 2:
            writer.discard()
            self._set_state("idle")
            raise RuntimeError(f"only {poses} pose message(s) arrived on {self.pose_topic}; "
                               "no bag was written")
        self.last_bag = writer.close()
        self._bag_pub.publish(String(data=str(self.last_bag)))
        self.get_logger().info(f"saved {self.last_bag} ({writer.counts})")
        self._set_state("saved")
        return f"{self.last_bag} ({poses} poses)"

    def missing_fri_services(self) -> list[str]:
        """The FRI services a demonstration needs that this node has not discovered (yet)."""
        return [c.srv_name for c in (self._move_client, self._teach_client) if not c.service_is_ready()]

    # -- services ----------------------------------------------------------------------------
    def _on_start(self, _request, response):
        try:
            self.begin()
            response.success = True
            response.message = "moving to the start pose; recording starts when ~/state is 'recording'"
        except RuntimeError as err:  # reported to the caller, node keeps running
            response.success, response.message = False, str(err)
            self.get_logger().error(str(err))
        return response

    def _on_stop(self, _request, response):
        try:
            response.message = self.finish()
            response.success = True
        except RuntimeError as err:
            response.success, response.message = False, str(err)
            self.get_logger().error(str(err))
        return response

    def close_open_bag(self):
        """On shutdown mid-recording: keep what was recorded as a complete bag (or none)."""
        writer, self._writer = self._writer, None
        if writer is None:
            return
        if writer.counts[self.pose_topic] < 2:
            writer.discard()
        else:
            self.last_bag = writer.close()
            self.get_logger().warning(f"shut down while recording: kept {self.last_bag} ({writer.counts})")


class StopSignals:
    """SIGINT and SIGTERM, noted instead of raised, for loops that never block longer than ``TICK``.

    rclpy's own handlers are off (``own_signals``) so that a recording can be closed properly;
    a handler that raises would do so wherever the main thread is — possibly inside the bag
    writer — and a wait that blocks (``executor.spin()``, ``input()``) may never return to Python
    to run it, which is why the recorder ignored signals until a message or a key arrived.
    """

    def __init__(self):
        self.received: int | None = None
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, self._note)

    def _note(self, signum, _frame):
        self.received = signum

    def take(self) -> int | None:
        """The signal received since the last ``take()`` (None if none)."""
        signum, self.received = self.received, None
        return signum


class Terminal:
    """Lines typed on a file descriptor, read while the executor spins and signals are heard."""

    def __init__(self, fd: int = 0):
        self._fd, self._buffer = fd, b""

    def ask(self, prompt: str, executor, signals: StopSignals) -> str | None:
        """Print ``prompt`` and return the next line; None on a signal or at the end of the input."""
        print(prompt, end="", flush=True)
        while signals.received is None:
            if b"\n" in self._buffer:
                line, self._buffer = self._buffer.split(b"\n", 1)
                return line.decode(errors="replace")
            executor.spin_once(timeout_sec=TICK)
            if select.select([self._fd], [], [], 0)[0]:
                chunk = os.read(self._fd, 4096)
                if not chunk:
                    return None
                self._buffer += chunk
        print(flush=True)
        return None


def spin_while(executor, signals: StopSignals, condition) -> bool:
    """Spin while ``condition()`` holds; False if a signal came first."""
    while condition():
        if signals.received is not None:
            return False
        executor.spin_once(timeout_sec=TICK)
    return True


def wait_for_fri(node: RecorderNode, executor, signals: StopSignals) -> bool:
    """Wait (saying so) until the FRI services are discovered; False if a signal came first."""
    missing = node.missing_fri_services()
    if missing:
        print(f"recorder: waiting for {', '.join(missing)} (is fri_sim running?); ctrl+C quits", flush=True)
    return spin_while(executor, signals, node.missing_fri_services)


def record_one(node: RecorderNode, executor, signals: StopSignals) -> bool:
    """One demonstration of the terminal flow; False when the recorder is to quit."""
    if not wait_for_fri(node, executor, signals):
        return False
    try:
        node.begin()
    except RuntimeError as err:
        print(f"recorder: {err}", flush=True)
        return True
    if not spin_while(executor, signals, lambda: node.state == "moving_to_start"):
        return False
    if node.state != "recording":
        print(f"recorder: {node.state}", flush=True)
        return True
    print("Recording: move the cup in the y-z plane; press ctrl+C to stop.", flush=True)
    spin_while(executor, signals, lambda: True)
    quit_now = signals.take() == signal.SIGTERM
    try:
        print(f"Saved {node.finish()}", flush=True)
    except RuntimeError as err:
        print(f"recorder: {err}", flush=True)
    # the arm must not stay compliant, also when quitting now (a 2nd signal gives up)
    if node.stiffening is not None:
        spin_while(executor, signals, lambda: not node.stiffening.done())
    return not quit_now


def run_interactive(node: RecorderNode, executor, signals: StopSignals, terminal: Terminal) -> None:
    """Terminal flow of Figure 24: ENTER starts a demonstration, ctrl+C ends it, then offer another."""
    if terminal.ask("Press ENTER to move to the start pose and record a demonstration (ctrl+C quits) ",
                    executor, signals) is None:
        return
    while record_one(node, executor, signals):
        answer = terminal.ask("Record another demonstration? [y/N] ", executor, signals)
        if answer is None or answer.strip().lower() != "y":
            return


def run_recorder(node: RecorderNode, executor, signals: StopSignals) -> int:
    """Services or the terminal flow until SIGINT/SIGTERM; keep what was recorded as a complete bag."""
    try:
        if node.interactive:
            run_interactive(node, executor, signals, Terminal(sys.stdin.fileno()))
        else:
            spin_while(executor, signals, lambda: True)
    finally:
        node.close_open_bag()
    return 0


def main(argv=None):
    signals = StopSignals()  # before the node exists: a signal while it starts is heard, not raised
    return run_node(RecorderNode, "recorder", argv, own_signals=True,
                    body=lambda node, executor: run_recorder(node, executor, signals))


if __name__ == "__main__":
    sys.exit(main(sys.argv))
