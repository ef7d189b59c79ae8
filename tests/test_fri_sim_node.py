"""fri_sim node in-process: streaming commands in lock-step, services, rejections, camera topics."""

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image
from std_srvs.srv import SetBool, Trigger

from bic_ros.nodes.fri_client import TrajectoryStreamer
from bic_ros.nodes.fri_sim_node import FriSimNode


def make_sim(ros_context, executor, **params):
    node = FriSimNode(context=ros_context,
                      parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
    executor.add_node(node)
    return node


def call(node, spin_until, srv_type, name, request=None):
    client = node.create_client(srv_type, name)
    spin_until(client.service_is_ready, what=name)
    future = client.call_async(request or srv_type.Request())
    spin_until(future.done, timeout=20, what=f"{name} response")
    return future.result()


def pose_of(msg):
    p, o = msg.pose.position, msg.pose.orientation
    return np.array([p.x, p.y, p.z]), np.array([o.x, o.y, o.z, o.w])


def test_streamed_trajectory_is_executed_in_lock_step(ros_context, executor, make_node, spin_until):
    sim = make_sim(ros_context, executor, lock_step=True)
    remote = make_node("remote")
    streamer = TrajectoryStreamer(remote)
    call(remote, spin_until, Trigger, "/fri/move_to_start")  # paused: a measurement only when asked
    spin_until(lambda: streamer.last_measurement is not None, what="a measurement")
    start, quat = pose_of(streamer.last_measurement)
    n = 100  # 1 s: move 5 cm in y with a minimum-jerk profile, then hold 0.5 s
    s = np.linspace(0, 1, n)
    target = start + np.outer(10 * s**3 - 15 * s**4 + 6 * s**5, [0.0, 0.05, 0.0])
    target = np.vstack([target, np.repeat(target[-1:], 50, axis=0)])
    assert call(remote, spin_until, SetBool, "/fri/command_mode", SetBool.Request(data=True)).success
    streamer.start(target, np.tile(quat, (len(target), 1)))
    spin_until(streamer.done, timeout=30, what="the trajectory")
    final, _ = pose_of(streamer.last_measurement)
    assert abs(final[1] - target[-1, 1]) < 2e-3  # settled at the commanded end within 2 mm
    assert abs(final[0] - start[0]) < 3e-3 and abs(final[2] - start[2]) < 3e-3
    stamps = [m[0] for m in streamer.measured]
    assert np.all(np.diff(stamps) == 10_000_000)  # no cycle was skipped or repeated
    # done after the last sample's cycle: the paused simulator waits for monitor mode, however long
    end = stamps[-1] * 1e-9
    assert streamer.samples_sent() == len(target) + 1  # every sample once, then the measurement after
    executor.spin_once(timeout_sec=0.3)
    assert sim.sim.time == pytest.approx(end, abs=1e-9)
    assert call(remote, spin_until, SetBool, "/fri/command_mode", SetBool.Request(data=False)).success
    spin_until(lambda: streamer.fri_state == "monitor", what="monitor mode")
    executor.spin_once(timeout_sec=0.3)
    assert sim.sim.time == pytest.approx(end, abs=1e-9)  # paused: nobody is to answer


def test_a_remote_that_stops_answering_is_lost_without_simulating_a_cycle(ros_context, executor, make_node,
                                                                         spin_until):
    sim = make_sim(ros_context, executor, lock_step=True, lock_step_timeout=0.2)
    remote = make_node("remote")
    streamer = TrajectoryStreamer(remote)
    call(remote, spin_until, Trigger, "/fri/move_to_start")  # paused: a measurement only when asked
    spin_until(lambda: streamer.last_measurement is not None, what="a measurement")
    p, q = pose_of(streamer.last_measurement)
    call(remote, spin_until, SetBool, "/fri/command_mode", SetBool.Request(data=True))
    streamer.start(np.tile(p, (1000, 1)), np.tile(q, (1000, 1)))
    spin_until(lambda: streamer.fri_state == "command", what="command mode")
    streamer.stop()  # the remote stops answering
    t_stop = sim.sim.time
    spin_until(lambda: streamer.fri_state == "monitor", timeout=10, what="monitor mode")
    assert "FRI link lost" in streamer.fri_values["event"]
    assert sim.sim.time - t_stop <= 0.01 + 1e-9  # at most the cycle already answered ran


def test_a_hand_that_joins_after_the_awaited_measurement_gets_it_again_when_the_wait_times_out(
        ros_context, executor, make_node, spin_until):
    """The race of a recording (seen: bringup's 9th demonstration hung for good): the teacher's wrench
    publisher is known, so in teaching mode the simulator awaits its answer to the last measurement,
    but its pose subscription matched after that measurement went out. After ``lock_step_timeout``
    the measurement is offered again (same stamp, no cycle simulated); the late hand answers it and
    the simulation goes on."""
    from geometry_msgs.msg import WrenchStamped

    from bic_ros.nodes.fri_sim_node import RELIABLE

    sim = make_sim(ros_context, executor, lock_step=True, lock_step_timeout=0.3)
    caller = make_node("caller")
    call(caller, spin_until, Trigger, "/fri/move_to_start")
    hand = make_node("hand")
    wrenches = hand.create_publisher(WrenchStamped, "/teacher/hand_wrench", RELIABLE)
    spin_until(lambda: sim.count_publishers("/teacher/hand_wrench") > 0, what="the hand's publisher")
    assert call(caller, spin_until, SetBool, "/fri/teaching_mode", SetBool.Request(data=True)).success
    t_teach, stamps = sim.sim.time, []

    def answer(msg):
        stamps.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
        out = WrenchStamped()
        out.header.stamp = msg.header.stamp
        wrenches.publish(out)

    hand.create_subscription(PoseStamped, "/fri/tcp_pose", answer, RELIABLE)  # joins too late
    spin_until(lambda: len(stamps) >= 5, timeout=10, what="the late hand answering cycles")
    assert stamps[0] == round(t_teach * 1e9) and np.all(np.diff(stamps[:5]) == 10_000_000)
    assert sim.sim.time > t_teach


def test_nan_and_out_of_workspace_commands_are_rejected_and_the_pose_held(ros_context, executor, make_node,
                                                                          spin_until):
    sim = make_sim(ros_context, executor, lock_step=True, idle_realtime_factor=20.0)
    remote = make_node("remote")
    streamer = TrajectoryStreamer(remote)
    spin_until(lambda: streamer.last_measurement is not None, what="a measurement")
    p, q = pose_of(streamer.last_measurement)
    with pytest.raises(ValueError, match="NaN"):
        streamer.start(np.array([[np.nan, 0, 0]]), q[None])
    far = np.vstack([p, np.tile(p + [0.0, 0.0, 5.0], (30, 1))])  # 5 m up: outside the workspace
    call(remote, spin_until, SetBool, "/fri/command_mode", SetBool.Request(data=True))
    streamer.start(far, np.tile(q, (len(far), 1)))
    spin_until(streamer.done, timeout=20, what="cycles in command mode")
    held, _ = pose_of(streamer.last_measurement)
    assert np.linalg.norm(held - p) < 1e-3
    assert "outside the workspace" in sim.last_rejection


def test_a_run_of_rejections_is_logged_once_with_its_count(ros_context, executor, make_node, spin_until):
    sim = make_sim(ros_context, executor, lock_step=True, idle_realtime_factor=20.0)
    warnings = []
    sim.get_logger().warning = lambda text, **_: warnings.append(text)
    remote = make_node("remote")
    streamer = TrajectoryStreamer(remote)
    spin_until(lambda: streamer.last_measurement is not None, what="a measurement")
    p, q = pose_of(streamer.last_measurement)
    call(remote, spin_until, SetBool, "/fri/command_mode", SetBool.Request(data=True))
    far = np.vstack([p, np.tile(p + [0.0, 0.0, 5.0], (40, 1)), np.tile(p, (5, 1))])
    streamer.start(far, np.tile(q, (len(far), 1)))
    spin_until(streamer.done, timeout=20, what="the trajectory")
    rejected = [w for w in warnings if "rejected" in w]
    assert len(rejected) == 2, warnings
    assert "outside the workspace" in rejected[0] and rejected[1].startswith("40 commands")


def test_services_move_reset_and_ground_truth(ros_context, executor, make_node, spin_until):
    make_sim(ros_context, executor, lock_step=True, idle_realtime_factor=20.0)
    caller = make_node("caller")
    assert call(caller, spin_until, Trigger, "/fri/move_to_start").success
    assert call(caller, spin_until, Trigger, "/sim/reset_ball").success
    truth = yaml.safe_load(call(caller, spin_until, Trigger, "/sim/ground_truth").message)
    assert truth["ball_in_cup"] is False and truth["crossing_distance"] is None
    assert 0 <= truth["peak_joint_speed_ratio"] < 0.05
    teach = call(caller, spin_until, SetBool, "/fri/teaching_mode", SetBool.Request(data=True))
    assert teach.success and "teaching" in teach.message


def test_out_of_range_stiffness_is_rejected(ros_context, executor):
    sim = make_sim(ros_context, executor)
    result = sim.set_parameters([Parameter("stiffness", value=[6000.0, 5000.0, 5000.0, 300.0, 300.0, 300.0])])
    assert not result[0].successful and "5000" in result[0].reason
    assert sim.set_parameters([Parameter("stiffness", value=[2000.0] * 3 + [200.0] * 3)])[0].successful
    np.testing.assert_array_equal(sim.sim.controller.stiffness, [2000.0] * 3 + [200.0] * 3)


def test_camera_topics_carry_a_registered_rgb_depth_pair(ros_context, executor, make_node, spin_until):
    make_sim(ros_context, executor, camera_enabled=True, idle_realtime_factor=5.0)
    viewer = make_node("viewer")
    got = {}
    for topic, kind in (("/camera/color/image_raw", Image), ("/camera/depth/image_raw", Image),
                        ("/camera/color/camera_info", CameraInfo)):
        viewer.create_subscription(kind, topic, lambda m, t=topic: got.setdefault(t, m),
                                   qos_profile_sensor_data)
    spin_until(lambda: len(got) == 3, timeout=20, what="camera topics")
    rgb, depth, info = (got[t] for t in ("/camera/color/image_raw", "/camera/depth/image_raw",
                                         "/camera/color/camera_info"))
    assert (rgb.encoding, rgb.width, rgb.height, len(rgb.data)) == ("rgb8", 640, 480, 640 * 480 * 3)
    assert depth.encoding == "32FC1" and len(depth.data) == 640 * 480 * 4
    d = np.frombuffer(bytes(depth.data), dtype=np.float32).reshape(480, 640)
    assert 0.5 < float(np.median(d)) < 10.0
    assert info.k[0] == 525.0 and info.k[4] == 525.0 and rgb.header.frame_id == info.header.frame_id


def test_the_depth_image_is_stamped_the_kinect_offset_earlier(ros_context, executor, make_node, spin_until):
    make_sim(ros_context, executor, camera_enabled=True, idle_realtime_factor=5.0,
             kinect_depth_time_offset=0.01)
    viewer = make_node("viewer")
    stamps = {"/camera/color/image_raw": set(), "/camera/depth/image_raw": set()}
    for topic in stamps:
        viewer.create_subscription(
            Image, topic,
            lambda m, t=topic: stamps[t].add(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec),
            qos_profile_sensor_data)
    spin_until(lambda: min(map(len, stamps.values())) >= 3, timeout=30, what="camera topics")
    rgb, depth = stamps.values()
    assert not rgb & depth
    assert {s - 10_000_000 for s in rgb} & depth


def test_real_time_mode_runs_on_the_wall_clock_and_treats_slow_answers_as_late(ros_context, executor,
                                                                               make_node, spin_until):
    import time as wall
    # 50 ms: on time even on a busy CI
    sim = make_sim(ros_context, executor, lock_step=False, cycle_time=0.05)
    remote = make_node("remote")
    streamer = TrajectoryStreamer(remote)
    spin_until(lambda: streamer.last_measurement is not None, what="a measurement")
    t_sim, t_wall = sim.sim.time, wall.monotonic()
    spin_until(lambda: sim.sim.time - t_sim >= 0.5, timeout=10, what="0.5 s of sim time")
    assert wall.monotonic() - t_wall > 0.45  # paced by the wall clock, not as fast as possible
    p, q = pose_of(streamer.last_measurement)
    streamer.start(p[None], q[None])  # on-time answers: the handshake succeeds
    assert call(remote, spin_until, SetBool, "/fri/command_mode", SetBool.Request(data=True)).success
    spin_until(lambda: streamer.fri_state == "command", timeout=10, what="command mode")
    streamer.stop()
    call(remote, spin_until, SetBool, "/fri/command_mode", SetBool.Request(data=False))
    spin_until(lambda: streamer.fri_state == "monitor", what="monitor mode")
    # an answer published only after its cycle ended counts as late: FRI never reaches command mode
    late = PoseStamped()
    late.pose.position.x, late.pose.position.y, late.pose.position.z = p
    late.pose.orientation.x, late.pose.orientation.y, late.pose.orientation.z, late.pose.orientation.w = q
    late_pub = remote.create_publisher(PoseStamped, "/fri/command_pose", 10)
    assert call(remote, spin_until, SetBool, "/fri/command_mode", SetBool.Request(data=True)).success
    for _ in range(15):  # answer each measurement with the stamp of the one before it
        stamp = streamer.last_measurement.header.stamp
        spin_until(lambda stamp=stamp: streamer.last_measurement.header.stamp != stamp, what="the next cycle")
        late.header.stamp = stamp
        late_pub.publish(late)
    assert sim.sim.fri.state.value == "monitor"
