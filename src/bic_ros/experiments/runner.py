"""The experiment runner: N independent learning trials per configuration, ``jobs`` at a time (thesis 6.3).

Each trial is a process of its own under ``timeout -k``, so a crash loses one trial:

``graph`` (the default)
    ``scripts/bringup.py`` in its own process group with its own ``ROS_DOMAIN_ID``: the node graph.
``inprocess``
    ``python -m bic_ros.experiments.worker``: the same session with the simulator, the Kinect
    render and the detector in one process, no DDS (:func:`bic_ros.learning.trial.run_inprocess_trial`).

Both write the same run directory ``<results>/trial_<seed>/`` (``trial.json``, ``rollouts.jsonl``,
``power_state.npz``, ``summary.json``) and the trial's output to ``trial.log``; in-process trials
also leave ``cpu_time.json`` (:mod:`bic_ros.experiments.worker`). Several experiments share one
queue, so no core idles while the last trial of one finishes; each keeps its results directory
and its ``experiment.json`` (:class:`~bic_ros.experiments.results.Experiment`: the configuration,
the demonstration bag, each trial's status and wall time, one entry per runner session).

Where a trial's process starts is the backend's: :class:`LocalBackend` (the default) starts it on
this host and picks a graph trial's domain; :class:`bic_ros.experiments.ray_backend.RayBackend`
starts it in a Ray task on a host of a cluster, which claims the domain there
(:func:`claim_free_domain`). The runner holds each as a :class:`TrialProcess` and keeps the
queue, the retries, the progress and the bookkeeping for both.

Running the same command again resumes: trials with a ``summary.json`` are skipped, trials that
started but did not finish are continued (``bringup --resume``, ``worker --resume``). ctrl+C or
SIGTERM stops the running trials (SIGINT, then SIGKILL) and then kills any process still carrying
the trial's marker variable, so no child outlives the runner. Progress goes to stderr; at the end
of each experiment and of the session the runner prints wall time, rollouts, rollouts per minute
and, for in-process trials with the camera, the CPU time of the render and the detector with the
wall time as a multiple of the rendering floor (render CPU time / jobs).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from bic_ros import exit_codes
from bic_ros.code_at_commit import archived_commit
from bic_ros.experiments.config import ConfigError, ExperimentConfig, load_config, resolve_demo
from bic_ros.experiments.results import Experiment, ResultsError, now_iso
from bic_ros.experiments.worker import CPU_TIME_FILE
from bic_ros.learning.journal import (ROLLOUTS_FILE, SUMMARY_FILE, TRIAL_FILE, JournalError, JournalTail,
                                     read_summary)
from bic_ros.process_graph import die_with_parent

REPO = Path(__file__).resolve().parents[3]  # the checkout: graph trials run its scripts/bringup.py
BRINGUP = REPO / "scripts" / "bringup.py"
TRIAL_LOG = "trial.log"
TOKEN_VARIABLE = "BIC_ROS_TRIAL_TOKEN"
KILL_AFTER = 30  # s between timeout's first signal and its SIGKILL
STOP_GRACE = 25.0  # s the trials get to stop after ctrl+C
RECORD_TIMEOUT = 900


class RecordingFailed(RuntimeError):
    """The demonstration an experiment asked for (``demo: record``) could not be recorded."""


class Stop(Exception):
    """SIGTERM/SIGHUP: stop like ctrl+C."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise_stop(signum, _frame):
    raise Stop(signum)


def start_trial_process() -> None:
    """``preexec_fn`` of a trial's process: it dies with its starter and no signal is blocked.

    A Ray worker runs its task with SIGINT blocked, and a child inherits the mask: ``timeout``
    and the trial would never see the SIGINT that stops them."""
    die_with_parent()
    signal.pthread_sigmask(signal.SIG_SETMASK, set())


def kill_marked(token: str) -> list[int]:
    """SIGKILL every process whose environment carries ``TOKEN_VARIABLE=token``; returns their pids."""
    needle = f"{TOKEN_VARIABLE}={token}".encode()
    killed = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if needle in (entry / "environ").read_bytes().split(b"\0"):
                os.kill(int(entry.name), signal.SIGKILL)
                killed.append(int(entry.name))
        except (OSError, ProcessLookupError):
            continue
    return killed


