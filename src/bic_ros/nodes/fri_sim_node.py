"""Simulated KUKA LWR4+ behind FRI, with the ball-in-a-cup game and a Kinect: the ``fri_sim`` node.

A thin adapter over :class:`bic_ros.kuka_fri_sim.BallInCupSim`. Every FRI cycle it publishes
``/clock``, the measured TCP pose, joint states and external wrench, stamped with the sim time at
the end of the cycle; camera frames at 30 Hz of sim time (with ``side_camera`` a second Kinect's
too, under ``/camera_side``, and both Kinects' poses latched on ``<namespace>/pose``). A remote
answers a cycle by publishing ``/fri/command_pose`` stamped with that cycle's measurement stamp
(the FRI answer packet); the simulated teacher answers on ``/teacher/hand_wrench`` the same way.

Pacing
------
lock_step (default)
    A cycle runs as soon as every expected answer for the previous measurement has arrived:
    the command while command mode is requested or active, the hand wrench while in teaching mode
    and a teacher publishes. With nothing to wait for, the simulation is paused
    (``idle_realtime_factor`` 0, the default) or free-runs at that factor × real time (for a
    person at the viewer). Paused, the simulated time and state advance only in answered cycles
    and in the services (``move_to_start``), so a trial is a function of its seed and its calls,
    never of the wall clock. An expected answer missing for ``lock_step_timeout`` s of wall time
    means the remote is gone: FRI drops to monitor mode *without* simulating the cycle.
real time (``lock_step:=false``)
    A wall timer runs one cycle every ``cycle_time``; an answer that has not arrived by then is
    late, as on the real FRI.
"""

from __future__ import annotations

import array
import math
import os
import sys
import time
from collections import deque

import numpy as np
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped, PoseStamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_srvs.srv import SetBool, Trigger

from bic_ros.kuka_fri_sim import BallInCupSim, CartesianCommand, FriState
from bic_ros.kuka_fri_sim.sim import stamp_ns as sim_stamp_ns
from bic_ros.kuka_fri_sim.fri import LinkDelay
from bic_ros.nodes._main import run_node
from bic_ros.nodes._parameters import declare_parameters
from bic_ros.nodes.camera_topics import NAMESPACES, depth_topic, info_topic, pose_topic, rgb_topic
from bic_ros.nodes.hot_path import SubscriptionWait
from bic_ros.nodes.messages import report
from bic_ros.params.nodes import FRI_SIM, sim_config
from bic_ros.vision.fusion import matrix_to_quaternion
from bic_ros.nodes.qos import LATCHED

JOINT_NAMES = [f"lwr_a{i}" for i in range(1, 8)]
RELIABLE = QoSProfile(depth=10)
WORLD = "world"
#: Lock-step: how long the hot path waits for the answer to a measurement before it leaves it to
#: the executor (s of wall time). A streaming remote answers within ~1-2 ms; a longer wait would
#: only delay the services called once the remote stops answering (the end of a rollout).
ANSWER_WAIT_S = 0.01


def to_stamp(t: float) -> Time:
    ns = sim_stamp_ns(t)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_ns(stamp: Time) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def byte_array(pixels: np.ndarray) -> array.array:
    """The bytes of a C-contiguous array as the ``array('B')`` a ``uint8[]`` field holds: one copy.

    (``data=ndarray.tobytes()`` copies twice: to ``bytes``, then the field's setter to an array.)
    """
    data = array.array("B")
    data.frombytes(memoryview(np.ascontiguousarray(pixels)).cast("B"))
    return data


def wrench_array(w) -> np.ndarray:
    return np.array([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z])


