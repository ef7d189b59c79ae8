#!/usr/bin/env python3
"""Accuracy of the two-Kinect fused vision against the simulator's ground truth (issue 19).

Ballistic tosses through the rim with the miss and the horizontal velocity anywhere in the
horizontal plane (a third catches, a third fast > 2.3 m/s), rendered by the default Kinect (looking
along -x) and the side Kinect (looking along +y, its frame clock half a frame later), as
``bic_ros.experiments.free_space_tosses`` throws them. Printed:

1. outcomes and the error of the fused miss vector ``|(dx, dy) - truth|`` (median, p95, max) by
   kind of toss, beside the one-camera detector's error in ``dy`` on the same frames;
2. the error against an offset of the side camera's clock (its stamps shifted, the images not):
   how much unknown offset between the two cameras the fusion tolerates;
3. the error against the side camera's exposure phase (stamps right; the tosses rendered again);
4. the outcome with the side camera silent (all its frames lost);
5. for the placement: at how many of the tosses' true crossing points (the ball put there, the arm
   at rest) the default, the side and a top Kinect's segmentation finds the ball;
6. with ``--kinect N``: N tosses through both Kinects with the realistic profile's Kinect effects
   (and its vision settings), fused and one-camera errors as in 1.

``--save-views DIR`` writes what the default, the side and a candidate top Kinect (1.5 m above the
rim, looking down) see of the ball 5 cm above the rim, 3 cm in x and 5 cm in y off its centre.

    .venv/bin/python scripts/bench_vision_fused.py [--tosses 210] [--phase-tosses 60] [--seed 19]
                                                   [--kinect N] [--save-views DIR]
"""

from __future__ import annotations

import dataclasses
import math
import re
import time
from collections import Counter
from pathlib import Path

import numpy as np

from bic_ros.cli import ArgumentParser, non_negative_int
from bic_ros.experiments.free_space_tosses import measure_fused, random_toss, render_toss, undisturbed
from bic_ros.kuka_fri_sim.camera import SIDE_KINECT, KinectSpec
from bic_ros.kuka_fri_sim.kinect_effects import KinectEffects
from bic_ros.learning.inprocess import camera_view
from bic_ros.kuka_fri_sim.sim import BallInCupSim, SimConfig
from bic_ros.vision import DetectorParams, EpisodeDetector, Outcome

KINDS = ("catch", "fast", "miss")
CLOCK_OFFSETS_MS = (-33.3, -20.0, -10.0, -5.0, -2.0, 0.0, 2.0, 5.0, 10.0, 20.0, 33.3)
PHASES = (0.0, 0.25, 0.5)  # of a frame period


def rendered_tosses(side_phase: float, count: int, seed: int, kinect: KinectEffects | None = None):
    """``count`` undisturbed tosses: (kind, frames by camera, truth (t, dx, dy)), and the two specs;
    ``kinect``: the Kinects' effects (None: the ideal render)."""
    side = dataclasses.replace(SIDE_KINECT, first_exposure=side_phase / SIDE_KINECT.frame_rate)
    sim = BallInCupSim(SimConfig(camera_enabled=True, side_camera=side, kinect=kinect or KinectEffects()))
    rim, rng, tosses, skipped = sim.ground_truth().rim_centre, np.random.default_rng(seed), [], 0
    while len(tosses) < count:
        kind = KINDS[len(tosses) % 3]
        toss = random_toss(rng, rim, kind)
        if not toss.free_flight():
            continue
        frames, truth = render_toss(sim, toss, seed=len(tosses))
        if not undisturbed(toss, truth):
            skipped += 1  # the ball touched the cup's outside or the string before the crossing
            continue
        tosses.append((kind, frames, truth))
    specs = sim.config.cameras
    sim.close()
    return tosses, specs, skipped


def fused_errors_mm(tosses, specs, **options) -> tuple[np.ndarray, list[str]]:
    """|(dx, dy) measured - true| per toss (mm; inf without a CROSSING) and the outcomes."""
    errors, outcomes = [], []
    for _, frames, (_, dx, dy) in tosses:
        result = measure_fused(frames, specs, **options)
        outcomes.append(result["outcome"])
        ok = result["outcome"] == Outcome.CROSSING.name
        errors.append(math.hypot(result["miss_x_m"] - dx, result["miss_y_m"] - dy) * 1e3 if ok else math.inf)
    return np.array(errors), outcomes