def git_state() -> dict:
    """The commit the trials ran and whether the working tree differed from it (others edit it). A
    tree exported by ``git archive`` has no repository: its commit is the one git wrote into it
    (``archive``), and whether its files were edited since is not known (``modified_files`` None)."""
    def git(*args):
        done = subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True)
        return done.stdout if done.returncode == 0 else None
    commit, changed = git("rev-parse", "HEAD"), git("status", "--porcelain", "--untracked-files=no")
    exported = archived_commit() if commit is None else None
    if exported is not None:
        return {"commit": exported, "modified_files": None, "archive": True}
    return {"commit": None if commit is None else commit.strip(),
            "modified_files": None if changed is None else [line[3:] for line in changed.splitlines()],
            "archive": False}


def domains_in_use() -> set[int]:
    """ROS domains with a DDS participant on this host: Fast DDS binds UDP ports 7400 + 250·d ... + 249."""
    used = set()
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            port = int(line.split()[1].rsplit(":", 1)[1], 16)
            if 7400 <= port < 7400 + 250 * 101:
                used.add((port - 7400) // 250)
    return used


def trial_domains(base: int, exclude=()) -> list[int]:
    """Trial domain ids (1..50; tests take 51..100) not in ``exclude``, from ``base + 1`` on, the
    ones no DDS participant on this host uses (another runner, a bringup) first."""
    busy = domains_in_use()
    candidates = [1 + (base + k) % 50 for k in range(50) if 1 + (base + k) % 50 not in exclude]
    return sorted(candidates, key=lambda d: d in busy)  # stable: free ones in search order, then busy


def free_domain(base: int, exclude=()) -> int:
    """A trial domain id searched from ``base + 1`` that no DDS participant on this host uses and
    not in ``exclude``; if all are busy, one not excluded (:func:`trial_domains`)."""
    return trial_domains(base, exclude)[0]


def claim_free_domain(base: int) -> tuple[int, object]:
    """A free trial domain of this host claimed against every other claimant on it.

    For trials started by processes that do not know each other (the Ray tasks of one or more
    runners on one host): each takes the first domain of :func:`trial_domains` whose host-wide
    lock file ``bic_ros_trial_domain_<d>.lock`` in the temporary directory it can flock(). The lock
    is not bringup's own domain lock (:func:`bic_ros.process_graph.claim_domain`), which the trial's
    bringup takes itself.

    Returns
    -------
    (int, file object)
        The domain and its lock file; closing the file (or the process ending) releases it.

    Raises
    ------
    RuntimeError
        Every trial domain of the host is claimed.
    """
    import fcntl
    import tempfile

    from bic_ros.process_graph import open_shared

    for domain in trial_domains(base):
        claim = open_shared(Path(tempfile.gettempdir()) / f"bic_ros_trial_domain_{domain}.lock")
        try:
            fcntl.flock(claim, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            claim.close()
            continue
        return domain, claim
    raise RuntimeError("all 50 trial domains of this host are claimed by running trials")


def fmt_duration(seconds: float | None) -> str:
    """``H:MM:SS``, or ``?`` when unknown."""
    if seconds is None:
        return "?"
    seconds = int(round(seconds))
    return f"{seconds // 3600:d}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


def record_command(bag_dir: Path, profile: str, free_space: bool = False) -> list[str]:
    """``bringup --record-only`` recording into ``bag_dir`` under simulation ``profile`` (in free space:
    along the teacher's 3-D path)."""
    return ["timeout", "-k", str(KILL_AFTER), str(RECORD_TIMEOUT), sys.executable, "-u", str(BRINGUP),
            "--headless", "--record-only", "--profile", profile, *(["--free-space"] if free_space else []),
            "--set", f"recorder.bag_dir={json.dumps(str(bag_dir))}"]


def record_demo(bag_dir: Path, domain_id: int, profile: str, free_space: bool = False) -> Path:
    """Record one demonstration with the simulated teacher under the experiment's ``profile``."""
    bag_dir.mkdir(parents=True, exist_ok=True)
    log_path = bag_dir / "record.log"
    token = uuid.uuid4().hex
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1", **{TOKEN_VARIABLE: token})
    cmd = record_command(bag_dir, profile, free_space)
    print(f"[experiment] recording the demonstration (log: {log_path})", file=sys.stderr, flush=True)
    try:
        with open(log_path, "w") as log:
            code = subprocess.run(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                                  stdin=subprocess.DEVNULL, cwd=REPO, start_new_session=True,
                                  preexec_fn=die_with_parent).returncode
    finally:
        kill_marked(token)
    found = re.findall(r"\[bringup\] demonstration saved: (.+)", log_path.read_text())
    if code != 0 or not found:
        raise RecordingFailed(f"recording the demonstration failed (exit code {code}); see {log_path}")
    return Path(found[-1].strip())


def prepare_demo(experiment: Experiment, config: ExperimentConfig, domain_id: int) -> Path:
    """The experiment's demonstration: kept from an earlier session, a bag path, or made now."""
    stored = experiment.meta.get("demo_bag")
    if stored and Path(stored).exists():
        return Path(stored)
    demo = resolve_demo(config.demo, REPO, config.profile, config.free_space)
    if demo == "synthetic":
        from bic_ros.experiments.synthetic_demo import write_swing_demo
        target = experiment.path / "demo" / "synthetic_swing"
        bag = target if target.exists() else write_swing_demo(target)
    elif demo == "record":
        bag = record_demo(experiment.path / "demo", domain_id, config.profile, config.free_space)
    else:
        bag = demo
    experiment.meta["demo_bag"] = str(bag)
    experiment.save()
    return Path(bag)


@dataclass
class Planned:
    """An experiment of this runner session: its results directory, configuration and demonstration."""

    experiment: Experiment
    config: ExperimentConfig
    demo_bag: Path | None = None

    def pending(self) -> list[int]:
        """Seeds of this session without a summary yet."""
        return [s for s in self.config.seeds if not (self.experiment.trial_dir(s) / SUMMARY_FILE).exists()]

    def finished_lengths(self) -> list[int]:
        """Counted rollouts of each finished trial (for the ETA)."""
        summaries = (read_summary(self.experiment.trial_dir(seed)) for seed in self.config.seeds)
        return [summary["rollouts"] for summary in summaries if summary is not None]


@dataclass
class Usage:
    """What trials of one experiment used in this session: rollouts performed and executor CPU seconds."""

    rollouts: int = 0
    render_cpu: float = 0.0
    detector_cpu: float = 0.0

    def rate(self, wall: float | None) -> float | None:
        """Rollouts per minute of wall time."""
        return self.rollouts / wall * 60 if wall else None

    def describe(self, wall: float | None, jobs: int) -> str:
        """Wall time, rollouts, rollouts per minute and, with rendering, the ratio to its floor."""
        rate = self.rate(wall)
        text = f"{fmt_duration(wall)} wall, {self.rollouts} rollouts, " + \
            (f"{rate:.1f} rollouts/min" if rate is not None else "? rollouts/min")
        if self.render_cpu > 0:
            floor = self.render_cpu / jobs  # the render alone, spread over every core the pool has
            per = max(self.rollouts, 1)
            text += (f"; CPU in render {self.render_cpu:.1f} s ({self.render_cpu / per:.2f} s/rollout), "
                     f"detector {self.detector_cpu:.1f} s ({self.detector_cpu / per:.2f} s/rollout); "
                     f"rendering floor {fmt_duration(floor)} (render CPU / {jobs} jobs)")
            if wall:
                text += f", wall = {wall / floor:.2f} x the floor"
        return text

    def add(self, other: Usage) -> None:
        self.rollouts += other.rollouts
        self.render_cpu += other.render_cpu
        self.detector_cpu += other.detector_cpu


class TrialProcess:
    """What the runner holds of a started trial, wherever it runs (the backend's handle).

    :class:`LocalProcess` here; :class:`bic_ros.experiments.ray_backend.RayProcess` for a Ray task.
    """

    def poll(self) -> int | None:
        """The trial's exit code once it ended, else None."""
        raise NotImplementedError

    @property
    def returncode(self) -> int | None:
        return self.poll()

    def interrupt(self) -> None:
        """Ask the trial to stop cleanly (as ctrl+C would)."""
        raise NotImplementedError

    def kill(self) -> None:
        """Stop the trial now, with every process it started."""
        raise NotImplementedError

    def leftovers(self) -> int:
        """After the end: how many processes of the trial had to be killed (outlived it)."""
        raise NotImplementedError

    def placement(self) -> dict:
        """After the end: where the trial ran, for ``experiment.json`` (empty: this host, as booked)."""
        return {}


class LocalProcess(TrialProcess):
    """A trial's process on this host (``timeout`` in a process group of its own)."""

    def __init__(self, process: subprocess.Popen, token: str) -> None:
        self.process, self.token = process, token

    def poll(self) -> int | None:
        return self.process.poll()

    def interrupt(self) -> None:
        """SIGINT to ``timeout``, which passes it on to the trial's process (bringup then stops its graph)."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)

    def kill(self) -> None:
        if self.process.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.process.pid, signal.SIGKILL)
        kill_marked(self.token)

    def leftovers(self) -> int:
        return len(kill_marked(self.token))


@dataclass
class Trial:
    """One trial: its run directory, its process (bringup or the in-process worker, under
    ``timeout``, wherever the backend started it) and what the runner knows of it."""

    seed: int
    run_dir: Path
    resume: bool
    experiment_index: int = 0
    domain_id: int | None = None  # graph trials only
    process: TrialProcess | None = None
    token: str = field(default_factory=lambda: uuid.uuid4().hex)
    started: float = 0.0
    tail: JournalTail | None = None
    rollouts_before: int = 0  # rollout records of earlier attempts (a resumed trial's journal has them)

    @property
    def performed(self) -> int:
        """Rollouts this attempt has recorded so far."""
        return self.tail.new_rollouts - self.rollouts_before if self.tail else 0

    def command(self, config: ExperimentConfig, demo_bag: Path) -> list[str]:
        limit = ["timeout", "-k", str(KILL_AFTER), f"{config.timeout:.0f}", sys.executable, "-u"]
        if config.executor == "inprocess":
            return limit + self._worker_arguments(config, demo_bag)
        return limit + self._bringup_arguments(config, demo_bag)

    def _bringup_arguments(self, config: ExperimentConfig, demo_bag: Path) -> list[str]:
        cmd = [str(BRINGUP), "--headless", "--seed", str(self.seed), "--rollouts", str(config.rollouts),
               "--reward", config.reward, "--on-node-exit", "restart", *config.set_arguments()]
        if self.resume:  # bringup does not pass the bag to the logic node on --resume: name it
            bag = f"logic.bag_path={json.dumps(str(demo_bag))}"
            return cmd + ["--resume", str(self.run_dir), "--set", bag]
        return cmd + ["--demo", str(demo_bag), "--run-dir", str(self.run_dir)]

    def _worker_arguments(self, config: ExperimentConfig, demo_bag: Path) -> list[str]:
        return ["-m", "bic_ros.experiments.worker", "--run-dir", str(self.run_dir), "--demo", str(demo_bag),
                "--seed", str(self.seed), "--rollouts", str(config.rollouts), "--reward", config.reward,
                *config.set_arguments(), *config.compare_arguments(), *(["--resume"] if self.resume else [])]

    def prepare(self) -> None:
        """Before the start, on the runner's host: the run directory and what its journal holds."""
        self.run_dir.mkdir(parents=True, exist_ok=True)
        (self.run_dir / CPU_TIME_FILE).unlink(missing_ok=True)  # an earlier attempt's, booked already
        self.tail = JournalTail(self.run_dir / ROLLOUTS_FILE)
        with contextlib.suppress(JournalError):  # a damaged journal: the trial's process says so in its log
            self.tail.poll()  # what is there before the process starts is earlier attempts' work
        self.rollouts_before = self.tail.new_rollouts
        self.started = time.monotonic()

    def spawn(self, config: ExperimentConfig, demo_bag: Path) -> subprocess.Popen:
        """Start the trial's process on this host, its output appended to ``trial.log``."""
        env = dict(os.environ, PYTHONUNBUFFERED="1", **{TOKEN_VARIABLE: self.token})
        where = ""
        if self.domain_id is not None:
            env["ROS_DOMAIN_ID"] = str(self.domain_id)
            where = f" on ROS_DOMAIN_ID {self.domain_id}"
        with open(self.run_dir / TRIAL_LOG, "a") as log:
            log.write(f"==== {now_iso()} {'resuming' if self.resume else 'starting'} seed {self.seed} "
                      f"({config.executor}){where}\n")
            log.flush()
            return subprocess.Popen(self.command(config, demo_bag), env=env, stdout=log,
                                    stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, cwd=REPO,
                                    start_new_session=True, preexec_fn=start_trial_process)

    def usage(self) -> Usage:
        """Rollouts this attempt performed (seen in the journal) and the CPU its worker booked."""
        booked = {}
        with contextlib.suppress(OSError, ValueError):  # a graph trial, or no rollout yet
            booked = json.loads((self.run_dir / CPU_TIME_FILE).read_text())
        return Usage(self.performed, float(booked.get("render", 0.0)), float(booked.get("detector", 0.0)))

    def interrupt(self) -> None:
        if self.process is not None:
            self.process.interrupt()

    def kill(self) -> None:
        if self.process is not None:
            self.process.kill()


class LocalBackend:
    """The local pool: each trial a process of this host, graph trials on a domain this runner picks."""

    name = "local"
    cpus = os.cpu_count() or 1

    def domain_for(self, config: ExperimentConfig, base: int, busy: set[int]) -> int | None:
        """The domain of a graph trial about to start (None: in process, or picked where it runs)."""
        return free_domain(base, exclude=busy) if config.executor == "graph" else None

    def launch(self, trial: Trial, config: ExperimentConfig, demo_bag: Path,
               domain_base: int) -> TrialProcess:
        """Start the trial (its domain, if any, is ``trial.domain_id``, from :meth:`domain_for`)."""
        return LocalProcess(trial.spawn(config, demo_bag), trial.token)

    def close(self) -> None:
        """Nothing to release."""


class Runner:
    """Runs the pending trials of one or more experiments from one queue, ``jobs`` at a time, and
    shows the progress."""

    def __init__(self, planned: list[Planned], jobs: int, domain_base: int, retries: int, interval: float,
                 backend: LocalBackend | None = None):
        self.planned = planned
        self.backend = backend or LocalBackend()
        self.jobs, self.retries, self.interval = jobs, retries, interval
        self.domain_base = domain_base
        self.running: dict[int, Trial] = {}  # slot -> trial
        self.tty = sys.stderr.isatty()
        self.started = time.monotonic()
        self.usage = [Usage() for _ in planned]
        self.failures: list[tuple[str, int]] = []
        self.finished_at: dict[str, float] = {}

    def run(self) -> int:
        queue = []  # (index of the experiment, seed), experiment after experiment
        for index, plan in enumerate(self.planned):
            config, pending = plan.config, plan.pending()
            queue += [(index, seed) for seed in pending]
            print(f"[experiment] {config.name}: {len(config.seeds)} trials "
                  f"({len(config.seeds) - len(pending)} already done), {config.rollouts} rollouts max, "
                  f"reward {config.reward}, executor {config.executor}, {self.jobs} at a time; "
                  f"results in {plan.experiment.path}",
                  file=sys.stderr, flush=True)
        attempts = dict.fromkeys(queue, 0)
        last_line = 0.0
        while queue or self.running:
            for slot in range(self.jobs):
                if slot not in self.running and queue:
                    job = queue.pop(0)
                    self._start(slot, *job)
                    attempts[job] += 1
            time.sleep(0.5)
            for slot, trial in list(self.running.items()):
                self._follow(trial)
                if trial.process.poll() is not None:
                    del self.running[slot]
                    job = (trial.experiment_index, trial.seed)
                    if not self._finish(trial) and attempts[job] <= self.retries:
                        print(f"[experiment] {self._name(trial)} seed {trial.seed}: resuming it "
                              f"(attempt {attempts[job] + 1})", file=sys.stderr, flush=True)
                        queue.insert(0, job)
                    elif not (trial.run_dir / SUMMARY_FILE).exists():
                        self.failures.append((self._name(trial), trial.seed))
                    self._book_finished_experiments(queue)
            if time.monotonic() - last_line >= (1.0 if self.tty else self.interval):
                self._progress()
                last_line = time.monotonic()
        self._book_finished_experiments(queue)
        self._clear_line()
        self.print_totals()
        return exit_codes.TRIAL_FAILED if self.failures else exit_codes.OK

    def print_totals(self) -> None:
        """Per experiment and for the session: wall time, rollouts, rollouts per minute, executor CPU."""
        several = len(self.planned) > 1
        for plan, usage in zip(self.planned, self.usage, strict=True):
            config = plan.config
            wall = self.finished_at.get(config.name)
            done = len(config.seeds) - len(plan.pending())
            print(f"[experiment] {config.name}: {done}/{len(config.seeds)} trials have a summary; "
                  f"{usage.describe(wall, self.jobs)}"
                  + (" (wall: from the pool's start to its last trial)" if several else ""),
                  file=sys.stderr, flush=True)
        total = Usage()
        for usage in self.usage:
            total.add(usage)
        failed = f"; failed to finish: {self.failures}" if self.failures else ""
        print(f"[experiment] all done: {total.describe(time.monotonic() - self.started, self.jobs)}{failed}",
              file=sys.stderr, flush=True)

    def _name(self, trial: Trial) -> str:
        return self.planned[trial.experiment_index].config.name

    def _book_finished_experiments(self, queue) -> None:
        """Note when each experiment's last trial ended (its wall time from the runner's start)."""
        for index, plan in enumerate(self.planned):
            name = plan.config.name
            busy = any(j[0] == index for j in queue) or \
                any(t.experiment_index == index for t in self.running.values())
            if name not in self.finished_at and not busy:
                self.finished_at[name] = time.monotonic() - self.started

    def _start(self, slot: int, index: int, seed: int) -> None:
        plan = self.planned[index]
        run_dir = plan.experiment.trial_dir(seed)
        busy = {t.domain_id for t in self.running.values() if t.domain_id is not None}
        domain = self.backend.domain_for(plan.config, self.domain_base, busy)
        trial = Trial(seed, run_dir, resume=(run_dir / TRIAL_FILE).exists(), experiment_index=index,
                      domain_id=domain)
        self.running[slot] = trial  # before starting it: a ctrl+C in between still stops it
        trial.prepare()
        trial.process = self.backend.launch(trial, plan.config, plan.demo_bag, self.domain_base)
        entry = plan.experiment.trial_entry(seed)
        plan.experiment.record(seed, status="running", executor=plan.config.executor,
                               domain_id=trial.domain_id, attempts=entry.get("attempts", 0) + 1)

    def _book(self, trial: Trial, **values) -> float:
        """Add the trial's wall time, rollouts and CPU to its bookkeeping; returns this attempt's wall."""
        self._follow(trial)  # the records written since the last look
        plan = self.planned[trial.experiment_index]
        elapsed = time.monotonic() - trial.started
        usage = trial.usage()
        self.usage[trial.experiment_index].add(usage)
        entry = plan.experiment.trial_entry(trial.seed)
        plan.experiment.record(trial.seed, **values,
                               wall_time=round(entry.get("wall_time", 0.0) + elapsed, 1),
                               render_cpu=round(entry.get("render_cpu", 0.0) + usage.render_cpu, 2),
                               detector_cpu=round(entry.get("detector_cpu", 0.0) + usage.detector_cpu, 2))
        return elapsed

    def _finish(self, trial: Trial) -> bool:
        """Book a trial whose process ended; True if it has its summary."""
        code = trial.process.returncode
        leftovers = trial.process.leftovers()
        summary = read_summary(trial.run_dir)
        if summary is not None:
            status, outcome = "done", summary["outcome"]
            text = (f"{outcome} after {summary['rollouts']} rollouts (first success "
                    f"{summary['first_success']}, converged at {summary['converged_at']})")
        else:
            status = "timeout" if code in (124, 137) else "error"  # timeout's codes: its signal, then SIGKILL
            ended = f"killed by {signal.Signals(-code).name}" if code < 0 else f"exit code {code}"
            outcome = None
            text = f"stopped without a summary ({status}, {ended}); see {trial.run_dir / TRIAL_LOG}"
        elapsed = self._book(trial, status=status, exit_code=code, outcome=outcome,
                             **trial.process.placement())
        if leftovers:
            text += f"; killed {leftovers} leftover process(es)"
        self._clear_line()
        print(f"[experiment] {self._name(trial)} seed {trial.seed}: {text} [{fmt_duration(elapsed)}]",
              file=sys.stderr, flush=True)
        return summary is not None

    def _follow(self, trial: Trial) -> None:
        """Read what the trial appended to its journal; a damaged journal is reported once, not followed."""
        try:
            trial.tail.poll()
        except JournalError as err:
            self._clear_line()
            print(f"[experiment] {self._name(trial)} seed {trial.seed}: progress no longer followed: {err}",
                  file=sys.stderr, flush=True)

    def _clear_line(self) -> None:
        if self.tty:
            sys.stderr.write("\r\033[K")

    def _progress(self) -> None:
        elapsed = time.monotonic() - self.started
        seen = sum(u.rollouts for u in self.usage) + sum(t.performed for t in self.running.values())
        completed = {(t.experiment_index, t.seed): 0 if t.tail.last_rollout is None
                     else t.tail.last_rollout + 1 for t in self.running.values()}
        total = done = 0
        remaining = 0.0
        lengths = [plan.finished_lengths() for plan in self.planned]
        every = [n for ns in lengths for n in ns]
        for index, plan in enumerate(self.planned):
            pending = plan.pending()
            total += len(plan.config.seeds)
            done += len(plan.config.seeds) - len(pending)
            finished = lengths[index] or every  # none finished yet: guess from the pool's trials
            limit = plan.config.rollouts
            expected = min(sum(finished) / len(finished), limit) if finished else limit
            remaining += sum(max(expected - completed.get((index, s), 0), 1.0) for s in pending)
        eta = remaining * elapsed / seen if seen else None
        several = len(self.planned) > 1
        running = ", ".join(f"{self.planned[i].config.name + ' ' if several else ''}seed {s} at rollout "
                            f"{n + 1}/{self.planned[i].config.rollouts}"
                            for (i, s), n in completed.items()) or "-"
        line = (f"[experiment] {done}/{total} trials done | running {running} | {seen} rollouts in "
                f"{fmt_duration(elapsed)} | ETA {fmt_duration(eta)}")
        if self.tty:
            sys.stderr.write("\r\033[K" + line[: os.get_terminal_size(sys.stderr.fileno()).columns - 1])
            sys.stderr.flush()
        else:
            print(line, file=sys.stderr, flush=True)

    def stop(self) -> None:
        """ctrl+C: let every running trial stop, then kill what is left."""
        self._clear_line()
        print(f"\n[experiment] stopping {len(self.running)} running trial(s); run the same command to resume",
              file=sys.stderr, flush=True)
        for trial in self.running.values():
            trial.interrupt()
        deadline = time.monotonic() + STOP_GRACE
        while time.monotonic() < deadline and any(t.process is not None and t.process.poll() is None
                                                  for t in self.running.values()):
            time.sleep(0.2)
        for trial in self.running.values():
            trial.kill()
            if trial.tail is not None:  # started
                self._book(trial, status="interrupted", **trial.process.placement())
        self.running.clear()


def plan_experiments(config_paths: list[Path], out: Path | None, trials: int | None, rollouts: int | None,
                     executor: str | None) -> list[Planned]:
    """Load the configurations, apply the command line's changes and open each results directory.

    Raises
    ------
    ConfigError
        A configuration, a change, or a results directory that holds the experiment run otherwise.
    """
    planned = []
    for path in config_paths:
        config = load_config(path)
        if trials is not None:
            config = config.with_trials(trials)
        if rollouts is not None:
            config = config.with_rollouts(rollouts)
        if executor is not None:
            config = config.with_executor(executor)
        resolve_demo(config.demo, REPO, config.profile, config.free_space)  # before a directory is made
        if out is None:
            target = REPO / "runs" / "experiments" / config.name
        else:  # one config: its results directory; several: their parent
            target = out if len(config_paths) == 1 else out / config.name
        planned.append(Planned(Experiment.open(target.resolve(), config, REPO), config))
    return planned


BACKENDS = ("local", "ray")


def open_backend(name: str, address: str | None, jobs: int | None):
    """The trials' backend: ``local`` (this host's pool, the default) or ``ray``
    (:class:`bic_ros.experiments.ray_backend.RayBackend`, joined or started now).

    Raises
    ------
    bic_ros.experiments.ray_backend.BackendError
        Ray is not installed or no cluster answers at ``address``.
    """
    if name == "local":
        return LocalBackend()
    from bic_ros.experiments.ray_backend import RayBackend

    return RayBackend.connect(address, jobs)


def run_experiments(config_paths: list[Path], *, out: Path | None = None, trials: int | None = None,
                    rollouts: int | None = None, executor: str | None = None, jobs: int | None = 1,
                    domain_base: int | None = None, retries: int = 1, interval: float = 30.0,
                    backend: str = "local", address: str | None = None) -> int:
    """Run the trials of every configuration from one queue (see the module docstring).

    Parameters
    ----------
    config_paths : list of Path
        Experiment configurations (``config/experiments/*.yaml``).
    out : Path, optional
        Results directory (one configuration) or the directory holding theirs (several);
        default ``runs/experiments/<name>`` of the checkout.
    trials, rollouts : int, optional
        Run only the first ``trials`` seeds; change the rollout limit (recorded: a later session
        must keep it).
    executor : str, optional
        ``graph`` or ``inprocess``; default: each configuration's ``executor`` (graph if none).
    jobs : int, optional
        Trials at once; None with the Ray backend: one per CPU of the cluster.
    domain_base : int, optional
        First ``ROS_DOMAIN_ID`` - 1 of graph trials (default from the process id).
    retries : int
        Resume a trial that stopped without a summary this often.
    interval : float
        Seconds between progress lines when stderr is not a terminal.
    backend : str
        ``local`` (processes of this host) or ``ray`` (Ray tasks, :mod:`bic_ros.experiments.ray_backend`).
    address : str, optional
        The Ray cluster to join (``ray start --head`` prints it); default: a Ray instance of this
        host, started for the session, with ``jobs`` CPUs.

    Returns
    -------
    int
        An exit code of :mod:`bic_ros.exit_codes`: 0 every trial has its summary, 1 some did not
        finish, 2 bad input (nothing ran), 130/143 stopped by SIGINT/SIGTERM.
    """
    from bic_ros.experiments.ray_backend import BackendError

    try:  # the backend first, so no results directory is made for a cluster that is not there; and
        pool = open_backend(backend, address, jobs)  # before our signal handlers: ray.init sets its own
    except BackendError as err:
        print(f"run_experiment: {err}", file=sys.stderr)
        return exit_codes.BAD_INPUT
    try:
        planned = plan_experiments(config_paths, out, trials, rollouts, executor)
    except (ConfigError, ResultsError) as err:
        pool.close()
        print(f"run_experiment: {err}", file=sys.stderr)
        return exit_codes.BAD_INPUT
    jobs = jobs or max(pool.cpus, 1)
    domain_base = domain_base if domain_base is not None else (os.getpid() * 7) % 50
    runner = None
    previous = {sig: signal.signal(sig, _raise_stop) for sig in (signal.SIGTERM, signal.SIGHUP)}
    session = {"started": now_iso(), "jobs": jobs, "backend": backend, "git": git_state(),
               "pool": [p.config.name for p in planned]}
    started = time.monotonic()
    status, code = "error", exit_codes.TRIAL_FAILED
    try:
        for plan in planned:
            plan.demo_bag = prepare_demo(plan.experiment, plan.config, free_domain(domain_base))
        runner = Runner(planned, jobs, domain_base, retries, interval, pool)
        code = runner.run()
        status = "finished"
    except (KeyboardInterrupt, Stop) as stop:
        if runner is not None:
            runner.stop()
        status = "interrupted"
        code = exit_codes.interrupted(stop.signum if isinstance(stop, Stop) else signal.SIGINT)
    except (ConfigError, JournalError) as err:  # no demonstration, a damaged summary.json of a trial: name it
        if runner is not None:
            runner.stop()
        print(f"run_experiment: {err}", file=sys.stderr)
        status, code = "error", exit_codes.BAD_INPUT
    except RecordingFailed as err:
        print(f"run_experiment: {err}", file=sys.stderr)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        session.update(status=status, wall_time=round(time.monotonic() - started, 1))
        book_session(planned, runner, session)
        pool.close()
    return code


def book_session(planned: list[Planned], runner: Runner | None, session: dict) -> None:
    """Append the session (``session``, completed per experiment) to every ``experiment.json``."""
    for index, plan in enumerate(planned):
        entry = {**session, "seeds": list(plan.config.seeds), "executor": plan.config.executor}
        if runner is not None:
            usage = runner.usage[index]
            entry.update(rollouts=usage.rollouts, render_cpu=round(usage.render_cpu, 2),
                         detector_cpu=round(usage.detector_cpu, 2))
            if plan.config.name in runner.finished_at:
                entry["finished_after"] = round(runner.finished_at[plan.config.name], 1)
        plan.experiment.meta["sessions"].append(entry)
        plan.experiment.save()
