#!/usr/bin/env python3
"""Run an experiment: N independent learning trials of one configuration (thesis 6.3).

    python scripts/run_experiment.py --config config/experiments/table2_case_a.yaml
    python scripts/run_experiment.py --config ... --out runs/experiments/a --trials 2 --jobs 2
    python scripts/run_experiment.py --config ... --rollouts 5          # a shorter try-out
    python scripts/run_experiment.py --config a.yaml --config b.yaml    # one pool of trials for both
    python scripts/run_experiment.py --config ... --executor inprocess  # no DDS: one process per trial
    python scripts/run_experiment.py --config ... --backend ray --address HEAD:6379  # trials on a Ray cluster

Each trial is its own process, up to ``--jobs`` at once: a fresh node graph (``--executor graph``,
the default: ``scripts/bringup.py`` with its own ``ROS_DOMAIN_ID``) or the same session in one
process (``--executor inprocess``: simulator, Kinect render and detector without DDS). Both write
``<out>/experiment.json`` and one run directory ``trial_<seed>/`` per trial (``trial.json``,
``rollouts.jsonl``, ``summary.json``, ``trial.log``), which ``scripts/report.py`` reads. Running
the same command again resumes: finished trials are skipped, unfinished ones continued.
``--backend ray`` runs each trial as a Ray task on a cluster (``ray start --head`` on one host,
``ray start --address`` on the others) with the results directory on a filesystem every host
shares; without ``--address``, on a Ray instance of this host. The library is
``bic_ros.experiments.runner`` and ``bic_ros.experiments.ray_backend`` (their docstrings have the
details).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from bic_ros.cli import ArgumentParser, non_negative_int, positive_float, positive_int
from bic_ros.experiments.config import EXECUTORS
from bic_ros.experiments.runner import BACKENDS, run_experiments


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", type=Path, required=True, action="append",
                   help="config/experiments/<name>.yaml; repeat it to run several experiments from one queue")
    p.add_argument("--out", type=Path,
                   help="results directory (default runs/experiments/<name>); with several --config, the "
                        "directory that holds theirs (<out>/<name>)")
    p.add_argument("--trials", type=positive_int, help="run only the first N trials of the configuration")
    p.add_argument("--rollouts", type=positive_int,
                   help="override the rollout limit (recorded in experiment.json)")
    p.add_argument("--executor", choices=EXECUTORS,
                   help="graph (a node graph per trial) or inprocess (no DDS); default: the configuration's "
                        "executor key, else graph")
    p.add_argument("--backend", choices=BACKENDS, default="local",
                   help="local (processes of this host, the default) or ray (a Ray task per trial)")
    p.add_argument("--address",
                   help="--backend ray: the cluster to join (HOST:PORT of `ray start --head`, or auto); "
                        "default: a Ray instance of this host with --jobs CPUs")
    cores = os.cpu_count() or 1
    p.add_argument("--jobs", type=positive_int,
                   help=f"trials at once (local: default 2, at most {cores}; ray: default one per CPU of "
                        "the cluster)")
    p.add_argument("--domain-base", type=non_negative_int, default=None,
                   help="first ROS_DOMAIN_ID - 1 of the graph trials' slots (default: from the process id)")
    p.add_argument("--retries", type=non_negative_int, default=1,
                   help="resume a trial that stopped without a summary this often")
    p.add_argument("--interval", type=positive_float, default=30.0,
                   help="s between progress lines when stderr is not a tty")
    args = p.parse_args(argv)
    if args.address is not None and args.backend != "ray":
        p.error("--address needs --backend ray")
    if args.backend == "local":
        args.jobs = min(2, cores) if args.jobs is None else args.jobs
        if not 1 <= args.jobs <= cores:
            p.error(f"--jobs must be 1..{cores} (the number of cores)")
    elif args.jobs is not None and args.jobs < 1:
        p.error("--jobs must be >= 1")
    if args.retries < 0:
        p.error("--retries must be >= 0")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    return run_experiments(args.config, out=args.out, trials=args.trials, rollouts=args.rollouts,
                           executor=args.executor, jobs=args.jobs, domain_base=args.domain_base,
                           retries=args.retries, interval=args.interval, backend=args.backend,
                           address=args.address)


if __name__ == "__main__":
    sys.exit(main())
