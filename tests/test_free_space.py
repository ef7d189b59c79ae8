"""Free space (issue 19): the second Kinect in the simulator and the fri_sim node, the fused vision
end to end on rendered frames and over topics, and the one-camera graph unchanged."""

from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image

from bic_ros.experiments.free_space_tosses import Toss, measure_fused, render_toss, undisturbed
from bic_ros.learning.inprocess import camera_view
from bic_ros.kuka_fri_sim.camera import SIDE_KINECT
from bic_ros.kuka_fri_sim.model import build_mjcf
from bic_ros.kuka_fri_sim.sim import BallInCupSim, SimConfig
from bic_ros.nodes.fri_sim_node import FriSimNode
from bic_ros.nodes.qos import LATCHED
from bic_ros.nodes.vision_node import VisionNode
from bic_ros.vision.detector import DetectorParams, EpisodeDetector
from bic_ros.vision.episode import VisionEpisode
from test_vision_node import episode

REPO = Path(__file__).resolve().parents[1]
#: A slow toss 5 cm in front of and 8 cm beside the rim (x and y both off), in free flight.
TOSS_MISS = (0.05, -0.08)


def swing(sim):
    """Start the ball on a pendulum swing, so that consecutive frames differ."""
    d, idx = sim.data, sim.index
    mujoco.mj_kinematics(sim.model, d)
    d.qpos[idx.ball_qpos][:3] = d.xpos[idx.tcp_body] + 0.42 * np.array([0.3, 0.5, -0.81])
    mujoco.mj_forward(sim.model, d)


def test_the_default_kinect_sees_the_same_pixels_with_a_second_kinect_beside_it():
    alone = BallInCupSim(SimConfig(camera_enabled=True))
    paired = BallInCupSim(SimConfig(camera_enabled=True, side_camera=SIDE_KINECT))
    frames = {"alone": [], "paired": []}
    for sim, key in ((alone, "alone"), (paired, "paired")):
        swing(sim)
        for _ in range(12):
            frames[key] += sim.cycle(None).frames
    default = [f for f in frames["paired"] if f.camera == "kinect"]
    side = [f for f in frames["paired"] if f.camera == SIDE_KINECT.name]
    assert [f.camera for f in frames["alone"]] == ["kinect"] * 4 and len(side) == 4
    for a, b in zip(frames["alone"], default, strict=True):
        assert a.time == b.time
        np.testing.assert_array_equal(a.rgb, b.rgb)
        np.testing.assert_array_equal(a.depth, b.depth)
    # the side Kinect's clock runs half a frame later, and it sees another picture
    assert [f.time for f in side] == pytest.approx([(k + 0.5) / 30 for k in range(4)], abs=1e-3)
    assert not np.array_equal(side[0].rgb, default[0].rgb)
    assert build_mjcf().count("<camera ") == 1  # the one-camera model has no second camera
    alone.close()
    paired.close()


def rendered_toss():
    sim = BallInCupSim(SimConfig(camera_enabled=True, side_camera=SIDE_KINECT))
    toss = Toss(rim=tuple(sim.ground_truth().rim_centre), miss=TOSS_MISS, horizontal_velocity=(0.4, 0.6),
                drop_height=0.15, crossing_time=0.2)
    assert toss.free_flight()
    frames, truth = render_toss(sim, toss, seed=0)
    assert undisturbed(toss, truth)
    specs = sim.config.cameras
    sim.close()
    return frames, truth, specs


@pytest.fixture(scope="module")
def toss():
    return rendered_toss()


def test_a_rendered_toss_is_fused_within_5_mm_of_the_truth(toss):
    """The bench's median is ~1-2 mm (docs/results/free_space/); 5 mm is far below the 8 cm offset
    in x that one camera looking along x cannot see at all."""
    frames, (t_c, dx, dy), specs = toss
    result = measure_fused(frames, specs)
    assert result["outcome"] == "CROSSING", result["reason"]
    assert np.hypot(result["miss_x_m"] - dx, result["miss_y_m"] - dy) < 0.005
    assert abs(result["crossing_time_s"] - t_c) < 1 / 30 and result["distance_m"] == result["miss_y_m"]
    assert result["rim_position"][2] == pytest.approx(result["ball_position"][2], abs=1e-9)


