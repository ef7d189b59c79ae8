"""A trial set up from the nodes' parameters, the same way for the node graph and in process.

The node graph reads its parameters per node (``bic_ros.params.nodes``); this module turns those
values into what the learning core needs: the simulator's :class:`SimConfig`, the DMP policy,
the task, the trial rules, the search settings and the journal header. The exploration noise is
the policy search's (the PoWER node's parameters): the header's ``noise``, ``beta_mode`` and
``gamma`` come from the search (``PolicySearch.trial_settings``, or the PoWER node's init result).
The logic node builds its session with :func:`trial_setup`; :func:`run_inprocess_trial` builds
the same trial around an :class:`~bic_ros.learning.inprocess.InProcessExecutor`, so a seed gives
the graph's journal (ground-truth reward: bit for bit).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path


from bic_ros.demo_bag import load_demo
from bic_ros.learning.inprocess import InProcessExecutor
from bic_ros.learning.journal import TRIAL_FILE, JournalWriter, check_resumable, refuse_existing_trial
from bic_ros.learning.preflight import ArmTwin, PreflightCheck
from bic_ros.learning.session import LearningSession, LocalSearch, SessionSettings, held_path
from bic_ros.learning.task import BallInCupTask
from bic_ros.params import CONFIG_DIR, SCHEMAS, load_config_dir
from bic_ros.params.nodes import detector_params, sim_config
from bic_ros.params.free_space import with_free_space
from bic_ros.params.profiles import DEFAULT_PROFILE, load_profile
from bic_ros.policy import BallInCupPolicy
from bic_ros.power.search import PolicySearch, SearchSettings
from bic_ros.power.trial import TrialProgress


def node_values(node: str, *layers: Mapping | None) -> dict:
    """A node's parameter values: its schema's defaults, the shipped configuration, then ``layers``
    (checked overrides such as ``--set``), later ones winning."""
    values = SCHEMAS[node].defaults()
    values.update(load_config_dir(CONFIG_DIR, {node: SCHEMAS[node]})[node])
    for layer in layers:
        values.update(layer or {})
    return values


@dataclass(frozen=True)
class TrialSetup:
    """Everything of a trial that the logic node's parameters decide."""

    policy: BallInCupPolicy
    task: BallInCupTask
    progress: TrialProgress
    settings: SessionSettings
    header: dict
    preflight: PreflightCheck | None = None


def trial_setup(values: Mapping) -> TrialSetup:
    """Learn the DMP from ``values["bag_path"]`` and set the trial up (``ValueError`` names a problem;
    :class:`~bic_ros.learning.preflight.UnsafePolicy`, one, when θ₀ is predicted over the KRC limits)."""
    if not values["bag_path"]:
        raise ValueError("parameter bag_path is empty: pass the demonstration bag")
    perturbed = list(values["perturbed_dofs"])
    if len(set(perturbed)) != len(perturbed):
        raise ValueError(f"perturbed_dofs must not repeat a DoF, got {perturbed}")
    demo = load_demo(values["bag_path"])  # DemoBagError (a ValueError) names the problem
    policy = BallInCupPolicy(demo, values["n_kernels"], alpha_z=values["alpha_z"],
                             alpha_x=values["alpha_x"] or None, width_scale=values["width_scale"] or None,
                             perturbed=perturbed, orientation=values["orientation"])
    task = BallInCupTask(values["reward_source"], values["success_judge"], values["reward_alpha"],
                         values["miss_axes"])
    if not values.get("scene", True) and task.needs_ground_truth:
        raise ValueError("reward_source and success_judge must be 'vision' without the simulator's scene "
                         "services (scene:=false): a real robot has no ground truth")
    progress = TrialProgress(values["success_streak"], values["failure_window"], values["max_rollouts"])
    settings = SessionSettings(hold_time=values["hold_time"], evaluate_every=values["evaluate_every"])
    header = {"bag_path": str(Path(values["bag_path"]).resolve()), "seed": values["seed"],
              "n_kernels": values["n_kernels"], "perturbed": perturbed,
              "n_best": values["n_best"], "initial_rollouts": values["initial_rollouts"],
              "reward_source": values["reward_source"], "success_judge": values["success_judge"],
              "miss_axes": values["miss_axes"], "tau": policy.tau,
              "max_rollouts": values["max_rollouts"], "profile": values["profile"],
              "preflight_limit": values["preflight_limit"] if values["preflight"] else None}
    return TrialSetup(policy, task, progress, settings, header, preflight_check(values, policy, settings))


