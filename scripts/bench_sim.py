"""Benchmark of the simulator and the fri_sim node: prints figures, asserts nothing.

Run: ``.venv/bin/python scripts/bench_sim.py [--against COMMIT] [--repeats 3] [--domain-id 97]``
``[--only node]``.

* restitution, physics + controller (the "feedforward full, dynamics every 10 steps" figure is the
  moonshot's reference), one Kinect frame;
* the rendering floor: rendering + the vision detector per sim second over the frames of a swing
  (what a camera-on graph cannot go below on one core);
* the fri_sim node in lock-step with a streaming client, camera off and on; camera on is also
  given as a ratio to the floor. With ``--against COMMIT`` the node figures of that commit's code
  (its ``bic_ros`` exported by ``git archive``, same interpreter and dependencies) are measured in
  the same run, before this checkout's: before/after on the same machine at the same load.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from bic_ros.kuka_fri_sim import BallInCupSim, SimConfig, execute_trajectory, measure_restitution
from bic_ros.kuka_fri_sim.trajectory import minimum_jerk_strokes

SCRIPTS = Path(__file__).resolve().parent

#: Minimum-jerk stroke with the demonstration's peak speed and acceleration (1.5 m/s, 11.7 m/s^2).
STROKE_LENGTH, STROKE_TIME = 0.316, 0.395


def swing_path(start, cycle_time):
    """Back-and-forth swing in y through the start point, peak cup speed 1.5 m/s."""
    half = (0.5 * STROKE_TIME + 0.1, [0.0, -0.5 * STROKE_LENGTH, 0.0])
    full = (STROKE_TIME, [0.0, STROKE_LENGTH, 0.0])
    back = (0.5 * STROKE_TIME + 0.1, [0.0, -0.5 * STROKE_LENGTH, 0.0])
    return minimum_jerk_strokes(start, [half, full, back, (0.3, [0.0, 0.0, 0.0])], cycle_time)


def bench_restitution():
    print("restitution (ball on the cup floor, cup immobile)")
    for timestep in (0.001, 0.002):
        values = [measure_restitution(timestep=timestep, drop_height=h) for h in (0.02, 0.05, 0.2)]
        print(f"  dt {timestep * 1e3:.0f} ms, drops 2/5/20 cm: "
              + " / ".join(f"{v:.3f}" for v in values))


def bench_physics_controller(repeats: int = 3):
    """Real-time factor of physics + controller + FRI facade, and tracking of a 1.5 m/s swing."""
    print("physics + controller, 1.5 m/s swing in y at 5000 N/m, damping 0.7 (best of "
          f"{repeats})")
    for feedforward, period in (("none", 10), ("none", 1), ("velocity", 10), ("full", 10)):
        sim = BallInCupSim(SimConfig(feedforward=feedforward, dynamics_update_steps=period))
        best = np.inf
        for _ in range(repeats):
            start = sim.reset().tcp_position
            path = swing_path(start, sim.config.cycle_time)
            t0, wall = sim.time, time.perf_counter()
            result = execute_trajectory(sim, path, hold_time=0.3)
            best = min(best, time.perf_counter() - wall)
        speed = sim.time - t0
        err = np.abs(result.tracking_error).max(axis=0) * 1e3
        print(f"  feedforward {feedforward:8s} dynamics every {period:2d} steps: "
              f"RTF {speed / best:5.1f}x  max error x/y/z {err[0]:5.1f} / {err[1]:5.1f} / "
              f"{err[2]:4.1f} mm  peak joint speed {result.peak_joint_speed_ratio.max():.3f} "
              f"of limit (A{result.peak_joint_speed_ratio.argmax() + 1})  "
              f"stop: {result.safety_stop}")


def bench_render(frames: int = 30):
    sim = BallInCupSim()
    sim.reset()
    sim.render()  # context creation
    wall = time.perf_counter()
    for _ in range(frames):
        sim.render()
    per_frame = (time.perf_counter() - wall) / frames * 1e3
    print(f"render 640x480 RGB + depth (no shadows/reflections/MSAA): {per_frame:.1f} ms/frame")
    sim.close()


def bench_rendering_floor(swings: int = 2) -> float:
    """Wall seconds per sim second of rendering the Kinect and running the vision detector on it.

    The frames of back-and-forth swings (30 per sim second) are rendered as the simulator renders
    them and fed to :class:`~bic_ros.vision.EpisodeDetector` as one episode, as the vision node does.
    """
    from bic_ros.vision import CameraIntrinsics, EpisodeDetector

    sim = BallInCupSim(SimConfig(camera_enabled=True))
    sim.reset()
    sim.render()  # context creation
    frames, render_s = [], 0.0
    render = sim.camera.render

    def timed_render(data):
        nonlocal render_s
        wall = time.perf_counter()
        frames.append(render(data))
        render_s += time.perf_counter() - wall
        return frames[-1]

    sim.camera.render = timed_render
    start = sim.reset().tcp_position
    frames.clear()
    render_s, t0 = 0.0, sim.time
    execute_trajectory(sim, np.vstack([swing_path(start, sim.config.cycle_time)] * swings), hold_time=0.0)
    sim_s = sim.time - t0
    spec = sim.config.camera
    intrinsics = CameraIntrinsics.from_camera_info(spec.intrinsics.ravel(), spec.width, spec.height)
    detector = EpisodeDetector(intrinsics)
    wall = time.perf_counter()
    for frame in frames:
        detector.update(frame.rgb, frame.depth, frame.time)
    vision_s = time.perf_counter() - wall
    detector.finish()
    sim.close()
    floor = (render_s + vision_s) / sim_s
    print(f"rendering floor over {len(frames)} frames ({len(frames) / sim_s:.0f} per sim s): render "
          f"{render_s / len(frames) * 1e3:.1f} ms + vision {vision_s / len(frames) * 1e3:.1f} ms a frame = "
          f"{floor:.3f} s per sim s (at most {1 / floor:.1f}x real time with the camera on one core)")
    return floor


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (``/proc/<pid>/stat`` fields 14, 15): robust to a loaded machine."""
    import os
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def bench_node_lock_step(camera: bool, seconds: float = 6.0, domain_id: int = 97) -> float:
    """Real-time factor of the fri_sim node process in lock-step, answered by a streaming client.

    The node runs as its own process (as in bringup); this process is the FRI remote, streaming
    back-and-forth swings through :class:`~bic_ros.nodes.fri_client.TrajectoryStreamer` in
    command mode; with the camera on, a second node, spun by its own executor thread (as the
    vision node is another process), receives every image. The figure runs from the request of
    command mode to the measurement after the last sample: in wall time, and in sim time by the
    measurements' stamps (the handshake's cycles included, the node's idle cycles before it serves
    the request not), so it does not depend on when this loop sees the state.
    """
    import os
    import subprocess
    import sys
    import threading

    from bic_ros.ros_env import apply_ros_defaults

    env = apply_ros_defaults(domain_id=domain_id, env=dict(os.environ))
    os.environ.update(env)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image
    from std_srvs.srv import SetBool

    from bic_ros.nodes.fri_client import TrajectoryStreamer, stamp_ns

    node_proc = subprocess.Popen([sys.executable, "-m", "bic_ros.nodes.fri_sim_node", "--ros-args",
                                  "-p", f"camera_enabled:={str(camera).lower()}",
                                  "-p", "idle_realtime_factor:=5.0"],
                                 env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node, viewer = rclpy.create_node("bench_remote"), rclpy.create_node("bench_camera")
    images = []
    viewer.create_subscription(Image, "/camera/color/image_raw", lambda m: images.append(m.header.stamp),
                               qos_profile_sensor_data)
    camera_executor = SingleThreadedExecutor()
    camera_executor.add_node(viewer)
    camera_thread = threading.Thread(target=camera_executor.spin, daemon=True)
    camera_thread.start()
    streamer = TrajectoryStreamer(node)
    try:
        while streamer.last_measurement is None:
            rclpy.spin_once(node, timeout_sec=0.05)
        p = streamer.last_measurement.pose
        start = np.array([p.position.x, p.position.y, p.position.z])
        quat = [p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]
        swing = swing_path(start, 0.01)
        cycles = int(seconds / 0.01)
        path = np.vstack([swing] * (cycles // len(swing) + 1))[:cycles]
        client = node.create_client(SetBool, "/fri/command_mode")
        client.wait_for_service(timeout_sec=20)
        images.clear()
        wall0, stamp0 = time.perf_counter(), stamp_ns(streamer.last_measurement.header.stamp)
        node_cpu0, remote_cpu0 = cpu_seconds(node_proc.pid), time.process_time()
        future = client.call_async(SetBool.Request(data=True))
        streamer.start(path, np.tile(quat, (len(path), 1)))
        while not streamer.done():
            rclpy.spin_once(node, timeout_sec=0.05)
        wall = time.perf_counter() - wall0
        node_cpu, remote_cpu = cpu_seconds(node_proc.pid) - node_cpu0, time.process_time() - remote_cpu0
        # streamed cycles and the handshake's; not the idle cycles before the request was served
        handshake = int(streamer.fri_values.get("handshake_cycles", "10")) * 0.01
        sim_s = streamer.samples_sent() * 0.01 + handshake
        time.sleep(0.2)  # the last frames on their way
        shown = sum(stamp0 < stamp_ns(stamp) for stamp in images)
        received = (f", {shown / wall:.0f} images/s received, {shown / sim_s:.1f} per sim s"
                    if camera else "")
        print(f"fri_sim node, lock-step, streaming client, camera {'on ' if camera else 'off'}: "
              f"real-time factor {sim_s / wall:.1f}x ({sim_s:.1f} s sim in {wall:.2f} s wall{received}); "
              f"CPU s per sim s: node {node_cpu / sim_s:.3f}, remote {remote_cpu / sim_s:.3f}")
        del future
        return sim_s / wall
    finally:
        camera_executor.shutdown()
        camera_thread.join(5)
        viewer.destroy_node()
        node.destroy_node()
        rclpy.try_shutdown()
        node_proc.terminate()
        node_proc.wait(10)


def bench_nodes(domain_id: int, repeats: int) -> tuple[float, float]:
    """Best of ``repeats`` lock-step real-time factors, camera off and on, runs interleaved."""
    best_off = best_on = 0.0
    for _ in range(repeats):
        best_off = max(best_off, bench_node_lock_step(camera=False, domain_id=domain_id))
        best_on = max(best_on, bench_node_lock_step(camera=True, domain_id=domain_id))
    if repeats > 1:
        print(f"  best of {repeats}: camera off {best_off:.1f}x, camera on {best_on:.2f}x", flush=True)
    return best_off, best_on


def bench_node_at_commit(commit: str, domain_id: int, repo: Path, repeats: int) -> None:
    """The lock-step node figures of ``commit``'s code, camera off and on, in a child process that
    imports ``bic_ros`` from that commit's tree and this script's measurement."""
    from bic_ros.code_at_commit import environment, exported_commit, resolve

    print(f"--- commit {resolve(commit, repo)[:12]} (before) ---", flush=True)
    # this script's measurement, that commit's bic_ros (nodes, streamer, simulator)
    code = (f"import sys; sys.path.insert(0, {str(SCRIPTS)!r}); import bench_sim as b; "
            f"b.bench_nodes(domain_id={domain_id}, repeats={repeats})")
    with exported_commit(commit, repo) as tree:
        subprocess.run([sys.executable, "-c", code], cwd=tree, env=environment(tree), check=True)


def this_checkout() -> str:
    done = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=SCRIPTS, capture_output=True,
                          text=True)
    return done.stdout.strip() or "?"


def main(argv=None) -> int:
    # bic_ros.cli imported here: the --against child imports this module with another commit's bic_ros
    from bic_ros.cli import ArgumentParser, domain_id, positive_int

    p = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--against", metavar="COMMIT", help="also measure the node figures of this commit's code")
    p.add_argument("--repo", type=Path, default=SCRIPTS.parent,
                   help="git repository holding COMMIT (default: this script's checkout)")
    p.add_argument("--domain-id", type=domain_id, default=97, help="ROS_DOMAIN_ID of the node benchmarks")
    p.add_argument("--repeats", type=positive_int, default=1,
                   help="runs of each node figure (the best is kept)")
    p.add_argument("--only", choices=["node"], help="node: only the floor and the node figures")
    args = p.parse_args(argv)
    if args.against:  # refused before anything is measured
        from bic_ros.code_at_commit import resolve

        try:
            resolve(args.against, args.repo)
        except ValueError as err:
            p.exit(2, f"bench_sim: {err}\n")
    if args.only is None:
        bench_restitution()
        bench_physics_controller()
        bench_render()
    floor = bench_rendering_floor()
    if args.against:
        bench_node_at_commit(args.against, args.domain_id, args.repo, args.repeats)
        print(f"--- this checkout, {this_checkout()} (after) ---", flush=True)
    _, on = bench_nodes(args.domain_id, args.repeats)
    print(f"camera on: {on:.2f}x real time = {on * floor:.2f} of the rendering floor's {1 / floor:.1f}x "
          f"(wall per sim s {1 / on:.3f} s against the floor's {floor:.3f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