@pytest.mark.parametrize("fused", [True, False], ids=["fused", "one camera"])
def test_an_episode_measures_the_same_frames_alike_whenever_they_ran(toss, fused):
    """The same frames an hour into a trial (a clock that ran on) and at its start (a trial resumed
    in a new process) give the same numbers to the last bit; only the reported time is shifted. In
    the clock's own seconds the Kalman steps and the views' time sync rounded differently, and the
    free-space vision's miss differed in its last bit (0.2307318721012983 against ...84 m)."""
    frames, _, specs = toss
    late = 3600.000017  # whole microseconds, as the simulator stamps its frames
    shifted = {name: [(rgb, depth, stamp + late) for rgb, depth, stamp in view]
               for name, view in frames.items()}
    if fused:
        early, later = measure_fused(frames, specs), measure_fused(shifted, specs)
    else:
        early, later = (measure_one_camera(f[specs[0].name], specs[0]) for f in (frames, shifted))
    assert early["outcome"] == "CROSSING", early["reason"]
    assert later["crossing_time_s"] == pytest.approx(early["crossing_time_s"] + late, abs=1e-9)
    assert {**later, "crossing_time_s": None} == {**early, "crossing_time_s": None}


def measure_one_camera(frames, spec) -> dict:
    episode = VisionEpisode(EpisodeDetector(camera_view(spec)[0], DetectorParams()))
    episode.start()
    for rgb, depth, stamp in frames:
        episode.update(rgb, depth, stamp)
    return episode.finish()


def test_a_lost_side_camera_makes_the_toss_vision_lost(toss):
    frames, _, specs = toss
    result = measure_fused(frames, specs, drop=(SIDE_KINECT.name,))
    assert result["outcome"] == "VISION_LOST"
    assert result["reason"] == f"{SIDE_KINECT.name}: no frames received"


def rendered_episode(toss_miss, seconds, held_at=None):
    """The fused episode of a slow toss crossing at ``toss_miss`` (dx, dy), rendered for ``seconds``;
    from 0.3 s on the ball is held at ``held_at`` (world, m: where a throw may leave it, out of
    sight), else it flies and hangs as the physics takes it. Returns the result and the truth."""
    sim = BallInCupSim(SimConfig(camera_enabled=True, side_camera=SIDE_KINECT))
    toss = Toss(rim=tuple(sim.ground_truth().rim_centre), miss=toss_miss, horizontal_velocity=(0.0, 0.3),
                drop_height=0.15, crossing_time=0.2)
    sim.reset(0)
    index = sim.index
    sim.data.qpos[index.ball_qpos] = np.concatenate([toss.ball(0.0), [1.0, 0.0, 0.0, 0.0]])
    sim.data.qvel[index.ball_dof] = np.concatenate([toss.start_velocity, [0.0, 0.0, 0.0]])
    frames = {spec.name: [] for spec in sim.config.cameras}
    for k in range(round(seconds / sim.config.cycle_time)):
        if held_at is not None and k * sim.config.cycle_time >= 0.3:
            sim.data.qpos[index.ball_qpos] = np.concatenate([held_at, [1.0, 0.0, 0.0, 0.0]])
            sim.data.qvel[index.ball_dof] = 0.0
            mujoco.mj_forward(sim.model, sim.data)
        for frame in sim.cycle(None).frames:
            frames[frame.camera].append((frame.rgb, frame.depth, frame.time))
    truth = sim.ground_truth()
    specs = sim.config.cameras
    sim.close()
    return measure_fused(frames, specs), truth


def test_a_ball_that_missed_and_left_both_views_is_not_in_the_cup():
    """The free-space experiment's false successes (docs/results/free_space/): the ball came down
    22 cm beside the rim and ended out of both Kinects' sight (on the arm); neither view saw it
    outside the cup at the end, and the judge counted that as hidden in the cup."""
    result, truth = rendered_episode((0.0, 0.22), 1.0, held_at=np.array([0.8, 0.0, 1.6]))
    assert result["outcome"] == "CROSSING" and result["miss_y_m"] == pytest.approx(0.22, abs=0.01)
    assert not truth.ball_inside_cup
    assert result["ball_in_cup"] is False


