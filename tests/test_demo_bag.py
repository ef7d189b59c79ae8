import hashlib
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from bic_ros.demo_bag import (POSE_TOPIC, POSE_TYPE, BagTopic, DemoBagError, DemoBagWriter, ReceiveClock,
                              copy_bag, leading_stamp_ns, load_demo)

TS = get_typestore(Stores.ROS2_JAZZY)
SHIPPED = Path(__file__).resolve().parents[1] / "data" / "demos" / "teacher_demo"
SHIPPED_REALISTIC = SHIPPED.with_name("teacher_demo_realistic")  # the realistic profile's teacher
SHIPPED_FREE_SPACE = SHIPPED.with_name("teacher_demo_free_space_realistic")  # in free space (issue 19)
# what fri_sim's reliable publishers offer, as discovery reports it (rmw_fastrtps: history unknown)
INFINITE = {"sec": 9223372036, "nsec": 854775807}
OFFERED = {"history": "unknown", "depth": 0, "reliability": "reliable", "durability": "volatile",
           "deadline": INFINITE, "lifespan": INFINITE, "liveliness": "automatic",
           "liveliness_lease_duration": INFINITE, "avoid_ros_namespace_conventions": False}
POSE_HASH = "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8"


def pose_topic(name=POSE_TOPIC):
    return BagTopic(name, POSE_TYPE, (OFFERED,), POSE_HASH)


def pose_cdr(t, y, z):
    m = TS.types
    stamp = m["builtin_interfaces/msg/Time"](sec=int(t), nanosec=int(round((t % 1) * 1e9)))
    msg = m[POSE_TYPE](
        header=m["std_msgs/msg/Header"](stamp=stamp, frame_id="world"),
        pose=m["geometry_msgs/msg/Pose"](
            position=m["geometry_msgs/msg/Point"](x=0.6, y=y, z=z),
            orientation=m["geometry_msgs/msg/Quaternion"](x=0.0, y=1.0, z=0.0, w=0.0)))
    return bytes(TS.serialize_cdr(msg, POSE_TYPE))


def write_bag(path, n=200, rate=100.0, topic=POSE_TOPIC):
    writer = DemoBagWriter(path, [pose_topic(topic)])
    for k in range(n):
        t = 5.0 + k / rate
        writer.write(topic, int(t * 1e9), 1_700_000_000_000_000_000 + k,
                     pose_cdr(t, 0.3 + 0.1 * np.sin(t), 0.4))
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
    mcap = bag / "demo_0.mcap"  # rosbag2's name, after the bag, not after its temporary directory
    assert meta["relative_file_paths"] == ["demo_0.mcap"] and meta["files"][0]["path"] == "demo_0.mcap"
    assert mcap.read_bytes()[:8] == b"\x89MCAP0\r\n" and mcap.read_bytes()[-8:] == b"\x89MCAP0\r\n"
    assert list(tmp_path.iterdir()) == [bag]  # the temporary directory is gone


def mcap_summary(mcap_path):
    with open(mcap_path, "rb") as f:
        reader = make_reader(f)
        return reader.get_header(), reader.get_summary(), {m.name: m.metadata for m in reader.iter_metadata()}


def test_metadata_yaml_has_the_fields_rosbag2_writes(tmp_path):
    bag = write_bag(tmp_path / "demo", n=10)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert list(meta) == ["version", "storage_identifier", "duration", "starting_time", "message_count",
                          "topics_with_message_count", "compression_format", "compression_mode",
                          "relative_file_paths", "files", "custom_data", "ros_distro"]
    assert meta["version"] == 9 and meta["ros_distro"] == "jazzy"
    assert meta["starting_time"] == {"nanoseconds_since_epoch": 5_000_000_000}
    assert meta["duration"] == {"nanoseconds": 90_000_000}
    topic = meta["topics_with_message_count"][0]
    assert topic == {"topic_metadata": {"name": POSE_TOPIC, "type": POSE_TYPE,
                                        "serialization_format": "cdr", "offered_qos_profiles": [OFFERED],
                                        "type_description_hash": POSE_HASH},
                     "message_count": 10}


