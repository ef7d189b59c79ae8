#!/usr/bin/env python3
"""Rollouts per minute of the whole learning graph, with vision and headless (prints figures).

    python scripts/bench_learning.py [--demo BAG] [--rollouts 6] [--executor graph|inprocess]
                                     [--set logic.initial_rollouts=0 ...]

Runs one trial per mode through ``scripts/run_experiment.py`` (each a fresh bringup graph, or the
in-process worker with ``--executor inprocess``):

* ``vision``: fri_sim renders the Kinect (camera on), the vision node measures the reward;
* ``ground_truth``: camera off, no vision node; reward and success from the simulator.

and prints, per mode, the mean wall time of a rollout as the logic node measured it (move to start,
reset, execute, evaluate), the rollouts per minute that gives, and the rate including the graph's
start-up, and the CPU seconds per rollout of each process of the trial (``/proc`` snapshots at the
first and the last rollout record of the journal, so the start-up is left out; see
:mod:`bic_ros.process_cpu`). Default demonstration: the shipped ``data/demos/teacher_demo``.
The trials run one after the other, never together.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from bic_ros.cli import ArgumentParser, existing_path, non_negative_int, positive_int
from bic_ros.experiments.results import Experiment
from bic_ros.learning.journal import ROLLOUTS_FILE
from bic_ros.params.launch import parse_set
from bic_ros.params.nodes import SCHEMAS
from bic_ros.params.schema import ParameterError
from bic_ros.process_cpu import cpu_by_node, per_unit

REPO = Path(__file__).resolve().parents[1]
DEFAULT_DEMO = REPO / "data" / "demos" / "teacher_demo"


POLL_S = 0.1


def rollouts_recorded(out: Path) -> int:
    """Rollout records in the journals under ``out`` so far (a line is written whole, then fsync'ed)."""
    return sum(line.count('"type": "rollout"') for path in out.glob(f"**/{ROLLOUTS_FILE}")
               for line in path.read_text().splitlines())


def run_with_cpu(cmd: list[str], out: Path) -> tuple[int, dict[str, float], int]:
    """Run ``cmd``; return its exit code, CPU s per rollout by process and the rollouts measured over."""
    proc = subprocess.Popen(cmd, cwd=REPO)
    first = last = None
    at_first = at_last = 0
    while proc.poll() is None:
        count = rollouts_recorded(out)
        if count and first is None:
            first, at_first = cpu_by_node(proc.pid), count
        if first is not None and count > at_last:
            last, at_last = cpu_by_node(proc.pid), count
        time.sleep(POLL_S)
    cpu = per_unit(first, last, at_last - at_first) if first is not None and at_last > at_first else {}
    return proc.returncode, cpu, at_last - at_first


def bench(mode: str, demo: str, rollouts: int, overrides: dict, work: Path, executor: str,
          domain_base: list[str], kept: bool = False) -> dict:
    config = {"name": f"bench_{mode}", "trials": 1, "first_seed": 1, "rollouts": rollouts, "reward": mode,
              "demo": demo, "set": dict(overrides), "executor": executor}
    if mode == "ground_truth":
        config["set"]["logic.success_judge"] = "ground_truth"
    path = work / f"{mode}.yaml"
    path.write_text(yaml.safe_dump(config))
    started = time.monotonic()
    code, cpu, measured = run_with_cpu([sys.executable, str(REPO / "scripts" / "run_experiment.py"),
                                        "--config", str(path), "--out", str(work / mode), "--jobs", "1",
                                        "--retries", "0", *domain_base], work / mode)
    wall = time.monotonic() - started
    if code != 0:
        where = f"see {work / mode}" if kept else "run again with --keep DIR to keep its logs"
        raise SystemExit(f"bench_learning: the {mode} trial failed (exit code {code}); {where}")
    trial = Experiment.load(work / mode).trials[0]
    times = np.array([r["wall_time"] for r in trial.rollouts])
    sim = np.array([r["sim_time"] for r in trial.rollouts])
    return {"mode": mode, "rollouts": len(times), "rollout_s": float(times.mean()),
            "rollout_s_max": float(times.max()), "sim_s": float(sim.mean()),
            "per_minute": 60.0 / float(times.mean()), "wall_s": wall,
            "per_minute_with_startup": 60.0 * len(times) / wall,
            "discarded": sum(r["discarded"] for r in trial.rollouts), "executor": executor,
            "cpu_per_rollout": cpu, "cpu_rollouts": measured}


def main(argv=None) -> int:
    p = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--demo", type=existing_path, help="demonstration bag (default data/demos/teacher_demo)")
    p.add_argument("--rollouts", type=positive_int, default=6, help="rollouts per mode (default 6)")
    p.add_argument("--modes", nargs="+", default=["vision", "ground_truth"],
                   choices=["vision", "ground_truth"])
    p.add_argument("--executor", choices=["graph", "inprocess"], default="graph",
                   help="graph (a bringup node graph, default) or inprocess (no DDS)")
    p.add_argument("--domain-base", type=non_negative_int,
                   help="passed on to run_experiment.py (graph trials)")
    p.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE")
    p.add_argument("--keep", type=Path, help="keep the run directories here instead of a temporary directory")
    args = p.parse_args(argv)
    demo = str(args.demo or DEFAULT_DEMO)
    domain = [] if args.domain_base is None else ["--domain-base", str(args.domain_base)]
    try:  # checked against the node schemas before anything runs: one line for a bad --set
        overrides = {f"{node}.{name}": value for node, values in parse_set(args.set, SCHEMAS).items()
                     for name, value in values.items()}
    except ParameterError as err:
        p.exit(2, f"bench_learning: {err}\n")
    with tempfile.TemporaryDirectory(prefix="bench_learning_") as tmp:
        work = args.keep or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        results = [bench(mode, demo, args.rollouts, overrides, work, args.executor, domain,
                         kept=args.keep is not None) for mode in args.modes]
    print(f"\ndemonstration: {demo}; {args.rollouts} rollouts per mode, one trial at a time, "
          f"executor {args.executor}")
    print(f"{'mode':<14}{'rollouts':>9}{'s/rollout':>11}{'max s':>8}{'sim s':>8}{'per min':>9}"
          f"{'per min incl. start-up':>24}{'discarded':>11}")
    for r in results:
        print(f"{r['mode']:<14}{r['rollouts']:>9}{r['rollout_s']:>11.2f}{r['rollout_s_max']:>8.2f}{r['sim_s']:>8.2f}"
              f"{r['per_minute']:>9.1f}{r['per_minute_with_startup']:>24.1f}{r['discarded']:>11}")
    for r in results:
        print(f"CPU s per rollout, {r['mode']} (over {r['cpu_rollouts']} rollouts, start-up excluded): "
              + ", ".join(f"{name} {cpu:.2f}" for name, cpu in r["cpu_per_rollout"].items() if cpu >= 0.005))
    print(json.dumps(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