def test_a_ball_that_fell_into_the_cup_is_in_the_cup_in_both_views():
    result, truth = rendered_episode((0.0, 0.0), 1.2)
    assert truth.ball_settled_in_cup
    assert result["outcome"] == "CROSSING" and result["ball_in_cup"] is True


def published_topics(node, name="fri_sim"):
    return {topic for topic, _ in node.get_publisher_names_and_types_by_node(name, "/")}


def make_sim_node(ros_context, executor, **params):
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    node = FriSimNode(context=ros_context, parameter_overrides=overrides)
    executor.add_node(node)
    return node


def test_the_one_camera_graph_publishes_only_the_camera_topics(ros_context, executor, make_node, spin_until):
    make_sim_node(ros_context, executor, camera_enabled=True)
    viewer = make_node("viewer")
    spin_until(lambda: "/camera/color/image_raw" in published_topics(viewer), what="fri_sim's publishers")
    camera = {t for t in published_topics(viewer) if t.startswith("/camera")}
    assert camera == {"/camera/color/image_raw", "/camera/depth/image_raw", "/camera/color/camera_info"}


def test_the_side_camera_is_published_under_its_namespace_with_both_poses(ros_context, executor, make_node,
                                                                         spin_until):
    make_sim_node(ros_context, executor, camera_enabled=True, side_camera=True, idle_realtime_factor=5.0)
    viewer = make_node("viewer")
    got = {}
    for topic, kind, qos in (("/camera_side/color/image_raw", Image, qos_profile_sensor_data),
                             ("/camera_side/color/camera_info", CameraInfo, qos_profile_sensor_data),
                             ("/camera/pose", PoseStamped, LATCHED),
                             ("/camera_side/pose", PoseStamped, LATCHED)):
        viewer.create_subscription(kind, topic, lambda m, t=topic: got.setdefault(t, m), qos)
    spin_until(lambda: len(got) == 4, timeout=20, what="the side camera's topics")
    assert got["/camera_side/color/image_raw"].header.frame_id == "kinect_side_optical_frame"
    assert got["/camera_side/color/camera_info"].k[0] == 525.0
    p = got["/camera_side/pose"].pose.position
    assert (p.x, p.y, p.z) == pytest.approx(SIDE_KINECT.position)
    _, pose = camera_view(SIDE_KINECT)
    o = got["/camera_side/pose"].pose.orientation
    assert (o.x, o.y, o.z, o.w) == pytest.approx(tuple(pose.quaternion_xyzw))


class Kinect:
    """Publishes one rendered Kinect's frames, CameraInfo and pose as fri_sim does."""

    def __init__(self, node, namespace, spec):
        self.spec = spec
        sensor = qos_profile_sensor_data
        self.rgb = node.create_publisher(Image, f"{namespace}/color/image_raw", sensor)
        self.depth = node.create_publisher(Image, f"{namespace}/depth/image_raw", sensor)
        self.info = node.create_publisher(CameraInfo, f"{namespace}/color/camera_info", sensor)
        pose = PoseStamped()
        _, extrinsics = camera_view(spec)
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, spec.position)
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = map(float, extrinsics.quaternion_xyzw)
        node.create_publisher(PoseStamped, f"{namespace}/pose", LATCHED).publish(pose)

    def publish(self, rgb, depth, stamp):
        h, w = depth.shape
        info = CameraInfo(height=h, width=w, k=self.spec.intrinsics.ravel().tolist())
        images = (Image(height=h, width=w, encoding="rgb8", step=3 * w, data=rgb.tobytes()),
                  Image(height=h, width=w, encoding="32FC1", step=4 * w, data=depth.tobytes()))
        for msg in (info, *images):
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(round(stamp * 1e9), 1_000_000_000)
        self.info.publish(info)
        self.rgb.publish(images[0])
        self.depth.publish(images[1])


