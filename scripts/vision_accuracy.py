#!/usr/bin/env python3
"""Print a Markdown table of vision against the ground truth over all executed rollouts of trials.

    python scripts/vision_accuracy.py runs/experiments/kinect_realistic_kalman [more results or run dirs]

One row per argument: a results directory of scripts/run_experiment.py (its ``trial_*/``) or one
trial's run directory. Columns: see bic_ros.experiments.vision_accuracy. With ``--per-trial``, one
row per trial instead, with how it ended and its catches (``trial_row``).

    python scripts/vision_accuracy.py runs/realistic/table2_case_a_realistic --per-trial
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bic_ros.cli import ArgumentParser
from bic_ros.exit_codes import BAD_INPUT
from bic_ros.experiments.vision_accuracy import MARKDOWN_HEADER, TRIAL_HEADER, trial_row, vision_accuracy
from bic_ros.learning.journal import JournalError, read_records


def journals(path: Path) -> list[Path]:
    found = sorted(path.glob("trial_*/rollouts.jsonl")) or sorted(path.glob("rollouts.jsonl"))
    if not found:
        raise ValueError(f"{path}: no rollouts.jsonl in it or in its trial_*/")
    return found


def seed_of(run: Path) -> int | str:
    tail = run.name.rsplit("_", 1)[-1]
    return int(tail) if tail.isdigit() else run.name


def per_trial(journal: Path) -> str:
    summary = journal.parent / "summary.json"
    return trial_row(seed_of(journal.parent), read_records(journal),
                     json.loads(summary.read_text()) if summary.exists() else None)


def main(argv=None) -> int:
    p = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("results", nargs="+", type=Path, help="results directories or run directories")
    p.add_argument("--compared", action="store_true",
                   help="also a row of the second detector (the experiment's compare_vision), same rollouts")
    p.add_argument("--per-trial", action="store_true",
                   help="one row per trial: how it ended, its vision and its catches")
    args = p.parse_args(argv)
    rows = []
    try:
        for path in args.results:
            files = journals(path)
            if args.per_trial:
                rows += [per_trial(f) for f in sorted(files, key=lambda f: seed_of(f.parent))]
                continue
            records = [r for f in files for r in read_records(f)]
            rows.append(vision_accuracy(records).markdown_row(f"{path.name} ({len(files)})"))
            if args.compared:
                rows.append(vision_accuracy(records, compared=True).markdown_row(
                    f"{path.name} ({len(files)}), compare_vision"))
    except (ValueError, JournalError) as err:
        print(f"vision_accuracy: {err}", file=sys.stderr)
        return BAD_INPUT
    print(TRIAL_HEADER if args.per_trial else MARKDOWN_HEADER)
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
