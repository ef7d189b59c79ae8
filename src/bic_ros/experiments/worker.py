"""One experiment trial with the in-process executor, in a process of its own (no ROS, no DDS).

    python -m bic_ros.experiments.worker --run-dir DIR --demo BAG --seed 3 --reward ground_truth \
        --rollouts 150 [--profile realistic] [--set logic.initial_rollouts=11 ...] [--resume]

The experiment runner (:mod:`bic_ros.experiments.runner`, ``--executor inprocess``) starts one
per trial, as it starts ``scripts/bringup.py`` for a graph trial, so a crash loses one trial. The
options are bringup's; the trial is :func:`bic_ros.learning.trial.run_inprocess_trial`, so the
run directory gets the same ``trial.json``, ``rollouts.jsonl``, ``power_state.npz`` and
``summary.json`` as through the graph. After every rollout the worker also writes
``cpu_time.json`` (:data:`CPU_TIME_FILE`): the CPU seconds this process spent in the Kinect
render and the vision detector, and the rollouts it performed (the runner books them in
``experiment.json``; a later attempt at the trial overwrites the file).

Exit codes (:mod:`bic_ros.exit_codes`): 0 the trial ended; 1 it stopped on an error after it
started (a traceback follows the one line); 2 bad input before a rollout (a ``--set``, the bag,
a journal that cannot be resumed); 130/143 stopped by SIGINT/SIGTERM (the journal keeps every
recorded rollout: resume it).
"""

from __future__ import annotations

import argparse
import signal
import sys
import traceback
from pathlib import Path

from bic_ros import exit_codes
from bic_ros.learning.journal import write_json_atomic
from bic_ros.learning.session import LearningSession, describe
from bic_ros.learning.trial import run_inprocess_trial
from bic_ros.params import SCHEMAS, ParameterError, parse_set
from bic_ros.params.profiles import DEFAULT_PROFILE, profile_names
from bic_ros.process_graph import die_with_parent

CPU_TIME_FILE = "cpu_time.json"


class Stopped(Exception):
    """SIGINT or SIGTERM arrived: the trial stops where it is (its journal is consistent)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _on_signal(signum, _frame):
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # one signal stops it; a second must not cut the stop short
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise Stopped(signum)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The worker's options (bringup's names for the same settings)."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run-dir", type=Path, required=True, help="the trial's run directory")
    p.add_argument("--demo", type=Path, required=True, help="demonstration bag")
    p.add_argument("--seed", type=int, required=True, help="seed of the trial")
    p.add_argument("--reward", choices=("vision", "ground_truth"), required=True)
    p.add_argument("--rollouts", type=int, required=True, help="rollout limit")
    p.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                   help="override one node parameter (checked against the node schemas)")
    p.add_argument("--compare-vision", action="append", default=[], metavar="vision.PARAM=VALUE",
                   help="a second detector with these vision parameters measures the same frames; "
                        "its outcome is recorded beside the first (never used for the reward)")
    p.add_argument("--profile", choices=profile_names(), default=DEFAULT_PROFILE,
                   help="simulation profile (bringup's --profile)")
    p.add_argument("--free-space", action="store_true", help="learn in free space (bringup's --free-space)")
    p.add_argument("--resume", action="store_true", help="continue the trial in --run-dir")
    return p.parse_args(argv)


class CpuBook:
    """Writes the executor's CPU time and the rollouts performed to ``cpu_time.json`` after each rollout."""

    def __init__(self, run_dir: Path) -> None:
        self.path = run_dir / CPU_TIME_FILE
        self.rollouts = 0

    def __call__(self, record: dict, _in_best: bool | None, session: LearningSession) -> None:
        self.rollouts += 1
        print(f"[inprocess] {describe(record)}", flush=True)
        write_json_atomic(self.path, {**session.executor.cpu_time, "rollouts": self.rollouts})


def _log(level: str, text: str) -> None:
    print(f"[inprocess] {text}" if level == "info" else f"[inprocess] {level}: {text}", flush=True)


def run(args: argparse.Namespace) -> int:
    """Run the trial; returns the exit code (one line for every way it can end early)."""
    book = CpuBook(args.run_dir)
    try:
        overrides = parse_set(args.set, SCHEMAS)
        compared = parse_set(args.compare_vision, SCHEMAS)
        if set(compared) - {"vision"}:
            raise ParameterError(f"--compare-vision takes vision parameters only, got {sorted(compared)}")
        summary = run_inprocess_trial(args.run_dir, args.demo, overrides, seed=args.seed, reward=args.reward,
                                      max_rollouts=args.rollouts, resume=args.resume, profile=args.profile,
                                      free_space=args.free_space, compare_vision=compared.get("vision"),
                                      log=_log, on_record=book)
    except Stopped as stop:
        print(f"[inprocess] {stop}: stopped after {book.rollouts} rollouts; resume the trial to continue",
              flush=True)
        return exit_codes.interrupted(stop.signum)
    except (ParameterError, ValueError) as err:  # JournalError and DemoBagError are ValueErrors
        if book.rollouts:
            raise
        print(f"[inprocess] error: {err}", flush=True)
        return exit_codes.BAD_INPUT
    from bic_ros.experiments.report import plot_run  # matplotlib: only once the trial is done

    plotted = plot_run(args.run_dir)  # the run's learning_curve.png and paths.png, as bringup draws them
    if plotted:
        print(f"[inprocess] {plotted}", flush=True)
    print(f"[inprocess] summary: {summary['outcome']}; {summary['rollouts']} counted rollouts of "
          f"{summary['rollouts_recorded']}; run directory {args.run_dir}", flush=True)
    return exit_codes.OK


def main(argv: list[str] | None = None) -> int:
    """Entry point: ``python -m bic_ros.experiments.worker``."""
    die_with_parent()  # the runner's ``timeout`` is the parent: no worker outlives it
    signal.signal(signal.SIGINT, _on_signal)
    signal.signal(signal.SIGTERM, _on_signal)
    args = parse_args(argv)
    try:
        return run(args)
    except Stopped as stop:  # while the error below was being reported
        return exit_codes.interrupted(stop.signum)
    except Exception as err:  # noqa: BLE001 - one line, then the traceback for the log
        print(f"[inprocess] error: the trial stopped: {type(err).__name__}: {err}", flush=True)
        traceback.print_exc(file=sys.stdout)
        return exit_codes.TRIAL_FAILED


if __name__ == "__main__":
    sys.exit(main())
