"""An experiment's results directory: ``experiment.json`` plus one run directory per trial.

:class:`Experiment` is the one reader and writer of ``experiment.json`` (the configuration, the
demonstration bag, each trial's bookkeeping and the runner's sessions): the runner opens it with
:meth:`Experiment.open` and books its trials, the report loads it with :meth:`Experiment.load`.

A trial's run directory (written by the logic node, read through :mod:`bic_ros.learning.journal`)
holds ``trial.json``, ``rollouts.jsonl`` (one ``rollout`` record per executed rollout, followed by
an ``update`` record for each counted one) and, once the trial ended, ``summary.json``. Counted
rollouts are those sent to PoWER: neither evaluations nor discarded (vision lost), as in the thesis.

Trial verdicts (thesis 6.3):

``learned``
    converged (``success_streak`` successes in a row by the logic node's judge) and the ball
    settled in the cup (simulator ground truth) in every rollout of that streak;
``front_or_behind``
    converged by the judge, but the ball missed the cup in part of the streak: the thesis'
    "learned policy threw the ball either in front or behind the cup" (the camera sees only
    the y-z plane, so a crossing near the rim can still miss the cup in x);
``failed``
    ``failure_window`` counted rollouts in a row outside the j best;
``limit``
    the rollout limit came first;
``incomplete``
    no ``summary.json`` yet.
"""

from __future__ import annotations

import datetime
import json
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from bic_ros.experiments.config import ConfigError, ExperimentConfig
from bic_ros.learning import journal

VERDICTS = ("learned", "front_or_behind", "failed", "limit", "incomplete")
EXPERIMENT_FILE = "experiment.json"


class ResultsError(ValueError):
    """A results directory that cannot be read; the message names the problem (a run directory's
    files raise :class:`bic_ros.learning.journal.JournalError`, also a ``ValueError``)."""


@dataclass
class TrialRun:
    """One trial's run directory, read once."""

    path: Path
    trial: dict
    summary: dict | None
    rollouts: list[dict] = field(default_factory=list)
    updates: dict[int, dict] = field(default_factory=dict)

    @classmethod
    def load(cls, path) -> TrialRun:
        path = Path(path)
        records = journal.read_records(path / journal.ROLLOUTS_FILE)  # a torn last line: a warning
        return cls(path=path, trial=journal.read_trial(path), summary=journal.read_summary(path),
                   rollouts=[r for r in records if r["type"] == "rollout"],
                   updates={r["rollout_id"]: r for r in records if r["type"] == "update"})

    @property
    def seed(self) -> int:
        return int(self.trial["seed"])

    @cached_property
    def counted(self) -> list[dict]:
        """Rollouts sent to PoWER, in order (those with an update record)."""
        return [r for r in self.rollouts if r["rollout_id"] in self.updates]

    @property
    def rewards(self) -> np.ndarray:
        """Reward of each counted rollout (the learning curve of this trial)."""
        return np.array([r["reward"] for r in self.counted], dtype=float)

    @cached_property
    def verdict(self) -> str:
        if self.summary is None:
            return "incomplete"
        outcome = self.summary["outcome"]
        if outcome != "converged":
            return outcome if outcome in ("failed", "limit") else "incomplete"
        streak = []
        for rollout in reversed(self.counted[: self.summary["converged_at"]]):
            if not rollout["success"]:
                break
            streak.append(rollout)
        return "learned" if streak and all(r["ground_truth_in_cup"] for r in streak) else "front_or_behind"

    @property
    def converged_at(self) -> int | None:
        """Counted rollouts up to and including the last of the converging streak."""
        return None if self.summary is None else self.summary.get("converged_at")

    @property
    def first_success(self) -> int | None:
        return None if self.summary is None else self.summary.get("first_success")

    @property
    def final_theta(self) -> np.ndarray | None:
        """θ after the last update (None before the first)."""
        if not self.updates:
            return None
        return np.asarray(self.updates[max(self.updates)]["theta"], dtype=float)


def now_iso() -> str:
    """The local time with its UTC offset, to the second (as ``experiment.json`` stores times)."""
    return datetime.datetime.now().astimezone().isoformat(timespec="seconds")