def test_mcap_channels_and_embedded_record_are_rosbag2s(tmp_path):
    bag = write_bag(tmp_path / "demo", n=10)
    header, summary, records = mcap_summary(bag / "demo_0.mcap")
    assert header.profile == "ros2"
    (channel,) = summary.channels.values()
    assert channel.message_encoding == "cdr" and summary.schemas[channel.schema_id].encoding == "ros2msg"
    assert channel.metadata["topic_type_hash"] == POSE_HASH
    assert yaml.safe_load(channel.metadata["offered_qos_profiles"]) == [OFFERED]  # a YAML string, v9 layout
    embedded = yaml.safe_load(records["rosbag2"]["serialized_metadata"])
    assert embedded == yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def test_messages_round_trip_through_the_mcap_ros2_decoder_with_their_times(tmp_path):
    bag = write_bag(tmp_path / "demo", n=20)
    with open(bag / "demo_0.mcap", "rb") as f:
        decoded = list(make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    assert [m.log_time for _, _, m, _ in decoded] == [int((5.0 + k / 100.0) * 1e9) for k in range(20)]
    assert [m.publish_time for _, _, m, _ in decoded] == [1_700_000_000_000_000_000 + k for k in range(20)]
    last = decoded[-1][3]
    assert (last.header.stamp.sec, last.header.stamp.nanosec) == (5, 190_000_000)
    assert last.pose.position.y == pytest.approx(0.3 + 0.1 * np.sin(5.19), abs=1e-12)
    assert last.header.frame_id == "world" and last.pose.orientation.y == 1.0


def test_rosbags_reads_the_qos_and_hash_back(tmp_path):
    bag = write_bag(tmp_path / "demo", n=3)
    with Reader(bag) as reader:
        (conn,) = reader.connections
        assert reader.ros_distro == "jazzy" and conn.digest == POSE_HASH
        (qos,) = conn.ext.offered_qos_profiles
        assert qos.reliability.name == "RELIABLE" and qos.deadline.sec == INFINITE["sec"]
        assert [t for _, t, _ in reader.messages()] == [5_000_000_000, 5_010_000_000, 5_020_000_000]


def test_discarded_or_unfinished_bag_never_appears_at_the_final_path(tmp_path):
    writer = DemoBagWriter(tmp_path / "a", [pose_topic()])
    writer.write(POSE_TOPIC, 1, 1, pose_cdr(0.0, 0.0, 0.0))
    assert [p.name for p in tmp_path.iterdir()] == [".a.partial"]  # still recording: not at the final path
    writer.discard()
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(DemoBagError, match="already exists"):
        DemoBagWriter(write_bag(tmp_path / "b", n=2), [pose_topic()])


def test_missing_path_is_named(tmp_path):
    with pytest.raises(DemoBagError, match="does not exist"):
        load_demo(tmp_path / "nope")


def test_bag_without_the_pose_topic_lists_what_it_has(tmp_path):
    bag = write_bag(tmp_path / "other", n=5, topic="/something_else")
    with pytest.raises(DemoBagError, match=r"no topic /fri/tcp_pose \(topics: /something_else\)"):
        load_demo(bag)


def test_empty_bag_is_refused(tmp_path):
    writer = DemoBagWriter(tmp_path / "empty", [pose_topic()])
    with pytest.raises(DemoBagError, match="0 message"):
        load_demo(writer.close())


def test_truncated_bag_file_is_refused(tmp_path):
    bag = write_bag(tmp_path / "cut")
    mcap = bag / "cut_0.mcap"
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    with pytest.raises(DemoBagError, match="not a complete rosbag2 bag|corrupt"):
        load_demo(bag)


def test_a_directory_that_is_not_a_bag_is_refused(tmp_path):
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "notes.txt").write_text("hello")
    with pytest.raises(DemoBagError, match="not a complete rosbag2 bag"):
        load_demo(tmp_path / "junk")