def one_camera_errors_mm(tosses, spec, params: DetectorParams | None = None) -> np.ndarray:
    """The default Kinect's own detector: |distance_m - true dy| (mm; inf without a CROSSING)."""
    intrinsics, _ = camera_view(spec)
    errors = []
    for _, frames, (_, _, dy) in tosses:
        detector = EpisodeDetector(intrinsics, params)
        for rgb, depth, stamp in frames[spec.name]:
            detector.update(rgb, depth, stamp)
        result = detector.finish()
        ok = result.outcome is Outcome.CROSSING
        errors.append(abs(result.crossing.distance_m - dy) * 1e3 if ok else math.inf)
    return np.array(errors)


def stats(errors: np.ndarray) -> str:
    found = errors[np.isfinite(errors)]
    if not found.size:
        return f"crossings 0/{errors.size}"
    return (f"crossings {found.size:3d}/{errors.size}  median {np.median(found):6.2f}  "
            f"p95 {np.percentile(found, 95):6.2f}  max {found.max():7.2f} mm  "
            f"within 1 cm {np.mean(errors < 10):4.0%}")


def accuracy_section(tosses, specs):
    kinds = np.array([kind for kind, _, _ in tosses])
    fused, outcomes = fused_errors_mm(tosses, specs)
    single = one_camera_errors_mm(tosses, specs[0])
    print(f"\n1. Fused |(dx, dy)| error, {len(tosses)} tosses (outcomes: "
          + ", ".join(f"{o} {outcomes.count(o)}" for o in sorted(set(outcomes))) + ")")
    for kind in KINDS:
        print(f"  {kind:6s} fused |(dx, dy)|    {stats(fused[kinds == kind])}")
    print(f"  {'all':6s} fused |(dx, dy)|    {stats(fused)}")
    print(f"  {'all':6s} one camera |dy|     {stats(single)}   (the default Kinect's detector, y only)")
    return fused


def clock_offset_section(tosses, specs):
    print("\n2. Side camera's clock off by an offset (its stamps shifted, images as rendered)")
    for offset_ms in CLOCK_OFFSETS_MS:
        errors, outcomes = fused_errors_mm(tosses, specs, clock_offset_s=offset_ms * 1e-3)
        lost = outcomes.count(Outcome.VISION_LOST.name) / len(outcomes)
        print(f"  offset {offset_ms:+6.1f} ms   {stats(errors)}   lost {lost:4.0%}")


def phase_section(count, seed):
    print(f"\n3. Side camera's exposure phase (stamps right), {count} tosses rendered again per phase")
    for phase in PHASES:
        tosses, specs, _ = rendered_tosses(phase, count, seed + 1)
        errors, _ = fused_errors_mm(tosses, specs)
        print(f"  phase {phase:4.2f} frame ({phase / 30 * 1e3:4.1f} ms)   {stats(errors)}")


def lost_view_section(tosses, specs):
    _, outcomes = fused_errors_mm(tosses, specs, drop=(specs[1].name,))
    print("\n4. Side camera silent: " + ", ".join(f"{o} {outcomes.count(o)}" for o in sorted(set(outcomes)))
          + f" of {len(outcomes)}")


#: The thesis' "one above": 1.5 m over the rim looking down, image right = world +y, up = world -x.
TOP_KINECT = KinectSpec(name="kinect_top", position=(0.712, 0.047, 1.85),
                        xyaxes=(0.0, 1.0, 0.0, -1.0, 0.0, 0.0))


def save_views(directory: Path):
    """PNGs of the three placements' views of one ball position (see the module docstring)."""
    import mujoco
    from PIL import Image

    directory.mkdir(parents=True, exist_ok=True)
    for side, names in ((SIDE_KINECT, ("front_view", "side_view")), (TOP_KINECT, (None, "top_view"))):
        sim = BallInCupSim(SimConfig(camera_enabled=True, side_camera=side))
        start = sim.index.ball_qpos.start
        sim.data.qpos[start : start + 3] = sim.ground_truth().rim_centre + [0.03, 0.05, 0.05]
        mujoco.mj_kinematics(sim.model, sim.data)
        for spec, name in zip(sim.config.cameras, names, strict=True):
            if name is not None:
                Image.fromarray(sim.renderer(spec.name).render(sim.data).rgb).save(directory / f"{name}.png")
        sim.close()


