"""Find the simulated teacher's reference path: CMA-ES through the arm, controller and hand.

Run: ``nice -n 5 .venv/bin/python scripts/find_teacher_path.py`` (one core; the defaults take
20-25 min, ~5800 rollouts). Writes ``src/bic_ros/config/teacher/reference_path.yaml`` (the shipped one is
the default run). ``--start FILE`` continues the robust stage from a saved path. ``--profile NAME``
searches through that simulation profile's arm, scene and hand (its ``fri_sim`` and ``teacher``
values) and writes ``reference_path_NAME.yaml``. ``--free-space`` (issue 19) searches strokes in x, y and z
(``[duration, dx, dy, dz]``) through the free-space teaching mode (compliant in x too), starting
from the profile's y-z path with dx = 0, with |(dx, dy)| at the crossing as the base cost, and
writes ``reference_path_free_space[_NAME].yaml``.

Why through the loop: a hand that merely follows a path that lands when driven exactly does not
land (feasibility notes, 7-DoF section), and a catch amplifies path errors about 10x. So every
candidate is *performed* by :func:`~bic_ros.kuka_fri_sim.teacher.demonstrate` (teaching-mode
impedance, spring-damper hand with tremor) and judged by the ground truth.

Parameters: five minimum-jerk strokes (duration, dy, dz), 15 numbers, searched in units of
0.1 (s or m) around the start guess (free space: 20 numbers). Cost of one demonstration (lower is better):

* base: |d| at the first downward rim crossing, else 1 + how far the ball stayed below the rim;
  minus 1 when the ball ends settled in the cup;
* soft catch: 0.05 s/m times the ball's speed relative to the rim as it crosses it (a hard
  landing bounces the ball back over the rim: the first search's optimum did so in 35 % of
  trials with a 1 mm ball offset);
* penalties: measured cup speed above 2.5 m/s, acceleration above 25 m/s^2, a joint faster
  than 0.95 (``--max-joint-speed``) of its rated speed, a joint angle above ``--max-joint-position`` of
  its software limit (default 1: off), a safety stop, the hand's target outside
  the workspace box, the cup more than 5 cm below its start height, a stroke shorter than 0.12 s.

Stage 1 minimises the nominal cost (the profile's hand, tremor seed 0). Stage 2 minimises the mean cost over
perturbed trials (common random numbers within a generation): every stroke parameter scaled by
(1 + eps N(0, 1)), a fresh tremor seed and a ball offset of ``--ball-noise`` std. The result is
tested on fresh perturbations at several eps and hand variations and saved with the figures.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import cma
import numpy as np

from bic_ros.cli import (ArgumentParser, existing_path, non_negative_float, non_negative_int,
                          positive_float, positive_int)
from bic_ros.kuka_fri_sim import BallInCupSim
from bic_ros.kuka_fri_sim.teacher import TeacherPath, demonstrate
from bic_ros.learning.trial import node_values
from bic_ros.params import SCHEMAS
from bic_ros.params.free_space import free_space_layer, teacher_path_file
from bic_ros.params.nodes import TEACHER_PATHS_DIR, hand_model, sim_config
from bic_ros.params.profiles import DEFAULT_PROFILE, load_profile, profile_names

ROOT = Path(__file__).resolve().parents[1]
#: Start guess (duration s, dy m, dz m): swing back and forth, pull up, move under the ball.
START_STROKES = np.array([
    [0.35, 0.12, 0.00],
    [0.45, -0.26, 0.00],
    [0.45, 0.26, 0.02],
    [0.40, -0.10, 0.18],
    [0.40, -0.04, -0.04],
])
MIN_STROKE_TIME = 0.12
MAX_CUP_SPEED, MAX_CUP_ACCELERATION, MAX_SPEED_RATIO = 2.5, 25.0, 0.95
MAX_POSITION_RATIO = 1.0  # |q| / software limit; 1.0: only the KRC's own stop counts
MAX_Z_DROP = 0.05
SOFT_CATCH_WEIGHT = 0.05  # s/m
SEARCH_SETTLE_TIME = 0.25  # after the 1 s hold: enough to see a settled ball, cheaper than 1 s


def to_path(params, meta=None, width=3) -> TeacherPath:
    strokes = np.asarray(params, dtype=float).reshape(-1, width).copy()
    strokes[:, 0] = np.maximum(strokes[:, 0], 0.05)  # keep the path valid; penalised below
    return TeacherPath(strokes=strokes.tolist(), hold_time=1.0, meta=meta or {})


def motion_figures(result, dt):
    """Peak measured cup speed (m/s) and acceleration (m/s^2) from the 100 Hz samples."""
    velocity = np.diff(result.positions, axis=0) / dt
    acceleration = np.diff(velocity, axis=0) / dt
    return (float(np.linalg.norm(velocity, axis=1).max()),
            float(np.linalg.norm(acceleration, axis=1).max()))


def cost(result, params, sim, width=3, max_speed_ratio=MAX_SPEED_RATIO,
         max_position_ratio=MAX_POSITION_RATIO) -> tuple[float, dict]:
    """Cost of one performed demonstration and the figures it was made of (module docstring)."""
    cfg = sim.config
    speed, acceleration = motion_figures(result, cfg.cycle_time)
    height = result.ball_relative_to_rim[:, 2]
    entry_speed = 0.0
    if result.crossing is not None:
        # free space: the miss vector's length; the plane: |dy| (the reward each learns from)
        base = float(np.hypot(result.crossing.x_distance, result.crossing.distance)) if width == 4 else \
            abs(result.crossing.distance)
        k = int(np.argmax((height[:-1] > 0) & (height[1:] <= 0)))  # row before the crossing
        entry_speed = (height[k] - height[k + 1]) / cfg.cycle_time
    else:
        base = 1.0 + max(0.0, -float(height.max()))
    if result.ball_in_cup:
        base -= 1.0
    lo, hi = np.asarray(cfg.workspace_min), np.asarray(cfg.workspace_max)
    outside = np.maximum(lo - result.reference_positions, 0) + \
        np.maximum(result.reference_positions - hi, 0)
    z_drop = result.positions[0, 2] - MAX_Z_DROP - result.positions[:, 2].min()
    ratio = float(result.peak_joint_speed_ratio.max())
    durations = np.asarray(params).reshape(-1, width)[:, 0]
    too_short = float(np.maximum(MIN_STROKE_TIME - durations, 0).sum())
    penalty = (SOFT_CATCH_WEIGHT * entry_speed + max(0.0, speed - MAX_CUP_SPEED)
               + 0.1 * max(0.0, acceleration - MAX_CUP_ACCELERATION)
               + 5.0 * max(0.0, ratio - max_speed_ratio) + 10.0 * float(outside.max())
               + 5.0 * max(0.0, float(result.peak_joint_position_ratio.max()) - max_position_ratio)
               + 10.0 * max(0.0, z_drop) + 10.0 * too_short
               + (2.0 if result.safety_stop else 0.0))
    return base + penalty, {"in_cup": result.ball_in_cup, "speed": speed,
                            "acceleration": acceleration, "ratio": ratio,
                            "entry_speed": entry_speed,
                            "distance": None if result.crossing is None else
                            result.crossing.distance, "penalty": penalty}


class Evaluator:
    """Performs demonstrations, nominal or perturbed, and counts them, under a simulation profile."""

    def __init__(self, ball_noise: float, profile: str = DEFAULT_PROFILE, free_space: bool = False,
                 max_speed_ratio: float = MAX_SPEED_RATIO, max_position_ratio: float = MAX_POSITION_RATIO):
        self.max_speed_ratio, self.max_position_ratio = max_speed_ratio, max_position_ratio
        layer = load_profile(profile, SCHEMAS)
        space = free_space_layer(profile, SCHEMAS) if free_space else {}
        self.width = 4 if free_space else 3
        fri_sim = node_values("fri_sim", layer.get("fri_sim"), space.get("fri_sim"),
                              {"camera_enabled": False, "side_camera": False})
        self.hand_values = node_values("teacher", layer.get("teacher"), {"seed": 0})
        self.nominal_sim = BallInCupSim(sim_config(fri_sim))
        self.noisy_sim = BallInCupSim(sim_config({**fri_sim, "ball_position_noise": ball_noise})) \
            if ball_noise > 0 else self.nominal_sim
        self.count = 0

    def run(self, params, *, hand=None, sim=None, sim_seed=0, settle_time=SEARCH_SETTLE_TIME):
        sim = sim or self.nominal_sim
        sim.reset(seed=sim_seed)
        self.count += 1
        result = demonstrate(sim, to_path(params, width=self.width), hand or hand_model(self.hand_values),
                             settle_time=settle_time)
        return result, *cost(result, params, sim, self.width, self.max_speed_ratio, self.max_position_ratio)

    def perturbed(self, params, eps, trial_seed, hand_kwargs=None, settle_time=SEARCH_SETTLE_TIME):
        """One trial: scaled stroke parameters, tremor seed and ball offset from ``trial_seed``;
        ``hand_kwargs`` are teacher parameter values that replace the profile's."""
        rng = np.random.default_rng(trial_seed)
        noisy = np.asarray(params) * (1.0 + eps * rng.standard_normal(len(params)))
        hand = hand_model({**self.hand_values, **(hand_kwargs or {}), "seed": int(rng.integers(2 ** 31))})
        return self.run(noisy, hand=hand, sim=self.noisy_sim, sim_seed=int(rng.integers(2 ** 31)),
                        settle_time=settle_time)