def test_the_fused_vision_node_measures_the_toss_from_both_namespaces(toss, ros_context, executor,
                                                                     make_node, spin_until):
    frames, (t_c, dx, dy), specs = toss
    vision = VisionNode(context=ros_context, parameter_overrides=[Parameter("fused", value=True)])
    executor.add_node(vision)
    caller = make_node("two_kinects_and_logic")
    kinects = {specs[0].name: Kinect(caller, "/camera", specs[0]),
               specs[1].name: Kinect(caller, "/camera_side", specs[1])}
    misses = []
    caller.create_subscription(Vector3Stamped, "/vision/miss_vector", misses.append, QoSProfile(depth=10))
    spin_until(lambda: kinects[specs[1].name].rgb.get_subscription_count() == 1
               and len(vision.vision.poses) == 2, what="vision's subscriptions and the poses")
    assert episode(caller, spin_until, True).success
    stream = sorted(((stamp, name, rgb, depth) for name, by_camera in frames.items()
                     for rgb, depth, stamp in by_camera), key=lambda item: item[:2])
    for stamp, name, rgb, depth in stream:
        kinects[name].publish(rgb, depth, stamp)
        seen = len(vision.vision._samples["/camera"]) + len(vision.vision._samples["/camera_side"])
        for _ in range(50):  # one frame at a time, so that the sensor-data queue never drops one
            executor.spin_once(timeout_sec=0.01)
            if len(vision.vision._samples["/camera"]) + len(vision.vision._samples["/camera_side"]) > seen:
                break
    result = yaml.safe_load(episode(caller, spin_until, False).message)
    assert result["outcome"] == "CROSSING", result["reason"]
    assert np.hypot(result["miss_x_m"] - dx, result["miss_y_m"] - dy) < 0.005
    spin_until(lambda: misses, what="/vision/miss_vector")
    assert (misses[0].vector.x, misses[0].vector.y) == (result["miss_x_m"], result["miss_y_m"])
    assert misses[0].header.frame_id == "world"


def test_bringup_free_space_gives_every_node_its_free_space_values_over_the_profile_and_under_set():
    from bic_ros.bringup import parse_args, profiled_parameters
    from bic_ros.params import CONFIG_DIR, SCHEMAS, load_config_dir

    args = parse_args(["--free-space", "--profile", "realistic"])
    configured = profiled_parameters(load_config_dir(CONFIG_DIR, SCHEMAS), args.profile, args.free_space)
    logic, fri_sim = configured["logic"], configured["fri_sim"]
    assert list(logic["perturbed_dofs"]) == ["x", "y", "z"] and logic["miss_axes"] == "xy"
    assert fri_sim["side_camera"] and list(fri_sim["teaching_stiffness"][:3]) == [0, 0, 0]
    assert configured["fri_sim"]["ball_restitution"] == 0.5  # the profile's values stay
    assert configured["vision"]["fused"] and configured["vision"]["estimate_radii"]
    assert configured["teacher"]["path_file"] == "reference_path_free_space_realistic.yaml"
    plane = profiled_parameters(load_config_dir(CONFIG_DIR, SCHEMAS), "realistic")
    assert "miss_axes" not in plane["logic"]
    assert plane["teacher"]["path_file"] == "reference_path_realistic.yaml"


def test_the_one_camera_vision_node_reads_and_writes_only_todays_topics(ros_context, executor, make_node,
                                                                        spin_until):
    executor.add_node(VisionNode(context=ros_context))
    viewer = make_node("viewer")

    def topics(kind):
        query = (viewer.get_subscriber_names_and_types_by_node if kind == "sub"
                 else viewer.get_publisher_names_and_types_by_node)
        return {topic for topic, _ in query("vision", "/")}

    spin_until(lambda: "/vision/crossing" in topics("pub"), what="vision's publishers")
    assert {t for t in topics("sub") if t.startswith("/camera")} == {
        "/camera/color/image_raw", "/camera/depth/image_raw", "/camera/color/camera_info"}
    published = {t for t in topics("pub") if t.startswith("/vision")}
    assert published == {"/vision/crossing", "/vision/debug_image"}  # no /vision/miss_vector
