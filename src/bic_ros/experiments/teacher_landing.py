"""How often the simulated teacher's own demonstration lands the ball, in process, under a profile.

Each seed ``s`` performs one demonstration as ``scripts/bringup.py --profile P --seed s
--record-only`` performs its first one: the ``fri_sim`` values of the profile with seed ``s`` (its
scene draws for the first reset: the residual swing and the start-pose offset), the hand of the
profile's ``teacher`` values with tremor seed ``s``, and the profile's reference path
(``teacher.path_file``), through :func:`~bic_ros.kuka_fri_sim.teacher.demonstrate` on
:class:`~bic_ros.kuka_fri_sim.sim.BallInCupSim`. The graph differs only in the order of the
recorder's calls (teaching mode before the ball's reset) and in running the hand in its own node.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from bic_ros.atomic_file import atomic_file
from bic_ros.kuka_fri_sim.sim import BallInCupSim
from bic_ros.kuka_fri_sim.teacher import TeacherPath, TeachingResult, demonstrate
from bic_ros.learning.trial import node_values
from bic_ros.params import SCHEMAS
from bic_ros.params.nodes import hand_model, reference_path_file, sim_config
from bic_ros.params.free_space import with_free_space
from bic_ros.params.profiles import load_profile


@dataclass(frozen=True)
class Landing:
    """One seed's demonstration: did the ball land, and where it crossed the rim height.

    ``crossing_miss`` is ``y_ball - y_rim`` at the first downward crossing of the rim height, m
    (None: the ball never came down through it); ``peak_speed_ratio`` the fastest joint's peak
    speed over its rated speed; ``safety_stop`` the KRC's stop reason, if it stopped the arm.
    """

    seed: int
    landed: bool
    crossing_miss: float | None
    crossing_miss_x: float | None
    peak_speed_ratio: float
    max_following_error: float
    safety_stop: str | None


def profile_teacher(profile: str, seed: int, free_space: bool = False) -> tuple[BallInCupSim, dict]:
    """The simulator and the teacher's parameter values of ``profile`` (in free space: with the
    free-space layer, its teaching mode and 3-D path) for ``seed``."""
    layer = load_profile(profile, SCHEMAS)  # ParameterError names an unknown profile
    if free_space:
        layer = with_free_space(layer, profile, SCHEMAS)
    fri_sim = node_values("fri_sim", layer.get("fri_sim"), {"seed": seed, "camera_enabled": False,
                                                            "side_camera": False})
    return BallInCupSim(sim_config(fri_sim)), node_values("teacher", layer.get("teacher"), {"seed": seed})


def landing(seed: int, result: TeachingResult, axes: tuple[int, ...] = (1, 2)) -> Landing:
    """The row of one demonstration along a path moving ``axes`` (the following error's)."""
    crossing = result.crossing
    return Landing(seed=seed, landed=bool(result.ball_in_cup),
                   crossing_miss=None if crossing is None else float(crossing.distance),
                   crossing_miss_x=None if crossing is None else float(crossing.x_distance),
                   peak_speed_ratio=float(result.peak_joint_speed_ratio.max()),
                   max_following_error=float(np.abs(result.following_error[:, list(axes)]).max()),
                   safety_stop=result.safety_stop)


def teacher_landings(profile: str, seeds: Iterable[int], path_file: str | None = None,
                     free_space: bool = False) -> list[Landing]:
    """One demonstration per seed under ``profile`` (module docstring), in free space with
    ``free_space``; ``path_file`` replaces the profile's ``teacher.path_file``."""
    rows = []
    for seed in seeds:
        sim, teacher = profile_teacher(profile, int(seed), free_space)
        if path_file is not None:
            teacher["path_file"] = path_file
        path = TeacherPath.load(reference_path_file(teacher))
        rows.append(landing(int(seed), demonstrate(sim, path, hand_model(teacher),
                                                   settle_time=teacher["settle_time"]), path.axes))
    return rows


def landing_csv(rows: Iterable[Landing]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=list(Landing.__dataclass_fields__))
    writer.writeheader()
    for row in rows:
        writer.writerow({k: "" if v is None else v for k, v in asdict(row).items()})
    return out.getvalue()


def landing_markdown(rows: list[Landing]) -> str:
    """The table (seed, landed, miss at the crossing in y and x in cm, ...) and the landing rate."""
    lines = ["| seed | landed | miss at the crossing, y (cm) | x (cm) | peak joint speed / rated | "
             "max following error (cm) | safety stop |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        miss = "no crossing | –" if r.crossing_miss is None else \
            f"{100 * r.crossing_miss:+.1f} | {100 * r.crossing_miss_x:+.1f}"
        lines.append(f"| {r.seed} | {'yes' if r.landed else 'no'} | {miss} | {r.peak_speed_ratio:.2f} | "
                     f"{100 * r.max_following_error:.1f} | {r.safety_stop or ''} |")
    landed = sum(r.landed for r in rows)
    lines.append(f"\nLanded: {landed} of {len(rows)}.")
    return "\n".join(lines) + "\n"


def write_landings(rows: list[Landing], out_dir: Path, name: str) -> Mapping[str, Path]:
    """``NAME.csv`` and ``NAME.md`` in ``out_dir``, each written atomically."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"csv": out_dir / f"{name}.csv", "md": out_dir / f"{name}.md"}
    for kind, text in (("csv", landing_csv(rows)), ("md", landing_markdown(rows))):
        with atomic_file(paths[kind]) as f:
            f.write(text)
    return paths
