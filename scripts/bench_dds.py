#!/usr/bin/env python3
"""Latency of a 640x480 RGB image between two processes: bic_ros' Fast DDS profile vs Fast DDS defaults.

Prints how many of the images sent at 20 Hz arrived and the median and 95th percentile of
(receive time − header stamp),
sensor-data QoS, both processes on one host, each configuration in its own ROS domain.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

from bic_ros.cli import ArgumentParser
from bic_ros.ros_env import apply_ros_defaults

PUBLISHER = """
import time
import rclpy
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Image
rclpy.init()
node = rclpy.create_node("bench_image_source")
pub = node.create_publisher(Image, "/bench/image", qos_profile_sensor_data)
msg = Image(height=480, width=640, encoding="rgb8", step=1920, data=bytes(640 * 480 * 3))
end = time.time() + float(__import__("sys").argv[1])
while time.time() < end:
    now = time.time_ns()
    msg.header.stamp.sec, msg.header.stamp.nanosec = now // 10**9, now % 10**9
    pub.publish(msg)
    time.sleep(0.05)
"""

DEFAULT_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="fastdds_defaults" is_default_profile="true"><rtps/></participant>
</profiles>
"""


def measure(label: str, env: dict, seconds: float = 12.0) -> None:
    code = (f"import os, sys, time, numpy as np\n"
            "import rclpy\nfrom rclpy.qos import qos_profile_sensor_data\nfrom sensor_msgs.msg import Image\n"
            "rclpy.init(); node = rclpy.create_node('bench_image_sink'); lat = []\n"
            "node.create_subscription(Image, '/bench/image', lambda m: lat.append((time.time_ns() - "
            "(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)) / 1e6), qos_profile_sensor_data)\n"
            f"end = time.time() + {seconds}\n"
            "while time.time() < end: rclpy.spin_once(node, timeout_sec=0.05)\n"
            "lat = np.array(lat[10:]); print(len(lat), np.median(lat), np.percentile(lat, 95))\n")
    sink = subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, text=True)
    time.sleep(2.0)  # the sink is subscribed before the first image
    sent_for = seconds - 4.0
    source = subprocess.Popen([sys.executable, "-c", PUBLISHER, str(sent_for)], env=env)
    out, _ = sink.communicate(timeout=seconds + 30)
    source.wait(timeout=30)
    n, median, p95 = out.split()
    print(f"{label:<45} {int(n) + 10:4d} of ~{int(sent_for * 20)} images received, "
          f"latency median {float(median):6.2f} ms, 95% {float(p95):6.2f} ms")


def main(argv=None):
    ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)  # --help; no options
    measure("bic_ros profile (16 MB SHM + UDP on 127.0.0.1)",
            apply_ros_defaults(domain_id=91, env=dict(os.environ)))
    with tempfile.NamedTemporaryFile("w", suffix=".xml", delete=False) as f:
        f.write(DEFAULT_PROFILE)
    env = apply_ros_defaults(domain_id=90, env=dict(os.environ, FASTRTPS_DEFAULT_PROFILES_FILE=f.name,
                                                    FASTDDS_DEFAULT_PROFILES_FILE=f.name))
    measure("Fast DDS defaults (512 KB SHM segment)", env)
    os.unlink(f.name)


if __name__ == "__main__":
    main()
