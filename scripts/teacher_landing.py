#!/usr/bin/env python3
"""How often the simulated teacher's own demonstration lands the ball, one seed after another.

    python scripts/teacher_landing.py --profile realistic --seeds 20 --out DIR [--path-file FILE] \
        [--free-space]

Writes ``NAME.csv`` and ``NAME.md`` into ``--out`` (NAME: ``landing_PROFILE``, or ``--name``):
per seed whether the ball landed, the miss at the rim crossing, the peak joint speed, the largest
following error and any safety stop (:mod:`bic_ros.experiments.teacher_landing`). ``--path-file``
replaces the profile's reference path (relative: from ``bic_ros/config/teacher/``); ``--free-space``
demonstrates in free space (the teaching mode compliant in x too, the profile's 3-D path).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bic_ros.cli import ArgumentParser, positive_int
from bic_ros import exit_codes
from bic_ros.experiments.teacher_landing import teacher_landings, write_landings
from bic_ros.params import ParameterError
from bic_ros.params.profiles import profile_names


def main(argv=None) -> int:
    p = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--profile", choices=profile_names(), default="realistic")
    p.add_argument("--seeds", type=positive_int, default=20, help="seeds 0..N-1")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--path-file", help="reference path instead of the profile's teacher.path_file")
    p.add_argument("--free-space", action="store_true", help="demonstrate in free space (issue 19)")
    p.add_argument("--name", help="output file name without extension; default landing_PROFILE")
    args = p.parse_args(argv)
    if args.seeds < 1:
        p.error("--seeds must be >= 1")
    try:
        rows = teacher_landings(args.profile, range(args.seeds), args.path_file, args.free_space)
    except (ParameterError, ValueError, OSError) as err:
        print(f"teacher_landing: {err}", file=sys.stderr)
        return exit_codes.BAD_INPUT
    for path in write_landings(rows, args.out, args.name or f"landing_{args.profile}").values():
        print(path)
    print(f"landed: {sum(r.landed for r in rows)} of {len(rows)}")
    return exit_codes.OK


if __name__ == "__main__":
    sys.exit(main())
