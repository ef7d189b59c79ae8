"""Experiment configurations: N independent learning trials of one setting (thesis 6.3).

A configuration is a YAML mapping::

    name: table2_case_a           # results go to runs/experiments/<name> by default
    case: A                       # optional: the thesis case this reproduces (Tables 2 and 3)
    baseline: table2_case_a       # optional: the experiment an ablation is compared with
    description: ...              # optional: one line for the report
    trials: 14                    # number of independent trials
    first_seed: 1                 # seeds first_seed .. first_seed + trials - 1 ...
    seeds: [1, 2, 3]              # ... or an explicit list (exactly one of the two)
    rollouts: 150                 # rollout limit of each trial
    reward: vision                # vision | ground_truth (bringup --reward)
    demo: shipped                 # shipped (the repository's demonstration of the profile) | a bag
                                  # path (relative to the repository) | record | synthetic
    trial_timeout: 9000           # optional: wall seconds before a trial is stopped
    executor: graph               # optional: graph (default: one bringup node graph per trial) |
                                  # inprocess (simulator, render and detector in one process)
    profile: ideal                # optional: simulation profile (bic_ros/config/profiles; bringup
                                  # --profile), ideal by default; `set` wins over it
    free_space: false             # optional: learn in free space (bringup --free-space, issue 19:
                                  # bic_ros/params/free_space.py); `set` wins over it
    set:                          # bringup --set NODE.PARAM=VALUE overrides, checked against the
      logic.initial_rollouts: 11  # declared names, types and ranges (bic_ros.params) at load
    compare_vision:               # optional, in process and vision reward only: a second detector
      kalman: false               # with these vision parameters measures the same frames of every
                                  # rollout, recorded beside the first (never used for the reward)

``extends: other.yaml`` (relative to this file) starts from another configuration: every key but
name, case, baseline and description is inherited, ``set`` entry by entry, ``seeds`` and
``first_seed`` as a pair. Parameters the runner sets itself per trial (seed, run directory,
rollout limit, reward source, demonstration, PoWER state file) may not appear under ``set``.
``scripts/run_experiment.py --executor`` overrides ``executor``; the executor is part of the
settings, so one results directory holds the trials of one executor; so is the profile.
"""

from __future__ import annotations

import json
import re
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import yaml

from bic_ros.params import SCHEMAS, ParameterError, check_override, closest
from bic_ros.params import yaml_values
from bic_ros.params.profiles import DEFAULT_PROFILE, profile_names

NODES = ("fri_sim", "vision", "power", "logic")
REWARDS = ("vision", "ground_truth")
DEMO_MODES = ("record", "synthetic")
SHIPPED = "shipped"
#: The demonstration experiments learn from with ``demo: shipped`` (data/demos/README.md), by (profile,
#: free space): recorded by the teacher of that profile, so a realistic trial starts from a realistic
#: demonstration; in free space demonstrated with the teaching mode compliant in x too, along a 3-D path.
SHIPPED_DEMOS = {("ideal", False): "data/demos/teacher_demo",
                 ("realistic", False): "data/demos/teacher_demo_realistic",
                 ("realistic", True): "data/demos/teacher_demo_free_space_realistic"}
EXECUTORS = ("graph", "inprocess")
#: Parameters the runner or bringup sets per trial, and the config key that controls each.
RESERVED = {"logic.seed": "seeds", "logic.run_dir": "the runner", "logic.max_rollouts": "rollouts",
            "logic.reward_source": "reward", "logic.bag_path": "demo", "logic.resume": "the runner",
            "power.seed": "seeds", "power.state_file": "the runner", "fri_sim.seed": "seeds",
            "fri_sim.camera_enabled": "reward", "fri_sim.lock_step": "the runner",
            # trials run unattended in simulation: nobody answers an operator prompt
            "logic.scene": "the runner", "fri_sim.scene_services": "the runner", "logic.profile": "profile"}