def test_trimming_keeps_the_movement_between_onset_and_offset(tmp_path):
    writer = DemoBagWriter(tmp_path / "padded", [pose_topic()])
    n_rest, n_move = 50, 100  # 0.5 s at rest, a 1 s minimum-jerk move of 0.2 m, 0.5 s at rest
    s = np.linspace(0, 1, n_move)
    y = np.concatenate([np.zeros(n_rest), 0.2 * (10 * s**3 - 15 * s**4 + 6 * s**5), np.full(n_rest, 0.2)])
    for k, yk in enumerate(y):
        writer.write(POSE_TOPIC, k * 10_000_000, k * 10_000_000, pose_cdr(5.0 + k * 0.01, yk, 0.4))
    demo = load_demo(writer.close())
    cut = demo.trimmed()
    assert cut.t[0] == 0.0 and 0.9 < cut.t[-1] < 1.1  # about the 1 s of motion, not the 2 s record
    assert cut.position[0, 1] < 0.002 and cut.position[-1, 1] > 0.198
    assert len(demo.trimmed(speed_threshold=0.2).t) < len(cut.t)


def test_leading_stamp_is_read_from_the_cdr_header():
    assert leading_stamp_ns(pose_cdr(12.25, 0.0, 0.0)) == 12_250_000_000
    big_endian = b"\x00\x00\x00\x00" + (3).to_bytes(4, "big") + (7).to_bytes(4, "big")
    assert leading_stamp_ns(big_endian) == 3_000_000_007


def test_sim_log_time_is_the_clock_at_arrival_never_before_the_stamp():
    clock = ReceiveClock(sim=True)
    clock.on_clock(received_ns=1_000, sim_ns=5_000_000_000)
    clock.on_clock(received_ns=2_000, sim_ns=5_010_000_000)
    assert clock.log_time("/a", received_ns=1_500, stamp_ns=4_990_000_000) == 5_000_000_000  # arrived at 5.00
    # the executor only runs the callback after later /clock samples: arrival time still counts
    clock.on_clock(received_ns=3_000, sim_ns=5_300_000_000)
    assert clock.log_time("/a", received_ns=1_900, stamp_ns=5_000_000_000) == 5_000_000_001  # tie: +1 ns
    assert clock.log_time("/a", received_ns=1_950, stamp_ns=5_010_000_000) == 5_010_000_000  # /clock lags
    assert clock.log_time("/b", received_ns=500, stamp_ns=4_000_000_000) == 4_000_000_000  # before any /clock


def test_wall_log_time_is_the_dds_receive_time():
    clock = ReceiveClock(sim=False)
    first_ns = 1_700_000_000_000_000_000
    assert clock.log_time("/a", received_ns=first_ns, stamp_ns=5) == first_ns
    assert clock.log_time("/a", received_ns=1_600_000_000_000_000_000, stamp_ns=6) == first_ns + 1


# sha256 of load_demo(t, position, orientation) of the bag shipped at 72feaaf, before it was rewritten
SHIPPED_DEMO_SHA256 = "07a37764071273a82f1ab3ea13504df67e266e52a5774cc6442508af1fc52801"


def demo_digest(demo) -> str:
    digest = hashlib.sha256()
    for array in (demo.t, demo.position, demo.orientation):
        digest.update(np.ascontiguousarray(array).tobytes())
    return digest.hexdigest()


def test_shipped_bag_gives_the_arrays_it_always_gave():
    demo = load_demo(SHIPPED)
    assert demo_digest(demo) == SHIPPED_DEMO_SHA256 and demo.t.shape == (392,)


# sha256 of load_demo(t, position, orientation) of data/demos/teacher_demo_realistic as recorded at e9e4b30
SHIPPED_REALISTIC_DEMO_SHA256 = "04b9fda510b4fc0de7323f4915f2f4e71e2a33688ca2a65cf7b9d3d05d1b1982"


