#!/usr/bin/env python3
"""The pre-flight twin's share of an in-process trial (prints figures, asserts nothing).

    python scripts/bench_twin.py [--against COMMIT] [--rollouts 20] [--seed 1] [--profile realistic]
                                 [--demo BAG] [--set power.anneal_beta=false ...]

Runs one trial in process with the ground-truth reward (camera off: what remains is the plant and
the twin), times every run of the pre-flight twin (``ArmTwin.predict``) and prints the twin runs,
how many of them ended in a KRC stop, the wall seconds in the twin (those runs and the others)
and in the whole trial. The default is the trial where the twin costs most: the realistic profile
without β annealing, whose large samples the check scales back again and again.

With ``--against COMMIT`` the same trial runs first on that commit's code (a child process importing
its ``bic_ros``, same interpreter and dependencies), then on this checkout's, and the two journals
are compared without their wall-clock fields: a speed change must leave them equal.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DEFAULT_DEMO = REPO / "data" / "demos" / "teacher_demo_realistic"


def timed_trial(run_dir: Path | str, demo: Path | str, overrides: dict, seed: int, rollouts: int,
                profile: str) -> dict:
    """One ground-truth trial in process, with every twin run timed."""
    from bic_ros.learning import preflight
    from bic_ros.learning.trial import run_inprocess_trial

    runs: list[tuple[bool, float]] = []
    predict = preflight.ArmTwin.predict

    def timed_predict(twin, positions, quaternions):
        started = time.perf_counter()
        peaks = predict(twin, positions, quaternions)
        runs.append((peaks.stop is not None, time.perf_counter() - started))
        return peaks

    preflight.ArmTwin.predict = timed_predict
    started = time.perf_counter()
    run_inprocess_trial(Path(run_dir), Path(demo), overrides, seed=seed, reward="ground_truth",
                        max_rollouts=rollouts, profile=profile)
    return {"trial_s": time.perf_counter() - started, "twin_runs": len(runs),
            "stopped_runs": sum(stopped for stopped, _ in runs),
            "stopped_s": sum(t for stopped, t in runs if stopped),
            "other_s": sum(t for stopped, t in runs if not stopped)}


def report(label: str, r: dict) -> None:
    twin = r["stopped_s"] + r["other_s"]
    print(f"{label}: {r['twin_runs']} twin runs ({r['stopped_runs']} ended in a KRC stop); twin {twin:.1f} s "
          f"(the stopped runs {r['stopped_s']:.1f} s, the others {r['other_s']:.1f} s) of the trial's "
          f"{r['trial_s']:.1f} s ({twin / r['trial_s']:.0%})", flush=True)


def journal(run_dir: Path) -> list[dict]:
    from bic_ros.learning.journal import read_records, without_wall_clock

    return [without_wall_clock(r) for r in read_records(run_dir / "rollouts.jsonl")]


def main(argv=None) -> int:
    # bic_ros imported here: the --against child imports this module with another commit's bic_ros
    import argparse

    from bic_ros.cli import ArgumentParser, existing_path, non_negative_int, positive_int
    from bic_ros.params.launch import parse_set
    from bic_ros.params.nodes import SCHEMAS
    from bic_ros.params.profiles import profile_names
    from bic_ros.params.schema import ParameterError

    p = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--against", metavar="COMMIT", help="also run the trial on this commit's code, first")
    p.add_argument("--rollouts", type=positive_int, default=20)
    p.add_argument("--seed", type=non_negative_int, default=1)
    p.add_argument("--profile", default="realistic", choices=profile_names())
    p.add_argument("--demo", type=existing_path, default=DEFAULT_DEMO)
    p.add_argument("--set", action="append", default=None, metavar="NODE.PARAM=VALUE",
                   help="overrides (default: power.anneal_beta=false)")
    args = p.parse_args(argv)
    try:
        overrides = parse_set(args.set if args.set is not None else ["power.anneal_beta=false"], SCHEMAS)
    except ParameterError as err:
        p.exit(2, f"bench_twin: {err}\n")
    if args.against:
        from bic_ros.code_at_commit import resolve

        try:
            commit = resolve(args.against)
        except ValueError as err:
            p.exit(2, f"bench_twin: {err}\n")
    trial = (args.demo.resolve(), overrides, args.seed, args.rollouts, args.profile)
    print(f"trial: seed {args.seed}, {args.rollouts} rollouts, profile {args.profile}, ground-truth reward, "
          f"in process, {overrides}, demonstration {args.demo}", flush=True)
    with tempfile.TemporaryDirectory(prefix="bench_twin_") as tmp:
        before_dir, after_dir = Path(tmp) / "before", Path(tmp) / "after"
        if args.against:
            from bic_ros.code_at_commit import environment, exported_commit

            with exported_commit(commit) as tree:
                child = (f"import json, sys; sys.path.insert(0, {str(Path(__file__).resolve().parent)!r}); "
                         "import bench_twin as b; print(json.dumps(b.timed_trial(*json.loads(sys.argv[1]))))")
                arguments = json.dumps([str(before_dir), str(trial[0]), *trial[1:]])
                done = subprocess.run([sys.executable, "-c", child, arguments], cwd=tree,
                                      env=environment(tree), check=True, capture_output=True, text=True)
            report(f"commit {commit[:12]} (before)", json.loads(done.stdout.splitlines()[-1]))
        report("this checkout", timed_trial(after_dir, *trial))
        if args.against:
            same = journal(before_dir) == journal(after_dir)
            print(f"journals without wall-clock fields: {'equal' if same else 'DIFFERENT'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