KEYS = {"name", "case", "baseline", "description", "trials", "first_seed", "seeds", "rollouts", "reward",
        "demo", "trial_timeout", "set", "executor", "profile", "compare_vision", "free_space"}
NOT_INHERITED = {"name", "case", "baseline", "description", "extends"}
_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")
#: Wall time allowed per rollout when no trial_timeout is given, s (generous: a shared machine).
ROLLOUT_ALLOWANCE = 60.0
STARTUP_ALLOWANCE = 180.0


class ConfigError(ValueError):
    """An experiment configuration that cannot be run; the message names the problem."""


@dataclass(frozen=True)
class ExperimentConfig:
    """A validated experiment configuration (see the module docstring for the keys)."""

    name: str
    seeds: tuple[int, ...]
    rollouts: int
    reward: str
    demo: str
    overrides: dict = field(default_factory=dict)
    case: str | None = None
    baseline: str | None = None
    description: str = ""
    trial_timeout: float | None = None
    executor: str = "graph"
    profile: str = DEFAULT_PROFILE
    compare_vision: dict = field(default_factory=dict)
    free_space: bool = False

    def __post_init__(self) -> None:
        if self.compare_vision and (self.executor != "inprocess" or self.reward != "vision"):
            raise ConfigError(f"{self.name}: compare_vision needs the in-process executor and the vision "
                              f"reward (here: executor {self.executor}, reward {self.reward})")

    @property
    def trials(self) -> int:
        return len(self.seeds)

    @property
    def timeout(self) -> float:
        """Wall seconds a trial may take before it is stopped (resumable afterwards)."""
        return self.trial_timeout or STARTUP_ALLOWANCE + ROLLOUT_ALLOWANCE * self.rollouts

    def set_arguments(self) -> list[str]:
        """The profile and the overrides as bringup (and worker) arguments:
        ``["--profile", "realistic", "--free-space", "--set", "logic.n_best=8", ...]`` (no ``--profile``
        for ideal, no ``--free-space`` in the plane)."""
        args = [] if self.profile == DEFAULT_PROFILE else ["--profile", self.profile]
        if self.free_space:
            args.append("--free-space")
        for key, value in self.overrides.items():
            args += ["--set", f"{key}={json.dumps(value)}"]
        return args

    def compare_arguments(self) -> list[str]:
        """``compare_vision`` as worker arguments: ``["--compare-vision", "vision.kalman=false", ...]``."""
        return [a for key, value in self.compare_vision.items()
                for a in ("--compare-vision", f"vision.{key}={json.dumps(value)}")]

    def with_trials(self, n: int) -> ExperimentConfig:
        """The first ``n`` trials of this configuration."""
        if not 1 <= n <= len(self.seeds):
            raise ConfigError(f"{self.name}: --trials must be 1..{len(self.seeds)}, got {n}")
        return replace(self, seeds=self.seeds[:n])

    def with_rollouts(self, n: int) -> ExperimentConfig:
        if n < 1:
            raise ConfigError(f"{self.name}: rollouts must be >= 1, got {n}")
        return replace(self, rollouts=n)

    def with_executor(self, executor: str) -> ExperimentConfig:
        """The same trials run by ``executor`` (graph or inprocess)."""
        return replace(self, executor=_executor(executor, self.name))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["seeds"] = list(self.seeds)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> ExperimentConfig:
        """Inverse of :meth:`to_dict` (as stored in ``experiment.json``; one without ``executor``
        was run by the graph, the only executor then)."""
        return cls(**{**d, "seeds": tuple(d["seeds"])})


