#!/usr/bin/env python3
"""Replay the learned DMP under each effect of a simulation profile alone and under all of them.

    python scripts/sensitivity.py --profile realistic --replays 20 --out DIR [--demo BAG]

Writes ``sensitivity.csv``, ``sensitivity.md`` and ``sensitivity.png`` into ``--out``: per row
(ideal, each effect alone, the whole profile) the ground-truth miss at the rim crossing (mean,
min, max), the vision's crossing error against it and the fraction of replays vision lost
(:mod:`bic_ros.experiments.sensitivity`). The default demonstration is the shipped teacher bag.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bic_ros.cli import ArgumentParser, positive_int
from bic_ros.demo_bag import DemoBagError, load_demo
from bic_ros.experiments.sensitivity import sensitivity, write_outputs
from bic_ros.params import ParameterError
from bic_ros.params.profiles import profile_names

REPO = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    p = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--profile", choices=profile_names(), default="realistic")
    p.add_argument("--replays", type=positive_int, default=20,
                   help="replays per row (rollouts 0..N-1 of seed 0)")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--demo", type=Path, default=REPO / "data" / "demos" / "teacher_demo",
                   help="demonstration bag (default: the shipped teacher demonstration)")
    args = p.parse_args(argv)
    if args.replays < 1:
        p.error("--replays must be >= 1")
    try:
        demo = load_demo(args.demo)
        rows = sensitivity(demo, args.profile, args.replays,
                           progress=lambda row: print(f"[sensitivity] {row}", flush=True))
    except (DemoBagError, ParameterError) as err:
        print(f"sensitivity: {err}", file=sys.stderr)
        return 2
    header = (f"Sensitivity of the learned DMP's replay ({args.replays} replays, demonstration "
              f"{args.demo.name}) to each effect of the {args.profile} profile")
    for path in write_outputs(rows, args.out, header):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
