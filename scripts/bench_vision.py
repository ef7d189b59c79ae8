#!/usr/bin/env python3
"""Print timing and accuracy figures of bic_ros.vision (issue 6).

1. Processing time of one 640x480 RGB + depth frame by ``EpisodeDetector.update`` (target < 5 ms)
   on synthetic and on simulator-rendered frames (median and 95th percentile).
2. Accuracy on synthetic ray-cast frames: ball-centre error (px) and ball-to-rim offset error (mm)
   with the cup 1-2.5 m away; crossing-distance error of generated swings (a third of them fast,
   > 10 cm between frames) with all frames, every third frame dropped, and the 4 frames around
   the crossing dropped, for the thesis' straight line and the two Kalman models.
3. The same on frames rendered by the MuJoCo simulator (bic_ros.kuka_fri_sim): static ball
   positions at three camera distances, and ballistic tosses (string slack) against the
   simulator's ground-truth crossing, including catches and fast tosses.
4. With ``--kinect``: the same tosses through the Kinect v1 effects of the realistic profile
   (bic_ros/config/profiles/realistic.yaml), each effect alone and all together: crossing error
   against the ground truth, the fraction without a measured crossing (lost) and the fraction
   more than 2 cm off (wrong), thesis line and Kalman filter, plus the CPU time per frame kept
   (simulation, render and effects; a dropped frame's simulation counts) and its ratio to the ideal
   render's. ``--kinect-cost`` prints only that cost, the variants timed in interleaved rounds.

Every crossing row is measured with the region of interest (the default, ``roi_margin_px`` 40)
and again searching every frame whole: ``ROI vs full frame`` gives the largest difference of the
two measured distances and whether both found the same crossings; timing is given for both.

    .venv/bin/python scripts/bench_vision.py [--swings 100] [--tosses 16] [--timing-frames 300] [--no-sim]
                                             [--no-synthetic] [--kinect]
    .venv/bin/python scripts/bench_vision.py --kinect-cost [--tosses 6] [--rounds 3]
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from bic_ros.cli import ArgumentParser, positive_int
from bic_ros.vision import (CameraIntrinsics, DetectorParams, EpisodeDetector, KalmanParams, MotionModel,
                            Outcome)
from bic_ros.vision.synthetic import SyntheticScene, render_swing, swing_through_rim, true_crossing

FRAME_PERIOD = 1 / 30
MODES = {
    "thesis line": DetectorParams(kalman=None),
    "KF const-vel": DetectorParams(
        kalman=KalmanParams(model=MotionModel.CONSTANT_VELOCITY, acceleration_noise_mps2=20.0)
    ),
    "KF ballistic": DetectorParams(),
}
DROPS = {
    "all frames": lambda k, dt: True,
    "every 3rd dropped": lambda k, dt: k % 3 != 2,
    "4 around crossing dropped": lambda k, dt: abs(dt) > 2 * FRAME_PERIOD,
}


def update_times_ms(intrinsics, frames, count, params=None):
    """Per-frame times of EpisodeDetector.update, cycling through ``frames`` as episodes."""
    detector = EpisodeDetector(intrinsics, params)
    times = []
    while len(times) < count:
        for rgb, depth, stamp in frames:
            start = time.perf_counter()
            detector.update(rgb, depth, stamp)
            times.append(time.perf_counter() - start)
        detector.finish()
    return np.array(times[:count]) * 1e3


def print_timing(label, times):
    print(f"  {label:28s} median {np.median(times):5.2f} ms   p95 {np.percentile(times, 95):5.2f} ms   "
          f"(n={times.size})")


def full_frame(params: DetectorParams) -> DetectorParams:
    return dataclasses.replace(params, roi_margin_px=0)


def error_row(label, errors_mm, total, full_frame_errors_mm=None):
    found = errors_mm[np.isfinite(errors_mm)]
    if found.size == 0:
        print(f"  {label:44s} crossings 0/{total}")
        return
    roi = ""
    if full_frame_errors_mm is not None:
        same = np.array_equal(np.isfinite(errors_mm), np.isfinite(full_frame_errors_mm))
        both = np.isfinite(errors_mm) & np.isfinite(full_frame_errors_mm)
        delta = np.abs(errors_mm[both] - full_frame_errors_mm[both]).max(initial=0.0)
        roi = f"   ROI vs full frame: {'same' if same else 'OTHER'} crossings, max |diff| {delta:.3g} mm"
    print(
        f"  {label:44s} crossings {found.size:3d}/{total}  mean {found.mean():6.2f}"
        f"  p95 {np.percentile(found, 95):6.2f}"
        f"  max {found.max():6.2f} mm   within 1 cm: {np.mean(errors_mm < 10):4.0%}{roi}"
    )


def crossing_errors_mm(intrinsics, episodes_frames, truths, params, keep):
    """|measured − true| distance (mm; inf without a CROSSING outcome) per episode."""
    errors = []
    for frames, (t_c, distance) in zip(episodes_frames, truths, strict=True):
        detector = EpisodeDetector(intrinsics, params)
        for k, (rgb, depth, stamp) in enumerate(frames):
            if keep(k, stamp - t_c):
                detector.update(rgb, depth, stamp)
        episode = detector.finish()
        ok = episode.outcome is Outcome.CROSSING
        errors.append(abs(episode.crossing.distance_m - distance) * 1e3 if ok else math.inf)
    return np.array(errors)


def static_accuracy(intrinsics, depth, render, rng, count=12):
    """Ball-centre error (px) and ball-to-rim offset error (mm) over random ball positions."""
    centre_errors, offset_errors = [], []
    detector = EpisodeDetector(intrinsics)
    for k in range(count):
        dy, dz = rng.uniform(-0.25, 0.25), rng.uniform(0.0, 0.1)
        rgb, depth_image, ball_px, true_offset = render(dy, dz)
        frame = detector.update(rgb, depth_image, float(k))
        found = frame.detection
        if found.ball_centre is None or frame.depth_m is None:
            continue
        centre_errors.append(np.linalg.norm(np.subtract(found.ball_centre, ball_px)))
        measured = (found.ball_centre[0] - found.rim_centre[0]) * frame.depth_m / intrinsics.fx
        offset_errors.append(abs(measured - true_offset) * 1e3)
    centre, offset = np.array(centre_errors), np.array(offset_errors)
    print(
        f"  cup at {depth:4.2f} m: ball centre error mean {centre.mean():.2f} max {centre.max():.2f} px;"
        f" offset error mean {offset.mean():.2f} max {offset.max():.2f} mm  (n={centre.size}/{count})"
    )


def synthetic_section(args):
    scene = SyntheticScene()
    rng = np.random.default_rng(6)
    print("\nSynthetic ray-cast frames (640x480, f = 525 px, camera at the rim height)")
    for depth in (1.0, 1.5, 2.0, 2.5):
        cup = np.array([depth, 0.0, 0.35])

        def render(dy, dz, cup=cup):
            ball = scene.rim_centre_world(cup) + [0.0, dy, dz]
            rgb, depth_image = scene.render(ball, cup)
            return rgb, depth_image, scene.project(ball)[0], -dy  # image-right is world -y

        static_accuracy(scene.intrinsics, depth, render, rng)

    swings, fast = [], 0
    for k in range(args.swings):
        is_fast = k % 3 == 0
        fast += is_fast
        swings.append(
            swing_through_rim(
                (rng.uniform(1.0, 2.5), rng.uniform(-0.2, 0.2), rng.uniform(0.25, 0.45)),
                offset=rng.uniform(-0.2, 0.2),
                horizontal_speed=rng.choice([-1, 1])
                * (rng.uniform(2.5, 3.0) if is_fast else rng.uniform(0.0, 2.0)),
                drop_height=rng.uniform(0.25, 0.35) if is_fast else rng.uniform(0.03, 0.25),
                cup_velocity=((0.0, rng.uniform(-0.8, 0.8), rng.uniform(-0.4, 0.4)) if k % 2
                              else (0.0, 0.0, 0.0)),
            )
        )
    stamps = 0.0123 + np.arange(0.2, 0.8, FRAME_PERIOD)
    episodes = [render_swing(scene, swing, stamps) for swing in swings]
    truths = [true_crossing(swing, scene.cup_height, 1.0) for swing in swings]
    print(f"  crossing-distance error, {len(swings)} swings ({fast} fast: > 10 cm/frame), "
          "half with a moving cup:")
    for drop_name, keep in DROPS.items():
        for mode_name, params in MODES.items():
            errors = crossing_errors_mm(scene.intrinsics, episodes, truths, params, keep)
            whole = crossing_errors_mm(scene.intrinsics, episodes, truths, full_frame(params), keep)
            error_row(f"{drop_name:26s} {mode_name}", errors, len(swings), whole)
    print("Timing, synthetic frames:")
    print_timing("EpisodeDetector.update", update_times_ms(scene.intrinsics, episodes[0], args.timing_frames))
    print_timing("  full frame (no ROI)", update_times_ms(scene.intrinsics, episodes[0], args.timing_frames,
                                                           full_frame(DetectorParams())))


def simulator_section(args):
    from bic_ros.kuka_fri_sim.camera import KinectSpec
    from bic_ros.kuka_fri_sim.sim import BallInCupSim, SimConfig

    print("\nFrames rendered by the MuJoCo simulator (Kinect looking along world -x, 20 cm below the rim)")
    rng = np.random.default_rng(11)
    rim_x = BallInCupSim().ground_truth().rim_centre[0]
    for distance in (1.0, 1.75, 2.5):
        sim = BallInCupSim(SimConfig(camera=KinectSpec(position=(rim_x + distance, 0.05, 0.15))))
        spec, rim = sim.config.camera, sim.ground_truth().rim_centre
        start = sim.index.ball_qpos.start

        def render(dy, dz, sim=sim, spec=spec, rim=rim, start=start):
            ball = rim + [0.0, dy, dz]
            sim.data.qpos[start : start + 3] = ball
            frame = sim.render()
            return frame.rgb, frame.depth, spec.project(ball)[0], dy  # image-right is world +y

        intrinsics = CameraIntrinsics.from_camera_info(spec.intrinsics, spec.width, spec.height)
        static_accuracy(intrinsics, distance, render, rng)
        sim.close()

    sim = BallInCupSim(SimConfig(camera_enabled=True))
    spec = sim.config.camera
    intrinsics = CameraIntrinsics.from_camera_info(spec.intrinsics, spec.width, spec.height)
    episodes, truths, kinds, tosses = make_tosses(sim, rng, args.tosses)
    print(f"  crossing-distance error vs the simulator's ground truth, {len(episodes)} tosses "
          f"({kinds.count('catch')} catches, {kinds.count('fast')} fast > 10 cm/frame):")
    for drop_name, keep in DROPS.items():
        for mode_name in ("thesis line", "KF ballistic"):
            errors = crossing_errors_mm(intrinsics, episodes, truths, MODES[mode_name], keep)
            whole = crossing_errors_mm(intrinsics, episodes, truths, full_frame(MODES[mode_name]), keep)
            error_row(f"{drop_name:26s} {mode_name}", errors, len(episodes), whole)
            by_toss = " ".join(f"{k[0]}{e:.1f}" for k, e in zip(kinds, errors, strict=True))
            print("      by toss (mm):", by_toss)
    catches = [k == "catch" for k in kinds]
    for mode_name in ("thesis line", "KF ballistic"):
        errors = crossing_errors_mm(intrinsics, episodes, truths, MODES[mode_name], DROPS["all frames"])
        error_row(f"catches only, all frames  {mode_name}", errors[catches], sum(catches))
    print("Timing, rendered frames:")
    print_timing("EpisodeDetector.update", update_times_ms(intrinsics, episodes[0], args.timing_frames))
    print_timing("  full frame (no ROI)", update_times_ms(intrinsics, episodes[0], args.timing_frames,
                                                           full_frame(DetectorParams())))
    sim.close()
    return tosses


def toss_frames(sim, swing, crossing_time, seed):
    """Frames (rgb, depth, stamp) of one free-flight toss and its ground-truth crossing (or None)."""
    sim.reset(seed)  # the seed of the Kinect's noise, per toss
    sim.data.qpos[sim.index.ball_qpos] = np.concatenate([swing.ball_start, [1.0, 0.0, 0.0, 0.0]])
    sim.data.qvel[sim.index.ball_dof] = np.concatenate([swing.ball_velocity, [0.0, 0.0, 0.0]])
    frames = []
    for _ in range(round((crossing_time + 0.15) / sim.config.cycle_time)):
        frames += [(f.rgb, f.depth, f.time) for f in sim.cycle(None).frames]
    return frames, sim.ground_truth().crossing


def make_tosses(sim, rng, count):
    """``count`` ballistic tosses through the rim height (a third catches, a third fast)."""
    anchor = sim.ground_truth().rim_centre - [0.0, 0.0, 0.05]
    episodes, truths, kinds, tosses = [], [], [], []
    while len(episodes) < count:
        kind = ("catch", "fast", "miss")[len(episodes) % 3]
        distance = (rng.uniform(-0.025, 0.025) if kind == "catch"
                    else rng.choice([-1, 1]) * rng.uniform(0.06, 0.25))
        speed = rng.uniform(2.3, 3.0) if kind == "fast" else rng.uniform(0.0, 1.5)
        drop = rng.uniform(0.25, 0.35) if kind == "fast" else rng.uniform(0.05, 0.3)
        # a random phase of the frames
        crossing_time = (0.12 if kind == "fast" else 0.2) + rng.uniform(0.0, FRAME_PERIOD)
        swing = swing_through_rim(tuple(anchor), -distance, rng.choice([-1, 1]) * speed, drop, crossing_time)
        flight = np.linspace(0, crossing_time + 0.05, 30)
        if max(np.linalg.norm(swing.ball(t) - anchor) for t in flight) > 0.40:
            continue  # the string would go taut: not a free flight
        frames, truth = toss_frames(sim, swing, crossing_time, seed=len(episodes))
        if truth is None:
            continue
        episodes.append(frames)
        truths.append((truth.time, truth.distance))
        kinds.append(kind)
        tosses.append((swing, crossing_time))
    return episodes, truths, kinds, tosses


def realistic_profile():
    """The realistic profile's Kinect effects and vision settings (its file's fri_sim.kinect_* and vision)."""
    from bic_ros.params.nodes import FRI_SIM, SCHEMAS, VISION, kinect_effects
    from bic_ros.params.profiles import load_profile

    profile = load_profile("realistic", SCHEMAS)
    fri_sim = FRI_SIM.defaults() | {k: v for k, v in profile["fri_sim"].items() if k.startswith("kinect_")}
    vision = VISION.defaults() | profile.get("vision", {})
    return kinect_effects(fri_sim), vision


def kinect_variants():
    """The ideal render, each Kinect effect of the realistic profile alone, and all of them."""
    from bic_ros.kuka_fri_sim.kinect_effects import KinectEffects

    realistic, vision = realistic_profile()
    variants = {"ideal": KinectEffects()}
    for field in dataclasses.fields(KinectEffects):
        if getattr(realistic, field.name):
            variants[f"{field.name} only"] = KinectEffects(**{field.name: getattr(realistic, field.name)})
    variants["all (realistic)"] = realistic
    return variants, vision


def toss_cpu_ms(effects, tosses):
    """Episodes (frames), ground truths and CPU ms per kept frame of the tosses through ``effects``."""
    from bic_ros.kuka_fri_sim.sim import BallInCupSim, SimConfig

    sim = BallInCupSim(SimConfig(camera_enabled=True, kinect=effects))
    episodes, truths, started = [], [], time.process_time()
    for k, (swing, crossing_time) in enumerate(tosses):
        frames, truth = toss_frames(sim, swing, crossing_time, seed=k)
        episodes.append(frames)
        truths.append((truth.time, truth.distance))
    per_frame_ms = (time.process_time() - started) / max(sum(len(e) for e in episodes), 1) * 1e3
    sim.close()
    return episodes, truths, per_frame_ms


def kinect_cost_section(args):
    """CPU per frame of each Kinect effect: ``--rounds`` rounds over the variants, medians."""
    from bic_ros.kuka_fri_sim.sim import BallInCupSim, SimConfig

    sim = BallInCupSim(SimConfig(camera_enabled=True))
    _, _, kinds, tosses = make_tosses(sim, np.random.default_rng(11), args.tosses)
    sim.close()
    variants, _ = kinect_variants()
    times = {name: [] for name in variants}
    for _ in range(args.rounds):  # interleaved, so that a change of the machine's load hits all alike
        for name, effects in variants.items():
            times[name].append(toss_cpu_ms(effects, tosses)[2])
    print(f"\nCPU per Kinect frame kept (simulation, render and effects), {len(tosses)} tosses "
          f"({kinds.count('fast')} fast), median of {args.rounds} rounds (min-max):")
    ideal = np.median(times["ideal"])
    for name, values in times.items():
        print(f"  {name:28s} {np.median(values):6.1f} ms ({min(values):5.1f}-{max(values):5.1f})"
              f"  {np.median(values) / ideal:4.1f}x ideal")


def kinect_section(tosses):
    """The simulator's tosses again through the realistic Kinect: each effect alone, then all."""
    from bic_ros.kuka_fri_sim.camera import KinectSpec

    from bic_ros.params.nodes import detector_params

    variants, vision = kinect_variants()
    profiled = detector_params(vision)  # the realistic profile's segmentation (blur streaks) and radii
    round_blob = detector_params({**vision, "ball_streaks": False}).segmentation
    print(f"\nThe same {len(tosses)} tosses through the Kinect v1 effects of the realistic profile "
          f"(radii {'measured' if profiled.estimate_radii else 'told'}, blur streaks "
          f"{'found' if vision['ball_streaks'] else 'not found'} as the profile's vision does except in "
          "'ideal' and the 'round blob' rows; lost: no crossing measured; wrong: > 2 cm from the ground "
          "truth)")
    print(f"  {'effects':28s} {'detector':13s} {'lost':>5s} {'wrong':>6s} {'mean':>7s} {'p95':>7s} "
          f"{'max':>7s} mm   sim + render per frame (CPU, x ideal)")
    ideal_ms = None
    spec = KinectSpec()
    intrinsics = CameraIntrinsics.from_camera_info(spec.intrinsics, spec.width, spec.height)
    for name, effects in variants.items():
        episodes, truths, per_frame_ms = toss_cpu_ms(effects, tosses)
        ideal_ms = ideal_ms or per_frame_ms  # the first variant is the ideal render
        detectors = {mode: dataclasses.replace(MODES[mode], estimate_radii=profiled.estimate_radii,
                                               segmentation=profiled.segmentation)
                     for mode in ("thesis line", "KF ballistic")}
        if name == "ideal":
            detectors = {mode: MODES[mode] for mode in detectors}
        elif vision["ball_streaks"]:
            detectors["KF, round blob"] = dataclasses.replace(detectors["KF ballistic"],
                                                              segmentation=round_blob)
        for mode_name, params in detectors.items():
            errors = crossing_errors_mm(intrinsics, episodes, truths, params, DROPS["all frames"])
            found = errors[np.isfinite(errors)]
            stats = (f"{found.mean():7.1f} {np.percentile(found, 95):7.1f} {found.max():7.1f}" if found.size
                     else f"{'-':>7s} {'-':>7s} {'-':>7s}")
            print(f"  {name:28s} {mode_name:13s} {np.mean(~np.isfinite(errors)):5.0%} "
                  f"{np.mean(np.isfinite(errors) & (errors > 20)):6.0%} {stats}   "
                  f"{per_frame_ms:6.1f} ms CPU {per_frame_ms / ideal_ms:4.1f}x")


def main():
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--swings", type=positive_int, default=100)
    parser.add_argument("--tosses", type=positive_int, default=16)
    parser.add_argument("--timing-frames", type=positive_int, default=300)
    parser.add_argument("--no-sim", action="store_true", help="skip the simulator-rendered section")
    parser.add_argument("--no-synthetic", action="store_true", help="skip the synthetic-frame section")
    parser.add_argument("--kinect", action="store_true",
                        help="also run the simulator's tosses through the realistic profile's Kinect effects")
    parser.add_argument("--kinect-cost", action="store_true",
                        help="only the CPU per frame of each Kinect effect (--tosses, --rounds)")
    parser.add_argument("--rounds", type=positive_int, default=3)
    args = parser.parse_args()
    if args.kinect_cost:
        kinect_cost_section(args)
        return
    if not args.no_synthetic:
        synthetic_section(args)
    if not args.no_sim:
        tosses = simulator_section(args)
        if args.kinect:
            kinect_section(tosses)


if __name__ == "__main__":
    main()