def _int(value, what: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{what} must be an integer >= {minimum}, got {value!r}")
    return value


def _executor(value, source: str) -> str:
    if value not in EXECUTORS:
        raise ConfigError(f"{source}: executor must be one of {list(EXECUTORS)}, got {value!r}")
    return value


def _overrides(raw) -> dict:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ConfigError(f"set must be a mapping of NODE.PARAM: value, got {type(raw).__name__}")
    overrides = {}
    for key, value in raw.items():
        node, dot, param = str(key).partition(".")
        if not dot or node not in NODES or not param:
            raise ConfigError(f"set: {key!r} is not NODE.PARAM with NODE one of {list(NODES)}"
                              f"{closest(node, NODES)}")
        if key in RESERVED:
            raise ConfigError(f"set: {key} is set by the runner; use {RESERVED[key]} instead")
        try:
            overrides[str(key)] = check_override(node, param, value, SCHEMAS)  # converted: 100 → 100.0
        except ParameterError as err:
            raise ConfigError(f"set: {err}") from None
    return overrides


def _compare_vision(raw, source: str) -> dict:
    """``compare_vision``: vision-node parameters of the second detector, checked as ``set`` is."""
    if raw is None:
        return {}
    if not isinstance(raw, dict) or not raw:
        raise ConfigError(f"{source}: compare_vision must be a mapping of vision parameters, got {raw!r}")
    try:
        return {str(k): check_override("vision", str(k), v, SCHEMAS) for k, v in raw.items()}
    except ParameterError as err:
        raise ConfigError(f"{source}: compare_vision: {err}") from None


def _seeds(raw: dict, trials: int, source: str) -> tuple[int, ...]:
    """The trials' seeds: an explicit list of ``trials`` distinct ones, or ``first_seed`` onwards."""
    if ("seeds" in raw) == ("first_seed" in raw):
        raise ConfigError(f"{source}: give exactly one of seeds (a list) or first_seed")
    if "first_seed" in raw:
        first = _int(raw["first_seed"], f"{source}: first_seed", 0)
        return tuple(range(first, first + trials))
    seeds = raw["seeds"]
    if not isinstance(seeds, list) or len(seeds) != trials:
        raise ConfigError(f"{source}: seeds must be a list of {trials} integers (one per trial), "
                          f"got {seeds!r}")
    seeds = tuple(_int(s, f"{source}: each seed", 0) for s in seeds)
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"{source}: seeds must be distinct, got {list(seeds)}")
    return seeds


def parse_config(raw, source: str = "config") -> ExperimentConfig:
    """Validate a configuration mapping; ``source`` names it in error messages."""
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: an experiment configuration must be a YAML mapping")
    unknown = set(raw) - KEYS
    if unknown:
        raise ConfigError(f"{source}: unknown keys {sorted(unknown)} (known: {sorted(KEYS)})")
    missing = {"name", "trials", "rollouts", "reward", "demo"} - set(raw)
    if missing:
        raise ConfigError(f"{source}: missing keys {sorted(missing)}")
    name = str(raw["name"])
    if not _NAME.match(name):
        raise ConfigError(f"{source}: name must be letters, digits, '_', '-' or '.', got {name!r}")
    seeds = _seeds(raw, _int(raw["trials"], f"{source}: trials", 1), source)
    rollouts = _int(raw["rollouts"], f"{source}: rollouts", 1)
    reward = raw["reward"]
    if reward not in REWARDS:
        raise ConfigError(f"{source}: reward must be one of {list(REWARDS)}, got {reward!r}")
    demo = raw["demo"]
    if not isinstance(demo, str) or not demo:
        raise ConfigError(f"{source}: demo must be 'shipped', a bag path, 'record' or 'synthetic', "
                          f"got {demo!r}")
    overrides = _overrides(raw.get("set"))
    if reward == "ground_truth" and overrides.get("logic.success_judge") != "ground_truth":
        raise ConfigError(f"{source}: reward ground_truth runs without the vision node, so success must be "
                          "judged from the simulator too: add 'logic.success_judge: ground_truth' under set")
    timeout = raw.get("trial_timeout")
    if timeout is not None and (isinstance(timeout, bool) or not isinstance(timeout, (int, float))
                                or timeout <= 0):
        raise ConfigError(f"{source}: trial_timeout must be a positive number of seconds, got {timeout!r}")
    case = raw.get("case")
    profile = raw.get("profile", DEFAULT_PROFILE)
    if profile not in profile_names():
        raise ConfigError(f"{source}: profile must be one of {list(profile_names())}, got {profile!r}"
                          f"{closest(str(profile), profile_names())}")
    free_space = raw.get("free_space", False)
    if not isinstance(free_space, bool):
        raise ConfigError(f"{source}: free_space must be true or false, got {free_space!r}")
    return ExperimentConfig(name=name, seeds=seeds, rollouts=rollouts, reward=reward, demo=demo,
                            compare_vision=_compare_vision(raw.get("compare_vision"), source),
                            overrides=overrides, case=None if case is None else str(case),
                            baseline=None if raw.get("baseline") is None else str(raw["baseline"]),
                            description=str(raw.get("description", "")).strip(),
                            trial_timeout=None if timeout is None else float(timeout),
                            executor=_executor(raw.get("executor", "graph"), source), profile=profile,
                            free_space=free_space)


