"""A learning trial: sample, perform, evaluate, record, update, until converged, failed or the limit.

:class:`LearningSession` owns one trial (dmpbbo's ``LearningSession``): it asks the policy search
for the exploration ε of rollout k (drawn from ``default_rng([seed, k])``, eqs 37–41), has the
pre-flight check (:mod:`bic_ros.learning.preflight`, optional) predict the rollout against the KRC's
limits and scale an unsafe ε back (the search is told, and the journal records, the executed ε), has
the :class:`~bic_ros.learning.executor.RolloutExecutor` perform θ + ε (a rollout the executor could
not run as commanded is performed again, with the same noise), lets the
:class:`~bic_ros.learning.task.BallInCupTask` judge it, appends the rollout to the journal
*before* the policy search sees it and the update after, and applies the thesis' trial rules
(:class:`~bic_ros.power.trial.TrialProgress`). Rollouts whose vision was lost are recorded but
neither counted nor told to the search. Because every record is written before its consequence,
a session resumed from its journal (``records``) continues with nothing lost or repeated.

The policy search is reached through a :class:`SearchPort`: :class:`LocalSearch` in process, the
PoWER node's client in the graph. Nothing here imports ROS.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from bic_ros.learning.executor import Observation, RolloutExecutor, RolloutInterrupted
from bic_ros.learning.journal import JournalWriter
from bic_ros.learning.preflight import PreflightCheck
from bic_ros.learning.task import BallInCupTask
from bic_ros.policy import BallInCupPolicy
from bic_ros.power.search import Exploration, PolicySearch
from bic_ros.power.trial import TrialProgress


@dataclass(frozen=True)
class SearchAnswer:
    """The policy search's state after an init or an update."""

    theta: np.ndarray
    beta: float
    status: str
    in_best: bool | None = None
    n_rollouts: int = 0


class SearchPort(Protocol):
    """Where the policy search lives (this process, or the PoWER node)."""

    trial_settings: dict
    """After :meth:`init`: what ``trial.json`` records of the search (noise model, β mode, γ)."""

    def init(self) -> SearchAnswer:
        """Start the trial's search, or resume it from its saved state (status ``resumed``)."""
        ...

    def ask(self, rollout_id: int, evaluation: bool) -> Exploration:
        """The exploration ε (and phase) of rollout ``rollout_id``; the same for a repeated id."""
        ...

    def update(self, rollout_id: int, reward: float, noise: np.ndarray) -> SearchAnswer:
        """Tell the search one counted rollout; a repeated ``rollout_id`` returns the same answer."""
        ...


class LocalSearch:
    """A :class:`PolicySearch` in this process, saved to ``state_file`` after every update."""

    def __init__(self, search: PolicySearch, state_file: Path | None = None) -> None:
        self.search, self.state_file = search, state_file

    @property
    def trial_settings(self) -> dict:
        return self.search.trial_settings

    def init(self) -> SearchAnswer:
        resumed = self.state_file is not None and self.state_file.exists()
        if resumed:
            self.search.restore(self.state_file)
        return SearchAnswer(self.search.theta, self.search.beta, "resumed" if resumed else "ok",
                            n_rollouts=self.search.n_rollouts)

    def ask(self, rollout_id: int, evaluation: bool) -> Exploration:
        return self.search.ask(rollout_id, evaluation)

    def update(self, rollout_id: int, reward: float, noise: np.ndarray) -> SearchAnswer:
        result = self.search.tell(rollout_id, reward, noise)
        if self.state_file is not None and not result.duplicate:
            self.search.save(self.state_file)
        return SearchAnswer(result.theta, result.beta, "duplicate" if result.duplicate else "ok",
                            in_best=result.in_best, n_rollouts=result.n_rollouts)


@dataclass(frozen=True)
class SessionSettings:
    """Settings of a trial that are neither the policy, the noise, the task nor the search."""

    hold_time: float = 1.5
    evaluate_every: int = 0
    attempts: int = 5

    def __post_init__(self) -> None:
        if self.hold_time < 0 or self.evaluate_every < 0 or self.attempts < 1:
            raise ValueError("hold_time >= 0, evaluate_every >= 0 and attempts >= 1 required")