def preflight_check(values: Mapping, policy: BallInCupPolicy, settings: SessionSettings
                    ) -> PreflightCheck | None:
    """The pre-flight check of the logic parameters ``preflight*`` on the nominal arm, θ₀ checked."""
    if not values["preflight"]:
        return None
    twin = ArmTwin()
    check = PreflightCheck(
        twin, policy.theta0, lambda theta: held_path(policy, theta, twin.cycle_time, settings.hold_time),
        limit=values["preflight_limit"])
    check.check_theta0()
    return check


def search_settings(power: Mapping, logic: Mapping) -> SearchSettings:
    """The PoWER node's settings, with j and the initial rollouts the logic node sends at init."""
    return SearchSettings.from_values(power, n_best=logic["n_best"], n_initial=logic["initial_rollouts"])


def resumed_journal(run_dir: Path, resume: bool, settings: Mapping, warn: Callable[[str], None]
                    ) -> tuple[JournalWriter | None, list[dict]]:
    """The journal to continue and its records, or ``(None, [])`` for a new trial.

    Refused with one line before anything moves: a new trial in a directory that holds one, a
    resume with other ``settings`` than its ``trial.json`` (``check_resumable``), a damaged journal.
    The journal of a new trial is created once the policy search has given its settings
    (``LearningSession(new_journal=...)``).
    """
    if not (resume and (run_dir / TRIAL_FILE).exists()):
        refuse_existing_trial(run_dir)
        return None, []
    check_resumable(run_dir, settings)
    journal, _, records = JournalWriter.resume(run_dir, warn=warn)
    return journal, records


def run_inprocess_trial(run_dir: Path, bag: Path, overrides: Mapping[str, Mapping] | None = None, *,
                        seed: int = 0, reward: str = "vision", max_rollouts: int = 150, resume: bool = False,
                        profile: str = DEFAULT_PROFILE, free_space: bool = False,
                        compare_vision: Mapping | None = None,
                        log: Callable[[str, str], None] = lambda level, text: None,
                        on_record: Callable | None = None) -> dict:
    """One trial as ``scripts/bringup.py --demo BAG`` runs it, with the in-process executor.

    ``overrides`` are checked ``{node: {param: value}}`` (as ``--set`` gives them); ``seed``,
    ``reward``, ``max_rollouts``, ``profile`` and ``free_space`` are bringup's options (the profile's
    and free space's values lie under ``overrides``, as in the graph). ``compare_vision``: vision
    parameters laid over the
    trial's for a second detector that measures the same frames (recorded in each rollout's vision
    outcome under ``compared``; never the reward). Returns the trial's summary.
    """
    overrides = overrides or {}
    layer = load_profile(profile, SCHEMAS)  # ParameterError names an unknown profile
    if free_space:
        layer = with_free_space(layer, profile, SCHEMAS)
    run_dir = Path(run_dir)
    logic = node_values("logic", layer.get("logic"), overrides.get("logic"), {
        "bag_path": str(bag), "run_dir": str(run_dir), "seed": seed, "max_rollouts": max_rollouts,
        "reward_source": reward, "resume": resume, "profile": profile,
        **({"success_judge": "ground_truth"} if reward == "ground_truth" else {})})
    power = node_values("power", layer.get("power"), overrides.get("power"), {"seed": seed})
    fri_sim = node_values("fri_sim", layer.get("fri_sim"), overrides.get("fri_sim"),
                          {"seed": seed, "camera_enabled": reward == "vision"})
    vision = node_values("vision", layer.get("vision"), overrides.get("vision"))
    setup = trial_setup(logic)
    policy_search = PolicySearch.build(search_settings(power, logic), setup.policy.weights)
    header = {**setup.header, **policy_search.trial_settings}
    journal, records = resumed_journal(run_dir, resume, header, lambda text: log("warning", text))
    search = LocalSearch(policy_search, run_dir / "power_state.npz")
    compared = detector_params({**vision, **compare_vision}) if compare_vision else None
    executor = InProcessExecutor(sim_config(fri_sim), detector_params(vision), vision["in_cup_frames"],
                                 compared_vision=compared, fused=vision["fused"])
    try:
        session = LearningSession(setup.policy, setup.task, executor, search, journal, setup.progress,
                                  setup.settings, records=records, log=log, on_record=on_record,
                                  new_journal=lambda trial_settings: JournalWriter.create(run_dir, header),
                                  preflight=setup.preflight)
        return session.run()
    finally:
        executor.close()