def read_raw(path, _seen=()) -> dict:
    """The mapping of ``path`` with its ``extends`` chain applied (not yet validated)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"experiment configuration {path} does not exist")
    if path.resolve() in _seen:
        raise ConfigError(f"{path}: 'extends' loops back to itself")
    try:
        raw = yaml_values.load(path.read_text())
    except yaml.YAMLError as err:
        raise ConfigError(f"{path} is not valid YAML: {yaml_values.one_line(err)}") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: an experiment configuration must be a YAML mapping")
    if "extends" not in raw:
        return raw
    parent = read_raw(path.parent / str(raw["extends"]), (*_seen, path.resolve()))
    merged = {k: v for k, v in parent.items() if k not in NOT_INHERITED}
    if "seeds" in raw or "first_seed" in raw:
        merged.pop("seeds", None)
        merged.pop("first_seed", None)
    sets = [parent.get("set") or {}, raw.get("set") or {}]
    if not all(isinstance(x, dict) for x in sets):
        raise ConfigError(f"{path}: set must be a mapping of NODE.PARAM: value (here and in what it extends)")
    merged.update({k: v for k, v in raw.items() if k not in ("extends", "set")})
    merged["set"] = {**sets[0], **sets[1]}
    return merged


def load_config(path) -> ExperimentConfig:
    """Read and validate ``path``; :class:`ConfigError` (a ValueError) says what is wrong."""
    return parse_config(read_raw(path), str(path))


def resolve_demo(demo: str, repo: Path, profile: str = DEFAULT_PROFILE, free_space: bool = False
                 ) -> Path | str:
    """``record``/``synthetic`` as they are; ``shipped`` the bag of :data:`SHIPPED_DEMOS` for ``profile``
    and ``free_space``; a bag path made absolute against the repository and read (:class:`ConfigError`
    for a path that is not a demonstration bag)."""
    if demo in DEMO_MODES:
        return demo
    if demo == SHIPPED:
        shipped = [name for name, space in SHIPPED_DEMOS if space == free_space]
        if (profile, free_space) not in SHIPPED_DEMOS:
            raise ConfigError(f"no {'free-space ' if free_space else ''}demonstration is shipped for profile "
                              f"{profile!r} (shipped: {', '.join(shipped)}); give a bag path or 'record'")
        demo = SHIPPED_DEMOS[profile, free_space]
    path = Path(demo).expanduser()
    path = path if path.is_absolute() else repo / path
    if not path.exists():
        raise ConfigError(f"demonstration bag {path} does not exist (record one with "
                          "'python scripts/bringup.py --record-only' or use demo: record)")
    from bic_ros.demo_bag import DemoBagError, load_demo

    try:  # read now, so that a path that is no demonstration is refused before a trial starts
        load_demo(path)
    except DemoBagError as err:
        raise ConfigError(str(err)) from None
    return path