def to_params(z, centre=START_STROKES):
    """Stroke parameters from the search's scaled coordinates around ``centre`` (0.1 s, 0.1 m units)."""
    return np.ravel(centre) + 0.1 * np.asarray(z)


def search(evaluator, objective, x0, sigma, budget, popsize, seed, label, noisy=False, centre=START_STROKES):
    """CMA-ES over the scaled parameters; ``objective(params, generation) -> cost``.

    Returns the best candidate, or with ``noisy`` the distribution mean: the best of many noisy
    means is a lucky draw (the first robust search picked one with 8/8 successes that then
    succeeded in 65 % of fresh trials).
    """
    es = cma.CMAEvolutionStrategy(list(x0), sigma, {"seed": seed, "popsize": popsize,
                                                     "maxfevals": budget, "verbose": -9})
    wall, generation = time.perf_counter(), 0
    while not es.stop():
        candidates = es.ask()
        values = [objective(to_params(z, centre), generation) for z in candidates]
        es.tell(candidates, values)
        generation += 1
        if generation % 5 == 0 or es.stop():
            print(f"  [{label}] gen {generation:3d}  evals {es.countevals:5d}  "
                  f"best {es.result.fbest:+.4f}"
                  f"  gen median {np.median(values):+.4f}  sigma {es.sigma:.3f}  "
                  f"rollouts {evaluator.count}  {time.perf_counter() - wall:6.0f} s", flush=True)
    if noisy:
        return np.asarray(es.result.xfavorite), float(np.median(values))
    return np.asarray(es.result.xbest), float(es.result.fbest)