def held_path(policy: BallInCupPolicy, theta: np.ndarray | None, cycle: float, hold_time: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n, 3) and quaternions (n, 4), one pose per FRI cycle: the DMP rolled out with
    ``theta`` (None: the unperturbed one), then its last pose held for ``hold_time``."""
    commanded = policy.trajectory(theta, cycle)
    hold = int(round(hold_time / cycle))
    positions = np.vstack([commanded.positions, np.repeat(commanded.positions[-1:], hold, axis=0)])
    quaternions = np.vstack([commanded.quaternions, np.repeat(commanded.quaternions[-1:], hold, axis=0)])
    return positions, quaternions


class LearningSession:
    """One trial; see the module docstring.

    Parameters
    ----------
    policy : BallInCupPolicy
        The DMP policy learned from the demonstration; θ₀ is its weights.
    task : BallInCupTask
    executor : RolloutExecutor
    search : SearchPort
    journal : JournalWriter or None
        The run directory's journal, open for appending; None for a new trial whose journal
        ``new_journal(search.trial_settings)`` creates once the search is initialised.
    progress : TrialProgress
        The trial rules (success streak, failure window, rollout limit).
    settings : SessionSettings
    records : list of dict
        The journal's records so far (a resumed trial), oldest first.
    log : callable(level, text)
        ``level`` is "info", "warning" or "error".
    on_record : callable(record, in_best, session), optional
        Called after each rollout is recorded (and told): the graph publishes ``/logic/episode``.
    on_state : callable(state), optional
        Called at every change of the trial's state (``rollout 3 (learning)``, ``converged``...).
    retry_on : tuple of exception types
        Errors of an executor that mean "perform it again" besides :class:`RolloutInterrupted`.
    new_journal : callable(trial_settings) -> JournalWriter, optional
        Creates the journal of a new trial (``journal`` None), with the search's settings.
    preflight : PreflightCheck, optional
        The pre-flight check of every rollout against the KRC's limits (θ₀ before the first one;
        an unsafe sample is scaled back, the search told the executed ε); None: no check.
    """

    def __init__(self, policy: BallInCupPolicy, task: BallInCupTask,
                 executor: RolloutExecutor, search: SearchPort, journal: JournalWriter | None,
                 progress: TrialProgress,
                 settings: SessionSettings, records: list[dict] | None = None,
                 log: Callable[[str, str], None] = lambda level, text: None,
                 on_record: Callable[[dict, bool | None, LearningSession], None] | None = None,
                 on_state: Callable[[str], None] | None = None,
                 retry_on: tuple[type[Exception], ...] = (),
                 new_journal: Callable[[dict], JournalWriter] | None = None,
                 preflight: PreflightCheck | None = None) -> None:
        if journal is None and new_journal is None:
            raise ValueError("a session needs its journal, or new_journal to create it")
        if preflight is not None and preflight.cycle_time != executor.cycle_time:
            # a RuntimeError: the trial ends with one line (run_trial), before anything moves
            raise RuntimeError(f"the pre-flight check's twin runs a {preflight.cycle_time} s cycle, the "
                               f"robot {executor.cycle_time} s (run the robot at {preflight.cycle_time} s, "
                               "or logic.preflight:=false)")
        self.policy, self.task, self.executor = policy, task, executor
        self.search, self.journal, self.progress, self.settings = search, journal, progress, settings
        self.records = list(records or [])
        self.log, self.on_record, self.on_state = log, on_record, on_state
        self.retry_on = (RolloutInterrupted, *retry_on)
        self.new_journal, self.preflight = new_journal, preflight
        self.theta = policy.theta0
        self.beta = 1.0
        self.next_rollout = 0
        self.evaluation_requested = False
        self.summary: dict | None = None

    # -- the trial ----------------------------------------------------------------------------
    def run(self) -> dict:
        """Run the trial to its end and return its summary (also written to the journal)."""
        if self.preflight is not None:
            self.preflight.check_theta0()  # UnsafePolicy before anything moves
        init = self.search.init()
        self.theta, self.beta = init.theta, init.beta  # the search's state is authoritative
        if self.journal is None:
            self.journal = self.new_journal(self.search.trial_settings)
        self.log("info", f"policy search {init.status} with {init.n_rollouts} rollouts")
        if self.records and init.status != "resumed":
            self.log("warning",
                     "the policy search has no saved state for this trial: its memory starts empty")
        pending = self._replay(self.records)
        if pending is not None:
            self.log("info", f"resuming: sending the update of rollout {pending['rollout_id']} again")
            self.progress.record(pending["success"], self._update(pending))
        while self.progress.status == "running":
            self.step()
        return self.finish()

    def _replay(self, records: list[dict]) -> dict | None:
        """Rebuild the progress from the journal; returns a rollout the search may not have seen."""
        pending = None
        for record in records:
            if record["type"] == "rollout":
                self.next_rollout = record["rollout_id"] + 1
                pending = None if record["discarded"] or record["evaluation"] else record
            elif record["type"] == "update":
                pending = None
                self.progress.record(record["success"], record["in_best"])
        return pending

    def commanded_path(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One pose per FRI cycle: the DMP rolled out with ``theta``, then held for ``hold_time``."""
        return held_path(self.policy, theta, self.executor.cycle_time, self.settings.hold_time)

    def step(self) -> dict:
        """Sample, perform, evaluate, record, update, report: one rollout; returns its record."""
        rollout_id = self.next_rollout
        every = self.settings.evaluate_every
        evaluation = self.evaluation_requested or (every > 0 and rollout_id > 0 and rollout_id % every == 0)
        exploration = self.search.ask(rollout_id, evaluation)
        phase, noise = exploration.phase, np.asarray(exploration.noise, dtype=float)
        self._state(f"rollout {rollout_id} ({phase})")
        started = time.monotonic()
        checked = {}
        if self.preflight is not None:
            noise, checked = self._make_safe(rollout_id, noise)
        observed, attempt = self._perform(rollout_id, self.theta + noise)
        record = {"type": "rollout", "rollout_id": rollout_id, "phase": phase, "evaluation": evaluation,
                  "noise": noise.tolist(), "theta": self.theta.tolist(), "beta": self.beta,
                  "wall_time": time.monotonic() - started, "sim_time": observed.sim_time,
                  **self.task.evaluate(observed),
                  "vision": observed.vision, "ground_truth": observed.ground_truth,
                  "aborted": observed.aborted, "attempts": attempt, "measured_t": observed.measured_t,
                  "measured_yz": observed.measured_yz, **checked}
        self.journal.append(record)
        self.next_rollout = rollout_id + 1
        in_best = None
        if evaluation:
            self.evaluation_requested = False
        elif not record["discarded"]:
            in_best = self._update(record)
            self.progress.record(record["success"], in_best)
        if self.on_record is not None:
            self.on_record(record, in_best, self)
        return record

    def _make_safe(self, rollout_id: int, sampled: np.ndarray) -> tuple[np.ndarray, dict]:
        """The executed ε (the pre-flight check's) and the record's ``preflight`` field."""
        safe = self.preflight.make_safe(self.theta, sampled)
        if safe.scale < 1.0:
            self.log("info", f"rollout {rollout_id}: sample predicted over the KRC limits; perturbation "
                             f"scaled by {safe.scale:.3f} towards {safe.anchor} "
                             f"(now {safe.predicted.binding()})")
        return safe.noise, {"preflight": safe.record(sampled)}

    def _perform(self, rollout_id: int, theta: np.ndarray) -> tuple[Observation, int]:
        positions, quaternions = self.commanded_path(theta)
        for attempt in range(1, self.settings.attempts + 1):
            try:
                observed = self.executor.perform(positions, quaternions, self.task.needs_vision, rollout_id)
                return observed, attempt
            except self.retry_on as err:
                if attempt == self.settings.attempts:
                    raise
                self.log("warning", f"rollout {rollout_id} interrupted ({err}); repeating it")
        raise AssertionError("unreachable")

    def _update(self, rollout: dict) -> bool:
        """Tell the search a recorded rollout and record its answer; returns "in the j best"."""
        answer = self.search.update(rollout["rollout_id"], rollout["reward"], np.asarray(rollout["noise"]))
        self.theta, self.beta = answer.theta, answer.beta
        self.journal.append({"type": "update", "rollout_id": rollout["rollout_id"],
                             "theta": self.theta.tolist(), "beta": self.beta, "in_best": bool(answer.in_best),
                             "success": rollout["success"], "status": answer.status})
        return bool(answer.in_best)

    def finish(self) -> dict:
        prog = self.progress
        self.summary = {"outcome": prog.status, "rollouts": prog.rollouts,
                        "first_success": prog.first_success,
                        "converged_at": prog.converged_at, "successes": prog.successes,
                        "rollouts_recorded": self.next_rollout, "final_beta": self.beta}
        self.journal.write_summary(self.summary)
        self._state(prog.status)
        return self.summary

    def _state(self, state: str) -> None:
        if self.on_state is not None:
            self.on_state(state)


def describe(record: dict[str, Any]) -> str:
    """One log line for a recorded rollout."""
    d, dx = record["distance"], record.get("miss_x")
    return (f"rollout {record['rollout_id']} [{record['phase']}]: {record['outcome']}"
            + (f" d={d * 100:+.1f} cm" if d is not None else "")
            + (f" dx={dx * 100:+.1f} cm" if dx is not None else "")
            + (f" reward={record['reward']:.3f}" if record["reward"] is not None else " (discarded)")
            + f" success={record['success']} in_cup(gt)={record['ground_truth_in_cup']}")