def test_the_realistic_bag_gives_the_arrays_it_was_recorded_with_and_differs_from_the_ideal_one():
    demo = load_demo(SHIPPED_REALISTIC)
    assert demo_digest(demo) == SHIPPED_REALISTIC_DEMO_SHA256 and demo.t.shape == (425,)
    assert abs(demo.rate_hz - 100.0) < 1e-6


# the same for data/demos/teacher_demo_free_space_realistic (issue 19), recorded with the free-space work
SHIPPED_FREE_SPACE_DEMO_SHA256 = "72aa72a3ebd6ec60b3524c405f28310e3ebaa355ba630c0e26aef0c106070528"


def test_the_free_space_bag_moves_the_cup_in_x_too():
    demo = load_demo(SHIPPED_FREE_SPACE)
    assert demo_digest(demo) == SHIPPED_FREE_SPACE_DEMO_SHA256 and demo.t.shape == (434,)
    plane = load_demo(SHIPPED_REALISTIC)
    assert np.ptp(demo.position[:, 0]) > 0.1 > 5 * np.ptp(plane.position[:, 0])  # x free, x held


@pytest.mark.parametrize("bag", [SHIPPED, SHIPPED_REALISTIC, SHIPPED_FREE_SPACE],
                         ids=["ideal", "realistic", "free_space"])
def test_shipped_bag_is_what_a_fresh_recording_writes(bag):
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == [f"{bag.name}_0.mcap"] and meta["ros_distro"] == "jazzy"
    header, summary, records = mcap_summary(bag / f"{bag.name}_0.mcap")
    assert yaml.safe_load(records["rosbag2"]["serialized_metadata"]) == meta
    assert header.profile == "ros2"
    for topic in meta["topics_with_message_count"]:
        assert topic["topic_metadata"]["offered_qos_profiles"] and \
            topic["topic_metadata"]["type_description_hash"].startswith("RIHS01_")
    for channel in summary.channels.values():
        assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        assert yaml.safe_load(channel.metadata["offered_qos_profiles"])[0]["reliability"] == "reliable"


@pytest.mark.parametrize("bag", [SHIPPED, SHIPPED_REALISTIC], ids=["ideal", "realistic"])
def test_shipped_bag_log_times_are_no_coarser_than_its_stamps(bag):
    with open(bag / f"{bag.name}_0.mcap", "rb") as f:
        messages = list(make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    topics = {channel.topic for _, channel, _, _ in messages}
    assert len(topics) == 3
    for topic in topics:
        log = np.array([m.log_time for _, c, m, _ in messages if c.topic == topic])
        stamps = np.array([d.header.stamp.sec * 10**9 + d.header.stamp.nanosec
                           for _, c, _, d in messages if c.topic == topic])
        assert np.all(np.diff(log) > 0), f"{topic}: log times not strictly increasing"
        assert np.all(log >= stamps) and np.max(np.diff(log)) <= np.max(np.diff(stamps))


def test_a_copied_bag_has_the_new_name_and_the_same_messages_and_times(tmp_path):
    copy = copy_bag(SHIPPED, tmp_path / "renamed_demo")
    assert sorted(p.name for p in copy.iterdir()) == ["metadata.yaml", "renamed_demo_0.mcap"]
    old = yaml.safe_load((SHIPPED / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    new = yaml.safe_load((copy / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert new["relative_file_paths"] == ["renamed_demo_0.mcap"]
    assert {k: v for k, v in new.items() if k not in ("relative_file_paths", "files")} == \
        {k: v for k, v in old.items() if k not in ("relative_file_paths", "files")}
    messages = []
    for path in (SHIPPED / "teacher_demo_0.mcap", copy / "renamed_demo_0.mcap"):
        with open(path, "rb") as f:
            messages.append([(c.topic, m.log_time, m.publish_time, m.data)
                             for _, c, m in make_reader(f).iter_messages(log_time_order=False)])
    assert messages[0] == messages[1] and len(messages[0]) == 3 * 392
    np.testing.assert_array_equal(load_demo(copy).position, load_demo(SHIPPED).position)
