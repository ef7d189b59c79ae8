#!/usr/bin/env python3
"""Write the experiment report (thesis chapter 6) from results directories, or one trial's report.

    python scripts/report.py runs/experiments/table2_case_a runs/experiments/table2_case_b \
        runs/experiments/ablation_* [--out DIR] [--replays 20] [--ball-noise 0.005]
    python scripts/report.py ~/.bic_ros/runs/<run>      # one trial: REPORT.md and its two plots

One run directory (bringup's, or an experiment's ``trial_<seed>/``) gives ``<run>/report/REPORT.md``
with the trial's outcome, ``learning_curve.png`` and ``paths.png``.

Writes ``REPORT.md``, ``figures/*.png`` and ``safety_rollouts.csv`` into ``--out`` (default
``<parent of the first results directory>/report``): Table 2 beside the thesis', Table 3 (needs
results with ``case: A`` and ``case: B``), Figures 28–36, the safety table and one line per
ablation (results whose configuration names a ``baseline``). Figure 33 is computed here by
replaying the learned DMP through the simulator. Results of the in-process executor are labelled
"(in process)", so both executors' Table 2 rows can stand side by side; Table 3 and the figures
use the first results directory given of each case.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bic_ros.cli import ArgumentParser, non_negative_float, positive_int
from bic_ros.experiments.report import is_run_dir, write_report, write_run_report
from bic_ros.experiments.results import ResultsError


def main(argv=None) -> int:
    p = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("results", nargs="+", type=Path,
                   help="results directories of scripts/run_experiment.py, or one run directory")
    p.add_argument("--out", type=Path, help="report directory (default <parent of the first>/report)")
    p.add_argument("--replays", type=positive_int, default=20,
                   help="replays of the learned DMP for Figure 33")
    p.add_argument("--ball-noise", type=non_negative_float, default=0.005,
                   help="std of the ball's horizontal start offset between replays, m (default 0.005)")
    args = p.parse_args(argv)
    try:
        if len(args.results) == 1 and is_run_dir(args.results[0]):
            print(write_run_report(args.results[0], args.out))
            return 0
        report = write_report(args.results, args.out, n_replays=args.replays,
                              ball_position_noise=args.ball_noise)
    except (ResultsError, ValueError, OSError) as err:
        print(f"report: {err}", file=sys.stderr)
        return 2
    print(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