class FriSimNode(Node):
    def __init__(self, **kwargs):
        super().__init__("fri_sim", **kwargs)
        params = declare_parameters(self, FRI_SIM)
        self.lock_step = params["lock_step"]
        self.lock_step_timeout = params["lock_step_timeout"]
        self.idle_rtf = params["idle_realtime_factor"]
        self.camera_frame = params["camera_frame_id"]
        self._link = LinkDelay(params["fri_link_latency"], params["fri_link_jitter"], params["seed"])
        config = sim_config(params)
        self.sim = BallInCupSim(config)
        self._viewer = self._open_viewer() if params["viewer"] else None
        if self._viewer is not None and self.idle_rtf == 0:
            self.idle_rtf = 1.0  # a person watches (and may drag the cup): idle runs in real time
        self._viewer_synced = 0.0
        self.cycle_ns = int(round(config.cycle_time * 1e9))
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._clock_pub = self.create_publisher(Clock, "/clock", RELIABLE)
        self._pose = self.create_publisher(PoseStamped, "/fri/tcp_pose", RELIABLE)
        self._joints = self.create_publisher(JointState, "/fri/joint_states", RELIABLE)
        self._wrench = self.create_publisher(WrenchStamped, "/fri/wrench", RELIABLE)
        self._state = self.create_publisher(DiagnosticArray, "/fri/state", LATCHED)
        self._cameras = {spec.name: self._camera_publishers(spec) for spec in config.cameras}
        self._command_sub = self.create_subscription(PoseStamped, "/fri/command_pose", self._on_command,
                                                     RELIABLE)
        self._command_wrench_sub = self.create_subscription(WrenchStamped, "/fri/command_wrench",
                                                            self._on_command_wrench, RELIABLE)
        self._answer_wait = SubscriptionWait(self, [self._command_sub, self._command_wrench_sub])
        self.create_subscription(WrenchStamped, "/teacher/hand_wrench", self._on_hand, RELIABLE)
        self.create_service(SetBool, "/fri/command_mode", self._srv_command_mode)
        self.create_service(SetBool, "/fri/teaching_mode", self._srv_teaching_mode)
        self.create_service(Trigger, "/fri/move_to_start", self._srv_move_to_start)
        self.create_service(Trigger, "/fri/clear_safety_stop", self._srv_clear_safety_stop)
        if params["scene_services"]:  # the optional scene capability: a real robot has none
            self.create_service(Trigger, "/sim/reset_ball", self._srv_reset_ball)
            self.create_service(Trigger, "/sim/ground_truth", self._srv_ground_truth)
        # what only a simulator knows, for viewers (the Foxglove bridge); sent only while subscribed
        self._ball = self.create_publisher(PointStamped, "/sim/ball_position", RELIABLE) \
            if params["scene_services"] else None

        self._command: PoseStamped | None = None
        self._last_pose: PoseStamped | None = None  # the awaited measurement, offered again to a late hand
        self._command_wrench = np.zeros(6)
        self._hand: np.ndarray | None = None
        self._published_at = time.monotonic()
        self._last_state = None
        self._rejections = 0  # commands rejected in a row
        self._latencies: deque[float] = deque(maxlen=500)  # real time: s per answered cycle, inf = missed
        self.last_rejection: str | None = None
        self.cycles = 0
        self._publish(self.sim.reset(config.seed))
        if not self.lock_step:
            period = config.cycle_time
        elif self.idle_rtf > 0:
            period = config.cycle_time / self.idle_rtf
        else:  # paused when idle: the timer only watches for a remote that stopped answering
            period = min(0.1, self.lock_step_timeout / 10)
        self.create_timer(period, self._on_timer)
        self.get_logger().info(
            f"KUKA LWR4+ simulation ready: cycle {config.cycle_time * 1e3:g} ms, "
            f"{'lock-step' if self.lock_step else 'real time'}, "
            f"camera {'on' if config.camera_enabled else 'off'}")

    def _open_viewer(self):
        """MuJoCo's passive viewer: watch the arm and drag the cup with the mouse (ctrl + right
        drag on the cup). Its perturbation force acts on the body like a hand, so in teaching mode
        a person can demonstrate by hand while the recorder records."""
        if not os.environ.get("DISPLAY"):
            self.get_logger().warning("viewer requested but no DISPLAY is set: running headless")
            return None
        import mujoco.viewer
        return mujoco.viewer.launch_passive(self.sim.model, self.sim.data)

    def _sync_viewer(self):
        if self._viewer is None or time.monotonic() - self._viewer_synced < 1 / 60:
            return
        if not self._viewer.is_running():
            self.get_logger().info("viewer closed: continuing headless")
            self._viewer = None
            return
        self._viewer.sync()  # also applies the mouse perturbation to data.xfrc_applied
        self._viewer_synced = time.monotonic()

    # -- parameters --------------------------------------------------------------------------
    def _on_set_parameters(self, params):
        """Apply the run-time parameters (the others are read-only in their descriptors)."""
        for param in params:
            try:
                value = FRI_SIM.check(param.name, param.value)  # element-wise, NaN refused
                if param.name == "stiffness":
                    self.sim.set_stiffness(value)
                elif param.name == "damping":
                    self.sim.set_damping(value)
            except ValueError as err:
                self.get_logger().error(f"rejected parameter {param.name}={param.value}: {err}")
                return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    # -- answers -----------------------------------------------------------------------------
    def _awaiting_ns(self) -> int:
        return sim_stamp_ns(self.sim.time)

    def _expects_command(self) -> bool:
        fri = self.sim.fri
        return fri.command_requested or fri.state is FriState.COMMAND

    def _expects_hand(self) -> bool:
        return self.sim.mode == "teaching" and self.count_publishers("/teacher/hand_wrench") > 0

    def _on_command(self, msg: PoseStamped, info: dict | None = None):
        if self._accept_command(msg, info):
            self._maybe_advance()

    def _accept_command(self, msg: PoseStamped, info: dict | None) -> bool:
        """Keep ``msg`` if it answers the awaited measurement (others are stale or early: ignored)."""
        if stamp_ns(msg.header.stamp) != self._awaiting_ns():
            return False
        self._command = msg
        # the answer's latency at its arrival in the middleware (system clock, as the
        # measurement's publication), not when this executor got round to it
        received_ns = (info["received_timestamp"] if info and info.get("received_timestamp")
                       else time.time_ns())
        self._answer_latency = (received_ns - self._measurement_sent_ns) * 1e-9
        return True

    def _await_answer(self):
        """Real time: the answer to the last measurement may still come until one answer timeout after
        that measurement was sent (as the KRC's deadline runs from its packet, not from its own next
        tick, which a long cycle with a Kinect frame brings closer); wait for it that long at most."""
        deadline_ns = self._measurement_sent_ns + int(self.sim.fri.answer_timeout * 1e9)
        self._take_queued_answers()
        while self._command is None and self._expects_command() and time.time_ns() < deadline_ns:
            time.sleep(0.0002)
            self._take_queued_answers()

    def _take_queued_answers(self):
        """Real time: take answers that arrived while the cycle timer was due (the executor serves
        timers before subscriptions), so an answer is judged by its arrival, as on the KRC."""
        sub = self._command_sub
        while True:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                return
            self._on_command(*taken)

    def _on_command_wrench(self, msg: WrenchStamped):
        self._command_wrench = wrench_array(msg.wrench)

    def _on_hand(self, msg: WrenchStamped):
        if stamp_ns(msg.header.stamp) == self._awaiting_ns():
            self._hand = wrench_array(msg.wrench)
            self._maybe_advance()

    def _answered(self) -> bool:
        return (self._command is not None or not self._expects_command()) and \
               (self._hand is not None or not self._expects_hand())

    def _maybe_advance(self):
        """Run every cycle whose answers are in: the one just answered, then, in lock-step command
        mode, each next one whose answer comes within :data:`ANSWER_WAIT_S` (the hot path)."""
        while self._ready_to_advance():
            self._advance()
            if not self._take_next_answer():
                return  # the executor serves the rest: services, the hand, a late answer

    def _ready_to_advance(self) -> bool:
        # an answer nobody expects (the remote still streaming after a safety stop, the teacher
        # before teaching mode) does not advance a paused simulation: it is kept for its cycle
        expected = self._expects_command() or self._expects_hand() or self.idle_rtf > 0
        return self.lock_step and expected and self._answered()

    def _take_next_answer(self) -> bool:
        """Lock-step command mode: wait for the answer to the measurement just published on the
        command subscriptions alone, not in the executor (see :mod:`bic_ros.nodes.hot_path`).

        Whether an answer is taken here or by the executor, the cycle it answers is the same: only
        the wall time it takes differs. Superposed wrenches that arrived before the answer are
        applied from this cycle on (a zero-order hold from their arrival); the executor, which
        serves the pose subscription first when both are ready, would apply one that arrived in
        the same wait a cycle later. No node of the graph publishes ``/fri/command_wrench``.
        """
        if not (self._expects_command() and not self._expects_hand()):
            return False
        if not self._answer_wait.wait(ANSWER_WAIT_S):
            return False
        while (wrench := SubscriptionWait.take(self._command_wrench_sub)) is not None:
            self._on_command_wrench(wrench[0])
        while (taken := SubscriptionWait.take(self._command_sub)) is not None:
            if self._accept_command(*taken):
                return True
        return False

    def _on_timer(self):
        if not self.lock_step:
            self._await_answer()
            self._advance()
        elif not (self._expects_command() or self._expects_hand()):
            if self.idle_rtf > 0:
                self._advance()  # idle: free-run for a person watching
        elif time.monotonic() - self._published_at > self.lock_step_timeout:
            self._remote_lost()

    def _remote_lost(self):
        """No expected answer for ``lock_step_timeout``: the remote is gone, not late.

        FRI drops to monitor mode (the robot holds its pose) and a missing hand lets go, but no
        cycle is simulated, so a stalled or dead remote cannot change the simulated trial. An
        awaited hand gets the measurement again (the same stamp): a teacher whose pose subscription
        matched only after the measurement was sent (a DDS discovery race) answers it then.
        """
        reason = f"no answer for {self.lock_step_timeout:g} s of wall time in lock-step"
        self.get_logger().warning(f"{reason}: FRI link lost, monitor mode")
        self.sim.fri_link_lost(reason)
        self._hand = None
        self._published_at = time.monotonic()
        self._publish_state(self.sim.measure(), to_stamp(self.sim.time))
        if self._expects_hand() and self._last_pose is not None:
            self._pose.publish(self._last_pose)

    def _advance(self):
        command = None
        if self._command is not None:
            c = self._command.pose
            command = CartesianCommand(
                position=np.array([c.position.x, c.position.y, c.position.z]),
                quaternion_xyzw=np.array([c.orientation.x, c.orientation.y, c.orientation.z,
                                          c.orientation.w]),
                wrench=self._command_wrench)
        latency = 0.0 if self.lock_step or command is None else self._answer_latency + self._link.delay()
        hand = self._hand if self._hand is not None else None
        self._command, self._hand = None, None
        was_command = self.sim.fri.state is FriState.COMMAND
        if not self.lock_step and self._expects_command():
            self._latencies.append(latency if command is not None else math.inf)
        self._publish(self.sim.cycle(command, hand_wrench=hand, latency=latency, render=False))
        if was_command and self.sim.fri.state is FriState.MONITOR and not self.lock_step:
            self.get_logger().warning(f"{self.sim.fri.event} ({self._latency_summary()})")

    def _latency_summary(self) -> str:
        """The answer latencies the simulated KRC measured over the last cycles, against its limit."""
        late = np.asarray(self._latencies)
        answered = late[np.isfinite(late)] * 1e3
        limit = self.sim.fri.answer_timeout * 1e3
        text = (f"answer latency over the last {len(late)} cycles: "
                f"{np.count_nonzero(~np.isfinite(late))} missed")
        if answered.size:
            text += (f", median {np.median(answered):.1f} ms, "
                     f"99th percentile {np.percentile(answered, 99):.1f} ms, "
                     f"max {answered.max():.1f} ms")
        return text + f"; the KRC accepts {limit:.1f} ms (one cycle)"

    # -- outputs -----------------------------------------------------------------------------
    def _camera_publishers(self, spec) -> tuple:
        """(rgb, depth, info publishers, frame_id, spec) of one Kinect under its namespace. With more
        than one Kinect each one's pose (its extrinsics) is published once, latched."""
        namespace = NAMESPACES[spec.name]
        default = spec.name == self.sim.config.camera.name
        frame_id = self.camera_frame if default else f"{spec.name}_optical_frame"
        if len(self.sim.config.cameras) > 1:
            pose = PoseStamped()
            pose.header.frame_id = WORLD
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, spec.position)
            o = pose.pose.orientation
            o.x, o.y, o.z, o.w = map(float, matrix_to_quaternion(spec.world_to_optical.T))
            self.create_publisher(PoseStamped, pose_topic(namespace), LATCHED).publish(pose)
        return (self.create_publisher(Image, rgb_topic(namespace), qos_profile_sensor_data),
                self.create_publisher(Image, depth_topic(namespace), qos_profile_sensor_data),
                self.create_publisher(CameraInfo, info_topic(namespace), qos_profile_sensor_data),
                frame_id, spec)

    def _publish(self, m):
        self.cycles += 1
        stamp = to_stamp(m.time)
        self._clock_pub.publish(Clock(clock=stamp))
        pose = PoseStamped()
        pose.header.stamp, pose.header.frame_id = stamp, WORLD
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, m.tcp_position)
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = map(float, m.tcp_quaternion_xyzw)
        joints = JointState(name=JOINT_NAMES, position=m.joint_positions.tolist(),
                            velocity=m.joint_velocities.tolist(), effort=m.joint_torques.tolist())
        joints.header.stamp = stamp
        wrench = WrenchStamped()
        wrench.header.stamp, wrench.header.frame_id = stamp, WORLD
        f, t = wrench.wrench.force, wrench.wrench.torque
        f.x, f.y, f.z, t.x, t.y, t.z = map(float, m.external_wrench)
        self._publish_state(m, stamp)
        self._pose.publish(pose)
        self._last_pose = pose
        self._measurement_sent_ns = time.time_ns()
        self._joints.publish(joints)
        self._wrench.publish(wrench)
        if self._ball is not None and self._ball.get_subscription_count():
            self._publish_ball(stamp)
        # the remote computes its answer while the Kinect frames of the cycle are rendered
        for frame in m.frames + self.sim.render_frames():
            self._publish_frame(frame)
        self._count_rejection(m)
        self._sync_viewer()
        self._published_at = time.monotonic()

    def _publish_state(self, m, stamp):
        """``/fri/state`` on every change of state, quality, event, safety stop or mode."""
        state = (m.fri_state.value, int(m.fri_quality), m.fri_event, m.safety_stop, self.sim.mode)
        if state == self._last_state:
            return
        self._last_state = state
        level = DiagnosticStatus.ERROR if m.safety_stop else DiagnosticStatus.OK
        self._state.publish(self._state_report(m, stamp, level))
        self.get_logger().info(f"FRI {m.fri_state.value}, quality {m.fri_quality.name}, mode {self.sim.mode}"
                               + (f", event: {m.fri_event}" if m.fri_event else "")
                               + (f", SAFETY STOP: {m.safety_stop}" if m.safety_stop else ""))

    def _count_rejection(self, m):
        """Say a run of rejected commands once when it starts and once, with its count, when it ends.

        Handshake answers are not applied by design and are not counted.
        """
        rejected = m.rejection is not None and not self.sim.fri.command_requested
        if rejected:
            self.last_rejection = m.rejection
            if self._rejections == 0:
                self.get_logger().warning(f"command rejected, holding pose: {m.rejection} "
                                          "(further rejections are counted)")
            self._rejections += 1
        elif self._rejections:
            self._report_rejections()

    def _report_rejections(self):
        if self._rejections > 1:
            self.get_logger().warning(f"{self._rejections} commands in a row were rejected")
        self._rejections = 0

    def _state_report(self, m, stamp, level):
        return report("fri", m.fri_state.value, {
            "quality": m.fri_quality.name, "mode": self.sim.mode, "event": m.fri_event or "",
            "safety_stop": m.safety_stop, "cycle_time": self.sim.config.cycle_time,
            "handshake_cycles": self.sim.config.handshake_cycles,
            "lock_step": bool(self.lock_step),
            **({} if self.lock_step else {"answer_latency": self._latency_summary()})},
            stamp=stamp, level=level)

    def _publish_ball(self, stamp):
        ball = PointStamped()
        ball.header.stamp, ball.header.frame_id = stamp, WORLD
        ball.point.x, ball.point.y, ball.point.z = map(float, self.sim.data.xpos[self.sim.index.ball_body])
        self._ball.publish(ball)

    def _publish_frame(self, frame):
        rgb_pub, depth_pub, info_pub, frame_id, spec = self._cameras[frame.camera]
        stamp = to_stamp(frame.time)
        h, w = frame.depth.shape
        rgb = Image(height=h, width=w, encoding="rgb8", step=3 * w, data=byte_array(frame.rgb))
        depth = Image(height=h, width=w, encoding="32FC1", step=4 * w, data=byte_array(frame.depth),
                      is_bigendian=int(sys.byteorder == "big"))
        info = CameraInfo(height=h, width=w, distortion_model="plumb_bob", d=[0.0] * 5)
        k = spec.intrinsics
        info.k = k.ravel().tolist()
        info.r = np.eye(3).ravel().tolist()
        info.p = np.hstack([k, np.zeros((3, 1))]).ravel().tolist()
        for msg in (rgb, depth, info):
            msg.header.stamp, msg.header.frame_id = stamp, frame_id
        depth.header.stamp = to_stamp(frame.depth_stamp)  # differs with the Kinect's RGB-depth offset
        rgb_pub.publish(rgb)
        depth_pub.publish(depth)
        info_pub.publish(info)

    # -- services ----------------------------------------------------------------------------
    def _srv_command_mode(self, request, response):
        if request.data:
            if self.sim.safety.stop_reason:
                response.success, response.message = (False,
                                                      f"safety stop active: {self.sim.safety.stop_reason}")
                return response
            self.sim.request_command_mode()
            response.message = (f"command mode requested: answer every cycle on /fri/command_pose; "
                                f"command mode after {self.sim.config.handshake_cycles} on-time answers")
        else:
            self.sim.request_monitor_mode()
            response.message = "monitor mode: holding pose"
        response.success = True
        self._publish_state_now()
        return response

    def _srv_teaching_mode(self, request, response):
        self.sim.set_mode("teaching" if request.data else "execution")
        response.success = True
        response.message = f"{self.sim.mode} mode: stiffness {list(self.sim.controller.stiffness)}"
        self._last_state = None  # the mode is part of the report even when nothing else changed
        self._publish_state_now()
        self._maybe_advance()  # the teacher may have answered this cycle already
        return response

    def _publish_state_now(self):
        """Report a change made by a service at once: a paused simulation publishes no cycle."""
        self._publish_state(self.sim.measure(), to_stamp(self.sim.time))

    def _srv_move_to_start(self, _request, response):
        if self.sim.safety.stop_reason:
            response.success, response.message = False, f"safety stop active: {self.sim.safety.stop_reason}"
            return response
        measurement = self.sim.move_to_start(wait=True)
        self._publish(measurement)
        response.success, response.message = True, f"at the start pose at t={measurement.time:.3f} s"
        return response

    def _srv_clear_safety_stop(self, _request, response):
        reason = self.sim.safety.stop_reason
        self.sim.clear_safety_stop()
        response.success, response.message = (True,
                                              f"cleared: {reason}" if reason else "no safety stop was active")
        return response

    def _srv_reset_ball(self, _request, response):
        rollout = self.get_parameter("scene_rollout").value  # set by the logic node before the reset
        self._publish(self.sim.reset_ball(None if rollout < 0 else rollout))
        response.success, response.message = True, "ball hanging at rest under the cup"
        return response

    def _srv_ground_truth(self, _request, response):
        response.success = True
        response.message = yaml.safe_dump(self.sim.ground_truth_report(), default_flow_style=True,
                                          width=10**6).strip()
        return response

    def destroy_node(self):
        if self._viewer is not None:
            self._viewer.close()
        self.sim.close()
        super().destroy_node()


def main(argv=None):
    return run_node(FriSimNode, "fri_sim", argv)


if __name__ == "__main__":
    sys.exit(main(sys.argv))