def visibility_section(tosses):
    """Section 5: the ball at each true crossing point, seen or not by each placement."""
    import mujoco

    from bic_ros.vision.segmentation import SegmentationParams, detect

    sim = BallInCupSim(SimConfig(camera_enabled=True, side_camera=TOP_KINECT))
    side = BallInCupSim(SimConfig(camera_enabled=True, side_camera=SIDE_KINECT))
    rim, start = sim.ground_truth().rim_centre, sim.index.ball_qpos.start
    seen = {"kinect": 0, SIDE_KINECT.name: 0, TOP_KINECT.name: 0}
    for _, _, (_, dx, dy) in tosses:
        for s in (sim, side):
            s.data.qpos[start : start + 3] = rim + [dx, dy, 0.0]
            mujoco.mj_kinematics(s.model, s.data)
        for s, name in ((sim, "kinect"), (side, SIDE_KINECT.name), (sim, TOP_KINECT.name)):
            seen[name] += detect(s.renderer(name).render(s.data).rgb, SegmentationParams()).ball is not None
    print(f"\n5. Ball found at the true crossing point of the {len(tosses)} tosses (arm at rest): "
          + ", ".join(f"{name} {count / len(tosses):.0%}" for name, count in seen.items()))
    sim.close()
    side.close()


def realistic_section(count, seed):
    """Section 6: the realistic profile's Kinect effects on both Kinects."""
    from bic_ros.params.nodes import FRI_SIM, SCHEMAS, VISION, detector_params, kinect_effects
    from bic_ros.params.profiles import load_profile

    profile = load_profile("realistic", SCHEMAS)
    effects = kinect_effects(FRI_SIM.defaults() | profile["fri_sim"])
    params = detector_params(VISION.defaults() | profile.get("vision", {}))
    started = time.perf_counter()
    tosses, specs, _ = rendered_tosses(SIDE_KINECT.first_exposure * SIDE_KINECT.frame_rate, count, seed + 2,
                                       effects)
    fused, outcomes = fused_errors_mm(tosses, specs, params=params)
    reasons = Counter(re.sub(r"[0-9.]+", "N", measure_fused(frames, specs, params)["reason"])
                      for (_, frames, _), outcome in zip(tosses, outcomes, strict=True)
                      if outcome != Outcome.CROSSING.name)
    print(f"\n6. Realistic Kinect effects on both Kinects ({effects}), vision as in the realistic profile, "
          f"{count} tosses rendered in {time.perf_counter() - started:.0f} s (outcomes: "
          + ", ".join(f"{o} {outcomes.count(o)}" for o in sorted(set(outcomes))) + ")")
    print(f"  all    fused |(dx, dy)|    {stats(fused)}")
    print(f"  all    one camera |dy|     {stats(one_camera_errors_mm(tosses, specs[0], params))}")
    for reason, count in reasons.most_common():
        print(f"  {count:3d} x {reason}")


def main():
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tosses", type=non_negative_int, default=210,
                        help="tosses of sections 1-5 (0: skip them)")
    parser.add_argument("--phase-tosses", type=non_negative_int, default=60)
    parser.add_argument("--seed", type=non_negative_int, default=19)
    parser.add_argument("--kinect", type=non_negative_int, default=0, metavar="N",
                        help="also N tosses through the realistic profile's Kinect effects")
    parser.add_argument("--save-views", type=Path, metavar="DIR", help="only write the placements' views")
    args = parser.parse_args()
    if args.save_views and args.save_views.exists() and not args.save_views.is_dir():
        parser.error(f"--save-views {args.save_views} is a file, not a directory")
    if args.save_views:
        save_views(args.save_views)
        return
    if args.tosses:
        ideal_sections(args)
    if args.kinect:
        realistic_section(args.kinect, args.seed)


def ideal_sections(args):
    """Sections 1-5, on ``args.tosses`` tosses through the ideal Kinects."""
    started = time.perf_counter()
    tosses, specs, skipped = rendered_tosses(SIDE_KINECT.first_exposure * SIDE_KINECT.frame_rate, args.tosses,
                                             args.seed)
    frames = sum(len(f) for _, by_camera, _ in tosses for f in by_camera.values())
    print(f"{len(tosses)} tosses rendered ({frames} frames, {skipped} skipped: touched before the crossing) "
          f"in {time.perf_counter() - started:.0f} s; cameras "
          + ", ".join(f"{s.name} at {s.position} phase {s.first_exposure * 1e3:.1f} ms" for s in specs))
    accuracy_section(tosses, specs)
    clock_offset_section(tosses, specs)
    if args.phase_tosses:
        phase_section(args.phase_tosses, args.seed)
    lost_view_section(tosses, specs)
    visibility_section(tosses)
    print(f"\ntotal {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