@dataclass
class Experiment:
    """A results directory: its configuration (``experiment.json``) and its trials by seed.

    ``trials`` holds the run directories read by :meth:`load`; :meth:`open` (the runner) reads
    none, it books trials with :meth:`record` and the runner's sessions in ``meta["sessions"]``.
    """

    path: Path
    meta: dict
    trials: list[TrialRun] = field(default_factory=list)

    @classmethod
    def load(cls, path) -> Experiment:
        """Read ``experiment.json`` and every trial's run directory (:class:`ResultsError` if it is none)."""
        path = Path(path)
        trials = [TrialRun.load(d) for d in sorted(path.glob("trial_*"), key=_seed_order)
                  if (d / journal.TRIAL_FILE).is_file()]
        return cls(path=path, meta=_read_meta(path), trials=trials)

    @classmethod
    def open(cls, path: Path, config: ExperimentConfig, repository: Path) -> Experiment:
        """The results directory ``path`` for running ``config``: created, or continued if it holds
        the same experiment (more seeds may be added, nothing else may change).

        Raises
        ------
        ConfigError
            ``path`` holds an experiment run with other settings (the message names them).
        ResultsError
            Its ``experiment.json`` cannot be read.
        """
        path = Path(path)
        if not (path / EXPERIMENT_FILE).exists():
            path.mkdir(parents=True, exist_ok=True)
            experiment = cls(path, {"config": config.to_dict(), "created": now_iso(),
                                    "repository": str(repository), "demo_bag": None, "trials": {},
                                    "sessions": []})
        else:
            experiment = cls(path, _read_meta(path))
            stored = _settings(ExperimentConfig.from_dict(experiment.config))
            wanted = _settings(config)
            changed = sorted(k for k in stored.keys() | wanted.keys() if stored.get(k) != wanted.get(k))
            if changed:
                raise ConfigError(f"{path} holds experiment {experiment.name!r} run with different "
                                  f"settings ({', '.join(changed)}); use another --out")
            experiment.config.update(executor=config.executor,
                                     seeds=sorted(set(experiment.config["seeds"]) | set(config.seeds)))
        experiment.save()
        return experiment

    def save(self) -> None:
        """Write ``experiment.json`` atomically."""
        journal.write_json_atomic(self.path / EXPERIMENT_FILE, self.meta)

    def trial_dir(self, seed: int) -> Path:
        """The run directory of the trial with ``seed``."""
        return self.path / f"trial_{seed}"

    def trial_entry(self, seed: int) -> dict:
        """The bookkeeping of the trial with ``seed`` (wall time, attempts, status...; {} before it ran)."""
        return self.meta["trials"].get(str(seed), {})

    def record(self, seed: int, **values) -> None:
        """Update the bookkeeping of the trial with ``seed`` and save."""
        entry = self.meta["trials"].setdefault(str(seed), {"wall_time": 0.0, "attempts": 0})
        entry.update(values)
        self.save()

    @property
    def config(self) -> dict:
        return self.meta["config"]

    @property
    def name(self) -> str:
        return self.config["name"]

    @property
    def executor(self) -> str:
        """``graph`` or ``inprocess`` (results from before the executor key: graph)."""
        return self.config.get("executor", "graph")

    @property
    def label(self) -> str:
        """The name in tables, with the executor when it is not the graph (both may stand side by side)."""
        return self.name if self.executor == "graph" else f"{self.name} (in process)"

    @property
    def case(self) -> str | None:
        return self.config.get("case")

    @property
    def repository(self) -> Path | None:
        """The checkout (or ``git archive``) whose code ran the experiment, as the runner recorded it."""
        repository = self.meta.get("repository")
        return Path(repository) if repository else None

    @property
    def demo_bag(self) -> Path | None:
        bag = self.meta.get("demo_bag")
        return None if bag is None else Path(bag)

    @property
    def finished(self) -> list[TrialRun]:
        return [t for t in self.trials if t.verdict != "incomplete"]

    def restricted_to(self, seeds) -> Experiment:
        """The same experiment with only the trials of ``seeds``."""
        wanted = set(seeds)
        return Experiment(self.path, self.meta, [t for t in self.trials if t.seed in wanted])


def experiment_repository(run_dir) -> Path | None:
    """The repository recorded by the experiment a trial's run directory belongs to (its parent's
    ``experiment.json``), or None for a run outside an experiment or a file that cannot be read."""
    parent = Path(run_dir).parent
    try:
        return Experiment(parent, _read_meta(parent)).repository
    except ResultsError:
        return None


def _read_meta(path: Path) -> dict:
    meta_file = path / EXPERIMENT_FILE
    if not meta_file.is_file():
        raise ResultsError(f"{path} is not a results directory (no {EXPERIMENT_FILE})")
    try:
        meta = json.loads(meta_file.read_text())
    except ValueError as err:
        raise ResultsError(f"{meta_file}: not JSON ({err})") from None
    if not isinstance(meta, dict) or not isinstance(meta.get("config"), dict):
        raise ResultsError(f"{meta_file}: not an experiment file (no config)")
    return meta


def _settings(config: ExperimentConfig) -> dict:
    """What must not change between the sessions of one experiment (seeds may be added)."""
    return {k: v for k, v in config.to_dict().items() if k not in ("seeds", "description")}


def _seed_order(path: Path):
    suffix = path.name.removeprefix("trial_")
    return (0, int(suffix)) if suffix.isdigit() else (1, suffix)
