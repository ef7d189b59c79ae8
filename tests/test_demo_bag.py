import numpy as np
import pytest
import yaml
from rosbags.typesys import Stores, get_typestore

from bic_ros.demo_bag import POSE_TOPIC, POSE_TYPE, DemoBagError, DemoBagWriter, load_demo

TS = get_typestore(Stores.ROS2_JAZZY)


def pose_cdr(t, y, z):
    m = TS.types
    stamp = m["builtin_interfaces/msg/Time"](sec=int(t), nanosec=int(round((t % 1) * 1e9)))
    msg = m[POSE_TYPE](
        header=m["std_msgs/msg/Header"](stamp=stamp, frame_id="world"),
        pose=m["geometry_msgs/msg/Pose"](position=m["geometry_msgs/msg/Point"](x=0.6, y=y, z=z),
                                         orientation=m["geometry_msgs/msg/Quaternion"](x=0.0, y=1.0, z=0.0, w=0.0)))
    return bytes(TS.serialize_cdr(msg, POSE_TYPE))


def write_bag(path, n=200, rate=100.0, topic=POSE_TOPIC):
    writer = DemoBagWriter(path, {topic: POSE_TYPE})
    for k in range(n):
        t = 5.0 + k / rate
        writer.write(topic, int(t * 1e9), pose_cdr(t, 0.3 + 0.1 * np.sin(t), 0.4))
    return writer.close()


def test_round_trip_keeps_stamps_and_poses(tmp_path):
    bag = write_bag(tmp_path / "demo")
    demo = load_demo(bag)
    assert demo.t.shape == (200,) and demo.t[0] == 0.0
    assert demo.rate_hz == pytest.approx(100.0, rel=1e-6)
    t = 5.0 + np.arange(200) / 100.0
    np.testing.assert_allclose(demo.position[:, 1], 0.3 + 0.1 * np.sin(t), atol=1e-12)
    np.testing.assert_array_equal(demo.orientation[0], [0.0, 1.0, 0.0, 0.0])
    assert demo.frame_id == "world"


def test_bag_is_a_complete_mcap_bag_with_metadata_ros2_bag_info_reads(tmp_path):
    bag = write_bag(tmp_path / "demo", n=10)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap" and meta["message_count"] == 10
    assert meta["topics_with_message_count"][0]["topic_metadata"]["name"] == POSE_TOPIC
    mcap = bag / "demo.mcap"  # named after the bag, not after its temporary directory
    assert meta["relative_file_paths"] == ["demo.mcap"]
    assert mcap.read_bytes()[:8] == b"\x89MCAP0\r\n" and mcap.read_bytes()[-8:] == b"\x89MCAP0\r\n"
    assert list(tmp_path.iterdir()) == [bag]  # the temporary directory is gone


def test_discarded_or_unfinished_bag_never_appears_at_the_final_path(tmp_path):
    writer = DemoBagWriter(tmp_path / "a", {POSE_TOPIC: POSE_TYPE})
    writer.write(POSE_TOPIC, 1, pose_cdr(0.0, 0.0, 0.0))
    assert [p.name for p in tmp_path.iterdir()] == [".a.partial"]  # still recording: not at the final path
    writer.discard()
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(DemoBagError, match="already exists"):
        DemoBagWriter(write_bag(tmp_path / "b", n=2), {POSE_TOPIC: POSE_TYPE})


def test_missing_path_is_named(tmp_path):
    with pytest.raises(DemoBagError, match="does not exist"):
        load_demo(tmp_path / "nope")


def test_bag_without_the_pose_topic_lists_what_it_has(tmp_path):
    bag = write_bag(tmp_path / "other", n=5, topic="/something_else")
    with pytest.raises(DemoBagError, match=r"no topic /fri/tcp_pose \(topics: /something_else\)"):
        load_demo(bag)


def test_empty_bag_is_refused(tmp_path):
    writer = DemoBagWriter(tmp_path / "empty", {POSE_TOPIC: POSE_TYPE})
    with pytest.raises(DemoBagError, match="0 message"):
        load_demo(writer.close())


def test_truncated_bag_file_is_refused(tmp_path):
    bag = write_bag(tmp_path / "cut")
    mcap = bag / "cut.mcap"
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    with pytest.raises(DemoBagError, match="not a complete rosbag2 bag|corrupt"):
        load_demo(bag)


def test_a_directory_that_is_not_a_bag_is_refused(tmp_path):
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "notes.txt").write_text("hello")
    with pytest.raises(DemoBagError, match="not a complete rosbag2 bag"):
        load_demo(tmp_path / "junk")


def test_trimming_keeps_the_movement_between_onset_and_offset(tmp_path):
    writer = DemoBagWriter(tmp_path / "padded", {POSE_TOPIC: POSE_TYPE})
    n_rest, n_move = 50, 100  # 0.5 s at rest, a 1 s minimum-jerk move of 0.2 m, 0.5 s at rest
    s = np.linspace(0, 1, n_move)
    y = np.concatenate([np.zeros(n_rest), 0.2 * (10 * s**3 - 15 * s**4 + 6 * s**5), np.full(n_rest, 0.2)])
    for k, yk in enumerate(y):
        writer.write(POSE_TOPIC, k * 10_000_000, pose_cdr(5.0 + k * 0.01, yk, 0.4))
    demo = load_demo(writer.close())
    cut = demo.trimmed()
    assert cut.t[0] == 0.0 and 0.9 < cut.t[-1] < 1.1  # about the 1 s of motion, not the 2 s record
    assert cut.position[0, 1] < 0.002 and cut.position[-1, 1] > 0.198
    assert len(demo.trimmed(speed_threshold=0.2).t) < len(cut.t)
