"""``ros2 topic echo`` for machines without ros2cli: print any topic as the same YAML.

The message type is discovered from the graph, the subscription's QoS is matched to the
publishers' (reliable only if every publisher is, transient-local likewise, as ``ros2 topic echo``
does), and every message is printed by :func:`bic_ros.msg_yaml.message_to_yaml` followed by
``---``.

Exit codes: 0 after ``--once``/``--count`` messages or ctrl+C, 1 when the topic did not appear
within ``--timeout`` seconds, 2 when its type cannot be decoded here.
"""

from __future__ import annotations

import importlib
import sys
import time

from bic_ros.cli import ArgumentParser, non_negative_float, non_negative_int
from bic_ros.ros_env import apply_ros_defaults
from bic_ros.msg_yaml import DEFAULT_TRUNCATE_LENGTH, is_message, message_to_yaml


class EchoError(RuntimeError):
    """A problem that ends the echo with a message and an exit code."""

    def __init__(self, message: str, exit_code: int):
        super().__init__(message)
        self.exit_code = exit_code


def import_message_type(type_name: str):
    """The message class for ``pkg/msg/Name`` (or ``pkg/Name``); EchoError names what is missing."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise EchoError(f"invalid message type '{type_name}'", 2)
    package, kind, name = parts
    try:
        module = importlib.import_module(f"{package}.{kind}")
    except ModuleNotFoundError:
        wheel = "ros-jazzy-" + package.replace("_", "-")
        raise EchoError(
            f"cannot decode type '{type_name}': the message package '{package}' is not installed "
            f"in this Python environment (try: pip install {wheel})", 2) from None
    try:
        return getattr(module, name)
    except AttributeError:
        raise EchoError(f"package '{package}' has no message '{name}' (type '{type_name}')", 2) from None


def matched_qos(node, topic: str):
    """Sensor-data QoS adjusted to the publishers of ``topic`` as ``ros2 topic echo`` does."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

    qos = QoSProfile(**{k: getattr(qos_profile_sensor_data, k)
                        for k in ("history", "depth", "reliability", "durability")})
    publishers = node.get_publishers_info_by_topic(topic)
    if publishers:
        reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
        latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
        qos.reliability = ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
    return qos


def select_field(msg, path: list[str]):
    for name in path:
        try:
            msg = getattr(msg, name)
        except AttributeError:
            raise EchoError(f"invalid field '{'.'.join(path)}': no '{name}' in {type(msg).__name__}",
                            2) from None
    return msg


def format_message(msg, field: list[str] | None, truncate_length, no_arr: bool, no_str: bool) -> str:
    """One printed record: YAML (or the plain value of a non-message field) and ``---``."""
    value = select_field(msg, field) if field else msg
    if not is_message(value):
        return f"{value}\n---\n"
    return message_to_yaml(value, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str) + "---\n"


def wait_for_type(node, executor, topic: str, timeout: float) -> str:
    """Spin until ``topic`` appears in the graph and return its single type name."""
    start = time.monotonic()
    deadline = start + timeout if timeout > 0 else float("inf")
    announced = False
    while True:
        types = dict(node.get_topic_names_and_types()).get(topic)
        if types:
            if len(types) > 1:
                raise EchoError(f"cannot echo '{topic}': it carries several types: {', '.join(types)}", 2)
            return types[0]
        if time.monotonic() > deadline:
            raise EchoError(f"topic '{topic}' did not appear within {timeout:g} s "
                            f"(ROS_DOMAIN_ID={node.context.get_domain_id()})", 1)
        if not announced and time.monotonic() - start > 1.0:  # discovery itself takes ~0.5 s
            print(f"waiting for topic '{topic}' to be published ...", file=sys.stderr, flush=True)
            announced = True
        executor.spin_once(timeout_sec=0.1)


def parse_args(argv=None):
    p = ArgumentParser(prog="echo.py", description="Print messages of a ROS 2 topic as YAML, "
                                                            "like 'ros2 topic echo'.")
    p.add_argument("topic", help="topic name, e.g. /logic/episode")
    p.add_argument("--once", action="store_true", help="print the first message and exit")
    p.add_argument("--count", type=non_negative_int, default=0, metavar="N", help="exit after N messages")
    p.add_argument("--field", help="print only this (dotted) field, e.g. pose.position")
    p.add_argument("--no-arr", action="store_true", help="summarise array fields")
    p.add_argument("--no-str", action="store_true", help="summarise string fields")
    p.add_argument("--full-length", "-f", action="store_true", help="do not truncate arrays and strings")
    p.add_argument("--truncate-length", "-l", type=non_negative_int, default=DEFAULT_TRUNCATE_LENGTH)
    p.add_argument("--timeout", type=non_negative_float, default=30.0,
                   help="seconds to wait for the topic to appear (0 = forever; default 30)")
    args = p.parse_args(argv)
    args.topic = args.topic if args.topic.startswith("/") else "/" + args.topic
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_full_topic_name import validate_full_topic_name

    try:  # before a node exists: a name no publisher can have is not waited for
        validate_full_topic_name(args.topic)
    except InvalidTopicNameException as err:
        reason = str(err).splitlines()[0].removeprefix("Invalid topic name: ").rstrip(":")
        p.error(f"{args.topic!r} is not a topic name: {reason}")
    if args.once:
        args.count = 1
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    apply_ros_defaults()
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    field = [f for f in (args.field or "").split(".") if f] or None
    truncate = None if args.full_length else args.truncate_length
    topic = args.topic
    rclpy.init()
    node = rclpy.create_node(f"bic_ros_echo_{abs(hash((time.time(), id(args)))) % 10**8}")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    printed = 0
    try:
        msg_type = import_message_type(wait_for_type(node, executor, topic, args.timeout))

        def on_message(msg):
            nonlocal printed
            if args.count and printed >= args.count:
                return
            sys.stdout.write(format_message(msg, field, truncate, args.no_arr, args.no_str))
            sys.stdout.flush()
            printed += 1

        node.create_subscription(msg_type, topic, on_message, matched_qos(node, topic))
        while rclpy.ok() and not (args.count and printed >= args.count):
            executor.spin_once(timeout_sec=0.1)
        return 0
    except EchoError as err:
        print(f"echo.py: {err}", file=sys.stderr)
        return err.exit_code
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