def success_rate(evaluator, params, eps, trials, seed, hand_kwargs=None):
    outcomes = [evaluator.perturbed(params, eps, seed + k, hand_kwargs, settle_time=1.0)[2]
                for k in range(trials)]
    return float(np.mean([o["in_cup"] for o in outcomes])), outcomes


def robust_stage(evaluator, args, z1, centre):
    """Stage 2 from the stage 1 optimum ``z1``: the distribution mean and the last median cost."""
    print(f"stage 2: mean cost over {args.trials} perturbed trials (eps {args.eps:.1%}, tremor "
          f"seeds, ball noise {args.ball_noise * 1e3:.1f} mm), budget {args.robust_evals}")

    def robust(x, generation):
        base = 10 ** 6 + 1000 * generation  # the same trials for every candidate of a generation
        return float(np.mean([evaluator.perturbed(x, args.eps, base + k)[1]
                              for k in range(args.trials)]))

    budget = max(args.popsize, args.robust_evals // args.trials)
    z2, f2 = search(evaluator, robust, z1, args.robust_sigma, budget, args.popsize,
                    args.seed + 1, "robust", noisy=True, centre=centre)
    print(f"stage 2 last generation's median mean cost {f2:+.4f}")
    return z2, f2


def main(argv=None) -> int:
    p = ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seed", type=non_negative_int, default=1)
    p.add_argument("--popsize", type=positive_int, default=12)
    p.add_argument("--nominal-evals", type=positive_int, default=600, help="stage 1 budget (rollouts)")
    p.add_argument("--robust-evals", type=non_negative_int, default=4800,
                   help="stage 2 budget (rollouts, = candidates x trials); 0 = no stage 2: the stage 1 "
                        "optimum is the result")
    p.add_argument("--trials", type=positive_int, default=8, help="perturbed trials per candidate")
    p.add_argument("--eps", type=non_negative_float, default=0.015, help="stage 2 relative parameter noise")
    p.add_argument("--ball-noise", type=non_negative_float, default=0.001, help="ball offset std, m")
    p.add_argument("--robust-sigma", type=positive_float, default=0.15, help="stage 2 initial step")
    p.add_argument("--start", type=existing_path,
                   help="continue stage 2 from this saved path (stage 1 is skipped)")
    p.add_argument("--test-trials", type=non_negative_int, default=40)
    p.add_argument("--profile", default=DEFAULT_PROFILE, choices=profile_names(),
                   help="simulation profile whose arm, scene and hand perform the candidates")
    p.add_argument("--max-joint-speed", type=positive_float, default=MAX_SPEED_RATIO,
                   help="the joint speed (fraction of rated) above which a demonstration is penalised")
    p.add_argument("--max-joint-position", type=positive_float, default=MAX_POSITION_RATIO,
                   help="the joint angle (fraction of its software limit) above which a demonstration is "
                        "penalised (1: none before the KRC's stop)")
    p.add_argument("--free-space", action="store_true",
                   help="strokes in x, y and z through the free-space teaching mode, starting from the "
                        "profile's y-z path (issue 19)")
    p.add_argument("--out", type=Path,
                   help="default: src/bic_ros/config/teacher/reference_path.yaml (ideal), "
                        "reference_path_PROFILE.yaml (another profile), reference_path_free_space*.yaml")
    args = p.parse_args(argv)
    args.out = args.out or TEACHER_PATHS_DIR / teacher_path_file(args.profile, args.free_space)
    try:  # read before the search starts: a malformed start path is one line
        start = None if args.start is None else TeacherPath.load(args.start)
    except ValueError as err:
        p.error(" ".join(str(err).split()))
    wall = time.perf_counter()
    evaluator = Evaluator(args.ball_noise, args.profile, args.free_space, args.max_joint_speed,
                          args.max_joint_position)
    width = evaluator.width
    centre = START_STROKES
    if args.free_space:  # around the profile's y-z path, x still
        plane = TeacherPath.load(TEACHER_PATHS_DIR / teacher_path_file(args.profile, False))
        plane = np.asarray(plane.strokes)
        centre = np.insert(plane, 1, 0.0, axis=1)

    started_from = None
    if start is None:
        print(f"stage 1: nominal cost, CMA-ES popsize {args.popsize}, budget {args.nominal_evals}")
        z1, f1 = search(evaluator, lambda x, g: evaluator.run(x)[1], np.zeros(centre.size), 0.5,
                        args.nominal_evals, args.popsize, args.seed, "nominal", centre=centre)
    else:
        started_from = start.meta
        z1 = (np.ravel(start.strokes) - np.ravel(centre)) / 0.1
        f1 = evaluator.run(to_params(z1, centre))[1]
        print(f"stage 1 skipped: starting from {args.start}")
    print(f"stage 1 cost {f1:+.4f}: {np.round(to_params(z1, centre).reshape(-1, width), 3).tolist()}")

    z2, f2 = robust_stage(evaluator, args, z1, centre) if args.robust_evals > 0 else (z1, None)
    params = to_params(z2, centre)
    print(f"search: {evaluator.count} rollouts, {time.perf_counter() - wall:.0f} s")

    nominal, nominal_cost, figures = evaluator.run(params, settle_time=1.0)
    print(f"nominal: in cup {nominal.ball_in_cup}, cost {nominal_cost:+.4f}, d "
          f"{figures['distance']}, peak cup speed {figures['speed']:.2f} m/s, acceleration "
          f"{figures['acceleration']:.1f} m/s^2, "
          f"ball entry speed {figures['entry_speed']:.2f} m/s, "
          f"joint speed ratio {figures['ratio']:.3f} "
          f"(A{int(nominal.peak_joint_speed_ratio.argmax()) + 1})")
    test_seed = 7 * 10 ** 6  # never used by the search
    table = {}
    for eps in (0.0, 0.01, 0.02, 0.03, 0.05):
        rate, _ = success_rate(evaluator, params, eps, args.test_trials, test_seed)
        table[f"eps {eps:.0%}"] = rate
        print(f"  success under eps {eps:.0%} (+ tremor seeds, ball noise): {rate:.0%}", flush=True)
    hand = evaluator.hand_values
    for name, kwargs in (("hand K x 0.75", {"hand_stiffness": 0.75 * hand["hand_stiffness"]}),
                         ("hand K x 1.25", {"hand_stiffness": 1.25 * hand["hand_stiffness"]}),
                         ("feedback delay + 50 ms", {"feedback_delay": hand["feedback_delay"] + 0.05})):
        rate, _ = success_rate(evaluator, params, 0.0, args.test_trials // 2, test_seed, kwargs)
        table[name] = rate
        print(f"  success with {name} (tremor seeds, ball noise): {rate:.0%}", flush=True)
    total_wall = time.perf_counter() - wall
    meta = {
        "found_by": "scripts/find_teacher_path.py " + " ".join(argv if argv is not None
                                                                else sys.argv[1:]),
        "seed": args.seed,
        "method": "CMA-ES through demonstrate(): stage 1 nominal" + (
            f", stage 2 mean cost over {args.trials} perturbed trials (eps {args.eps}, "
            f"ball noise {args.ball_noise} m)" if args.robust_evals > 0 else " only (no stage 2)"),
        "profile": args.profile,
        "free_space": args.free_space,
        "hand": f"the {args.profile} profile's teacher parameters",
        "rollouts": evaluator.count,
        "wall_time_s": round(total_wall, 1),
        "search_cost": {"nominal_stage_1": round(float(f1), 4),
                        "robust_last_generation_median": None if f2 is None else round(float(f2), 4)},
        "nominal": {"ball_in_cup": bool(nominal.ball_in_cup),
                    "rim_distance_m": None if figures["distance"] is None
                    else round(float(figures["distance"]), 4),
                    "peak_cup_speed_mps": round(figures["speed"], 3),
                    "peak_cup_acceleration_mps2": round(figures["acceleration"], 2),
                    "ball_entry_speed_mps": round(float(figures["entry_speed"]), 3),
                    "peak_joint_speed_ratio": [round(float(r), 3)
                                               for r in nominal.peak_joint_speed_ratio]},
        "success_rate": {k: round(v, 3) for k, v in table.items()},
        "success_test": f"{args.test_trials} trials per eps ({args.test_trials // 2} per hand "
                        "variation): stroke parameters x (1 + eps N(0,1)), fresh tremor seed, "
                        f"ball offset std {args.ball_noise} m",
    }
    if started_from is not None:
        meta["started_from"] = started_from
    path = to_path(np.round(params, 5), meta, width)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    path.save(args.out)
    print(f"wrote {args.out}; {evaluator.count} rollouts in {total_wall:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
