"""The experiment report: ``REPORT.md`` with Tables 2 and 3, the safety table, the ablations and
Figures 28–36 as PNG files, from results directories written by ``scripts/run_experiment.py``.

Every measured number comes from the run directories, except Figure 33's, which
:func:`write_report` computes by replaying the learned DMP (:mod:`bic_ros.experiments.replay`)
and states as such; the thesis' numbers are quoted beside them and marked as the thesis'.
Experiments are labelled by name, with "(in process)" for the in-process executor's results;
Table 3 and the figures use the first results directory given of each case, and an ablation is
compared with the results of its baseline run by the same executor when those are given.
"""

from __future__ import annotations

import csv
from dataclasses import asdict
from pathlib import Path

import numpy as np

from bic_ros.demo_bag import load_demo
from bic_ros.experiments import figures, preflight_figure
from bic_ros.experiments.replay import check_replay_arguments, miss_statistics, replay_learned_dmp
from bic_ros.params.profiles import DEFAULT_PROFILE
from bic_ros.experiments.results import Experiment, TrialRun, experiment_repository
from bic_ros.experiments.stats import (MEASURED_DT, THESIS_P_VALUES, THESIS_TABLE2, THESIS_TABLE3,
                                       CrossingRow, SafetyRow, crossing_rows, learning_curve,
                                       peak_cartesian_acceleration, safety_rows, summarize_catches,
                                       summarize_safety, table2_row, thesis_tests,
                                       thesis_tests_from_thesis_numbers)
from bic_ros.kuka_fri_sim.model import JOINT_NAMES, TORQUE_LIMITS, VELOCITY_LIMITS, GameGeometry
from bic_ros.policy import PLANE_DOFS, BallInCupPolicy
from bic_ros.power import ExplorationNoise, median_variance

FIGURES = ("fig28_uncorrelated_noise.png", "fig29_correlated_noise_beta.png",
           "fig30_correlated_noise_gamma.png", "fig31_correlated_trajectories.png",
           "fig32_demo_learned_executed.png", "fig33_replay_misses.png", "fig34_learning_curves.png",
           "fig35_learned_trajectories.png", "fig36_trial_noise.png")



def _shown(path: Path, root: Path | None = None) -> str:
    """A path as the report shows it (a report is committed and read on other machines): relative
    to ``root`` (the experiment's repository, e.g. a ``git archive`` of the code that ran it) when
    inside it, else to the working directory when inside that."""
    for base in ([Path(root)] if root else []) + [Path.cwd()]:
        try:
            return str(Path(path).resolve().relative_to(base.resolve()))
        except ValueError:
            pass
    return str(path)


def _f(value, fmt: str = ".1f") -> str:
    return "–" if value is None else format(value, fmt)


def _p(value) -> str:
    return "–" if value is None else f"{value:.4g}"


def _example_trial(experiment: Experiment) -> TrialRun | None:
    """The first learned trial, else the trial with the most counted rollouts."""
    learned = [t for t in experiment.trials if t.verdict == "learned"]
    if learned:
        return learned[0]
    with_rollouts = [t for t in experiment.trials if t.counted]
    return max(with_rollouts, key=lambda t: len(t.counted)) if with_rollouts else None


def _wall(experiment: Experiment) -> tuple[float, int]:
    """Wall time of the runner's sessions and the rollouts executed."""
    wall = sum(s.get("wall_time", 0.0) for s in experiment.meta.get("sessions", []))
    return wall, sum(len(t.rollouts) for t in experiment.trials)


def write_report(paths, out_dir=None, *, n_replays: int = 20, ball_position_noise: float = 0.005) -> Path:
    """Write ``REPORT.md`` and ``figures/`` into ``out_dir`` (default ``<parent of the first>/report``)."""
    experiments = [Experiment.load(p) for p in paths]
    if not experiments:
        raise ValueError("no results directories given")
    check_replay_arguments(n_replays, ball_position_noise)  # the figures are written before the replays
    out = Path(out_dir) if out_dir else experiments[0].path.parent / "report"
    fig_dir = out / "figures"
    by_case = {}  # Table 3 and the figures: the first results directory given of each case
    for e in experiments:
        if e.case:
            by_case.setdefault(e.case, e)
    main = by_case.get("A", experiments[0])
    bag = main.demo_bag
    if bag is None or not bag.exists():
        raise ValueError(f"{main.path}: the demonstration bag {bag} of experiment.json is missing")
    trial_cfg = main.trials[0].trial if main.trials else {}
    demo = load_demo(bag)
    policy = BallInCupPolicy(demo, trial_cfg.get("n_kernels", 55),
                             perturbed=trial_cfg.get("perturbed", PLANE_DOFS))
    fig_dir.mkdir(parents=True, exist_ok=True)  # only once the inputs are known to be good
    lines = ["# bic_ros experiments: thesis chapter 6 in simulation", "",
             "Results: "
             + ", ".join(f"`{e.path}` ({e.label}, {len(e.trials)} trials)" for e in experiments), "",
             f"Demonstration: `{_shown(bag, main.repository)}` ({demo.t[-1]:.2f} s at {demo.rate_hz:.0f} Hz; "
             f"DMP τ = {policy.tau:.3f} s, {policy.n_kernels} kernels per DoF, {', '.join(policy.perturbed)} "
             f"perturbed: {policy.theta0.size} parameters).", ""]
    lines += _setup_section(experiments)
    lines += _table2_section(experiments, by_case)
    lines += _table3_section(by_case)
    lines += _learning_section(experiments, by_case, fig_dir)
    profile = trial_cfg.get("profile", DEFAULT_PROFILE)
    commanded, replays = replay_learned_dmp(demo, n_replays, ball_position_noise, policy.n_kernels,
                                            profile=profile, perturbed=policy.perturbed)
    lines += _replay_section(demo, policy, commanded, replays, fig_dir, ball_position_noise, profile)
    lines += _noise_section(main, policy, demo, fig_dir)
    lines += _trajectory_section(main, policy, demo, fig_dir)
    lines += _safety_section(experiments, out, replays[0].result)
    lines += _catch_section(experiments, out)
    lines += _ablation_section(experiments)
    lines += _wall_section(experiments)
    report = out / "REPORT.md"
    report.write_text("\n".join(lines) + "\n")
    return report


def _setup_section(experiments) -> list[str]:
    lines = ["## Setup", "",
             "| experiment | case | trials | rollout limit | reward | success judged by | noise | "
             "initial rollouts | j best | overrides |", "|---|---|---|---|---|---|---|---|---|---|"]
    for e in experiments:
        trial = e.trials[0].trial if e.trials else {}
        c = e.config
        overrides = ", ".join(f"{k}={v}" for k, v in c.get("overrides", {}).items()) or "–"
        lines.append(f"| {e.label} | {e.case or '–'} | {len(e.trials)} | {c['rollouts']} | {c['reward']} | "
                     f"{trial.get('success_judge', '?')} | {trial.get('noise', '?')} | "
                     f"{trial.get('initial_rollouts', '?')} | {trial.get('n_best', '?')} | {overrides} |")
    lines += ["", "A trial *converges* after 5 successes in a row and *fails* after 10 counted rollouts in a "
              "row outside the j best (thesis 6.3); rollouts in which vision lost the ball are discarded "
              "(not counted). A converged trial counts as **learned** only if the ball settled in the cup "
              "(simulator ground truth) in every rollout of its converging streak; otherwise its policy "
              "threw the ball in front of or behind the cup (`front_or_behind`).", ""]
    return lines


def _table2_section(experiments, by_case) -> list[str]:
    lines = ["## Table 2: performance of the learning", "",
             "| experiment | case | initial rollouts | learned / trials | mean rollouts to converge | "
             "mean rollouts after the first success | verdicts |", "|---|---|---|---|---|---|---|"]
    for e in experiments:
        row = table2_row(e)
        initial = e.trials[0].trial.get("initial_rollouts", "?") if e.trials else "?"
        verdicts = ", ".join(f"{k} {v}" for k, v in row.verdicts.items() if v)
        lines.append(f"| {e.label} | {e.case or '–'} | {initial} | {row.learned} / {row.trials} | "
                     f"{_f(row.mean_to_converge)} | {_f(row.mean_after_first)} | {verdicts or '–'} |")
    for case, (learned, trials, to_converge, after_first) in THESIS_TABLE2.items():
        lines.append(f"| thesis (KUKA LWR4+) | {case} | {11 if case == 'A' else 0} | {learned} / {trials} | "
                     f"{to_converge} | {after_first:g} | – |")
    lines += ["", "Rollouts are counted rollouts (1-based, initial rollouts included); 'to converge' ends "
              "with the fifth success in a row; means are over the learned trials.", ""]
    return lines


def _table3_section(by_case) -> list[str]:
    lines = ["## Table 3: case A against case B", ""]
    if not {"A", "B"} <= by_case.keys():
        return lines + ["Needs one results directory with `case: A` and one with `case: B`.", ""]
    tests = thesis_tests(by_case["A"], by_case["B"])
    check = thesis_tests_from_thesis_numbers()
    lines += ["| case | μ₀ ± σ₀ (policy learned, 0/1; n) | μ₁ ± σ₁ (rollouts to converge; n) | "
              "p, H_a: μ_A,0 > μ_B,0 | p, H_a: μ_A,1 > μ_B,1 | Fisher exact p, H_a: A learns more often |",
              "|---|---|---|---|---|---|"]
    for case, row, first in (("A", tests.a, True), ("B", tests.b, False)):
        lines.append(f"| {case} | {_f(row[0], '.2f')} ± {_f(row[1], '.2f')} ({row[2]}) | "
                     f"{_f(row[3])} ± {_f(row[4])} ({row[5]}) | "
                     + (f"{_p(tests.p_learned)} | {_p(tests.p_rollouts)} | {_p(tests.p_fisher)} |"
                        if first else "| | |"))
    for case, (m0, s0, m1, s1) in THESIS_TABLE3.items():
        lines.append(f"| thesis {case} | {m0} ± {s0} | {m1} ± {s1} | "
                     + (f"{THESIS_P_VALUES[0]} | {THESIS_P_VALUES[1]} | – |" if case == "A" else "| | |"))
    lines += ["", "Tests as in the thesis (6.3.1): front/behind trials left out, Student's two-sample t-test "
              "with pooled variance, one-sided, alternative 'case A greater' (the thesis' column headers "
              "name the null hypotheses). The Fisher exact test uses the learned / not learned counts of all "
              "finished trials.",
              f"Check of the method on the thesis' own data: its 12 of 13 vs 6 of 13 learned trials give "
              f"p = {check[0]:.6f} (thesis: {THESIS_P_VALUES[0]}, reproduced); its Table 3 rollout "
              f"statistics (79.9 ± 20.5, n = 12 vs 62.8 ± 10.6, n = 6) give p = {check[1]:.4f}, "
              f"not the thesis' {THESIS_P_VALUES[1]}: no one- or two-sided Student or Welch test gives that "
              f"at n = 12 and 6 "
              f"(a two-sided pooled test with n = 14 and 5 would).", ""]
    return lines


def _learning_section(experiments, by_case, fig_dir) -> list[str]:
    """One panel per experiment, the thesis' cases first."""
    shown = [by_case[c] for c in sorted(by_case)] + [e for e in experiments if not e.case]
    curves, notes = {}, []
    for e in shown:
        learned = [t for t in e.trials if t.verdict == "learned"]
        trials = learned or [t for t in e.trials if t.counted]
        which = f"{len(learned)} learned trials" if learned else f"all {len(trials)} trials (none learned)"
        curves[f"{e.label}: {which}"] = learning_curve(trials)
        mean = curves[f"{e.label}: {which}"][0]
        notes.append(f"{e.label}: mean reward {_f(mean[0] if len(mean) else None, '.3f')} at the first "
                     f"counted rollout, {_f(np.max(mean) if len(mean) else None, '.3f')} at best, "
                     f"over {which}.")
    figures.learning_curves(curves, fig_dir / FIGURES[6])
    return ["## Figure 34: learning curves", "", f"![learning curves](figures/{FIGURES[6]})", "",
            "Reward exp(−α d²) of each counted rollout, mean ± std over trials (spread drawn every third "
            "rollout; grey: trials still running at that rollout). " + " ".join(notes), ""]


def _replay_section(demo, policy, commanded, replays, fig_dir, noise, profile) -> list[str]:
    n_replays = len(replays)
    stats = miss_statistics(replays)
    figures.miss_distribution([r.miss for r in replays], fig_dir / FIGURES[5])
    figures.demo_learned_executed(demo, policy, commanded, replays[0].result, fig_dir / FIGURES[4])
    mean = stats["mean_abs_miss"]
    vector = "|(dx, dy)| " if "x" in policy.perturbed else ""
    return ["## Figure 33: the learned DMP replayed without exploration", "",
            f"![replay misses](figures/{FIGURES[5]})", "",
            f"Computed by this report: the DMP learned from the demonstration (θ₀, no noise) executed "
            f"{n_replays} times through the simulated LWR4+ (FRI, Cartesian impedance, pose-only commands, "
            f"1.5 s hold; the `{profile}` profile of the first trial). Apart from the profile's own draws, "
            f"the simulation is deterministic; what differs between replays is only the ball's "
            f"start: replay k hangs the ball with a horizontal offset drawn from "
            f"N(0, ({noise * 1000:g} mm)²) per axis with seed k. "
            f"{stats['crossed']} of {n_replays} replays brought the ball down through the rim height, "
            f"{stats['in_cup']} ended in the cup; mean |miss| {vector}"
            f"{_f(None if mean is None else mean * 100)} cm "
            f"(min {_f(None if mean is None else stats['min_abs_miss'] * 100)}, max "
            f"{_f(None if mean is None else stats['max_abs_miss'] * 100)}). Thesis: 24.5 cm mean over 20 "
            "real replays.", ""]


def _noise_section(main, policy, demo, fig_dir) -> list[str]:
    trial = main.trials[0].trial if main.trials else {}
    k = policy.n_kernels
    try:
        diagonal = ExplorationNoise.diagonal(k, median_variance(policy.weights))
    except ValueError as undefined:  # a DoF's median weight exactly 0 (a demonstration may have one)
        diagonal, uncorrelated = None, f"Uncorrelated (6.2.1) not drawn: {undefined}."
    gamma = trial.get("gamma") if trial.get("noise", "correlated") == "correlated" else None
    correlated = ExplorationNoise.correlated(k, gamma or [1.0] * len(policy.perturbed),
                                             beta_mode=trial.get("beta_mode", "shrink"))

    def per_dof(values) -> str:
        return ", ".join(f"{d} {v:.3g}" for d, v in zip(policy.perturbed, values, strict=True))

    if diagonal is not None:
        figures.noise_and_trajectories(policy, demo, diagonal, fig_dir / FIGURES[0], title="uncorrelated",
                                       display_scale=10.0)
        uncorrelated = (f"Uncorrelated (6.2.1): Σ_d = |median w_d| · I, std per weight "
                        f"{per_dof(np.sqrt(diagonal.gamma))}, drawn × 10 in Figure 28 as the thesis did.")
    figures.correlated_samples(k, fig_dir / FIGURES[1])
    figures.scaled_samples(correlated, fig_dir / FIGURES[2], dof_names=policy.perturbed)
    figures.noise_and_trajectories(policy, demo, correlated, fig_dir / FIGURES[3], title="correlated",
                                   n_paths=20)
    example = _example_trial(main)
    if example is not None:
        figures.trial_noise(example.rollouts, k, fig_dir / FIGURES[8], dof_names=policy.perturbed)
    largest_std = np.sqrt(correlated.scale(1.0))  # R⁻¹ has max diag 1
    lines = ["## Figures 28–31 and 36: exploration noise", "",
             *([f"![uncorrelated](figures/{FIGURES[0]})"] if diagonal is not None else []),
             f"![correlated, beta](figures/{FIGURES[1]})", f"![correlated, gamma](figures/{FIGURES[2]})",
             f"![correlated trajectories](figures/{FIGURES[3]})", "",
             f"{uncorrelated} Correlated (eqs 37–41): "
             f"Σ_d = γ_d R⁻¹/β with R⁻¹ normalised to max diag 1, γ from `trial.json` of {main.label} "
             + (f"({', '.join(f'{g:.4g}' for g in gamma)}: largest std {per_dof(largest_std)})"
                if gamma else "(not correlated: γ = 1 shown)")
             + "; Figure 29 shows β = 1 and 100 on γ = 1. Samples drawn with seed 0."]
    if example is not None:
        lines += ["", f"![trial noise](figures/{FIGURES[8]})", "",
                  f"Figure 36: the noise trial seed {example.seed} of {main.label} ({example.verdict}) "
                  "sampled at rollouts 1, 11, 21 and 31 (those it reached), with the β in force."]
    return lines + [""]


def _trajectory_section(main, policy, demo, fig_dir) -> list[str]:
    lines = ["## Figures 32 and 35: demonstrated, learned and executed trajectories", "",
             f"![demo, DMP, executed](figures/{FIGURES[4]})", "",
             "Figure 32: the demonstration (bag), the DMP's commanded trajectory and the pose measured while "
             "executing it (replay 0 of Figure 33)."]
    example = _example_trial(main)
    if example is not None and example.final_theta is not None:
        first, last = example.rollouts[0], example.rollouts[-1]
        figures.learned_trajectories(demo, policy, first, last, example.final_theta, fig_dir / FIGURES[7])
        lines += ["", f"![learned trajectories](figures/{FIGURES[7]})", "",
                  f"Figure 35: trial seed {example.seed} of {main.label}: commanded y/z at rollout 1 "
                  f"(θ₀ + ε) and with the final θ (after {len(example.updates)} updates), measured in "
                  f"rollout 1 and rollout {last['rollout_id'] + 1}. Measured poses are drawn at their stamps "
                  "(`measured_t`, from the first measured pose of the stream), so the FRI handshake, which "
                  "holds the first pose for about 0.1 s, comes before the first commanded pose. "
                  "Records written before `measured_t` was kept are drawn at 50 Hz from the request of "
                  "command mode."]
    return lines + [""]


def _catch_section(experiments, out) -> list[str]:
    """The judge's successes against the ground truth, and every rollout's crossing in ``crossings.csv``."""
    inner = GameGeometry().cup_inner_radius
    rows: list[CrossingRow] = []
    lines = ["## Successes against the ground truth", "",
             "| experiment | successes (by the trial's judge) | ball settled in the cup | "
             f"crossed beside the cup in x (\\|x miss\\| > {inner * 100:.2f} cm) | "
             "came down through the opening, not kept (bounced out, hit the rim) | x not recorded |",
             "|---|---|---|---|---|---|"]
    for e in experiments:
        mine = crossing_rows(e)
        rows += mine
        s = summarize_catches(e.label, mine, inner)
        lines.append(f"| {s.experiment} | {s.successes} | {s.in_cup} | {s.beside_in_x} | {s.not_kept} | "
                     f"{s.unknown_x} |")
    with open(out / "crossings.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(CrossingRow.__dataclass_fields__))
        writer.writeheader()
        writer.writerows(asdict(r) for r in rows)
    return lines + ["", "The x miss is the ball's offset from the rim centre along world x, the camera's "
                    "line of sight, at the first downward crossing of the rim height (simulator ground "
                    "truth); the reward sees only y. A `front_or_behind` trial (above) is one whose "
                    "converging streak holds a success of either of the last two kinds. Every executed "
                    "rollout's crossing: `crossings.csv`.", ""]


def _safety_section(experiments, out, reference) -> list[str]:
    """``reference``: the replayed DMP's :class:`RolloutResult`, the demonstration's safety figures."""
    rows: list[SafetyRow] = []
    summaries = []
    for e in experiments:
        mine = safety_rows(e)
        rows += mine
        noise = e.trials[0].trial.get("noise", "?") if e.trials else "?"
        summaries.append(summarize_safety(e.label, noise, mine))
    with open(out / "safety_rollouts.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(SafetyRow.__dataclass_fields__))
        writer.writeheader()
        writer.writerows(asdict(r) for r in rows)
    step = max(1, round(MEASURED_DT / (reference.times[1] - reference.times[0])))
    ref_acc = peak_cartesian_acceleration(reference.positions[::step, 1:3])
    limits = ", ".join(f"{n} {np.rad2deg(v):.0f}°/s / {t:.0f} Nm" for n, v, t in
                       zip(JOINT_NAMES, VELOCITY_LIMITS, TORQUE_LIMITS, strict=True))
    lines = ["## Safety of the executed rollouts", "",
             "| experiment | noise | rollouts | rejected samples (pre-flight, scaled back) "
             "| peak joint speed / limit: median, p95, max | > 1 | "
             "peak joint torque / limit: median, p95, max | > 1 | "
             "peak Cartesian acceleration (m/s²): median, p95, max "
             "| KRC safety stops | FRI aborts | not executed in full | cut by the FRI link and repeated |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in summaries:
        lines.append(f"| {s.experiment} | {s.noise} | {s.rollouts} | {_f(s.rejected, 'd')} | "
                     f"{', '.join(_f(v, '.2f') for v in s.speed)} | "
                     f"{s.over_speed} | {', '.join(_f(v, '.2f') for v in s.torque)} | {s.over_torque} | "
                     f"{', '.join(_f(v, '.1f') for v in s.acceleration)} | {s.stops} | {s.fri_aborts} | "
                     f"{s.short} | {s.repeated} |")
    lines.append(f"| replayed DMP (Figure 33, replay 0) | none | 1 | "
                 f"| {float(np.max(reference.peak_joint_speed_ratio)):.2f} "
                 f"| | {float(np.max(reference.peak_joint_torque_ratio)):.2f} | | {_f(ref_acc)} | | | | |")
    lines += ["", f"Ratios are the largest |q̇| / rated speed and |τ| / rated torque of any joint over the "
              f"rollout, checked every 1 ms by the simulated KRC (LWR4+ limits: {limits}). The Cartesian "
              f"acceleration is the peak |(ÿ, z̈)| of the measured TCP path (50 Hz, central second "
              f"differences); the LWR4+ has no rated Cartesian acceleration, so the replayed demonstration's "
              f"is the reference. KRC safety stops: a limit exceeded persistently (the arm is braked; the "
              f"rollout earns 0). FRI aborts: command mode lost for another reason (in lock-step a remote "
              f"silent for lock_step_timeout, in real time an unacceptable communication quality); "
              f"the logic node now repeats such a rollout (same noise) and counts the attempt under "
              f"'repeated', so FRI aborts appear only in runs made before that. Not executed in full: "
              f"neither, yet fewer than half the usual measured poses. Stops, aborts and short rollouts are "
              f"counted rollouts with reward 0 unless vision lost the ball. "
              f"Rejected samples: sampled θ + ε that the pre-flight check (`bic_ros.learning.preflight`) "
              f"predicted over its limit and scaled back towards θ before the robot moved ('–': run "
              f"without the check)."]
    checked = [s for s in summaries if s.worst_under_prediction is not None]
    limits = {t.trial.get("preflight_limit") for e in experiments for t in e.trials} - {None}
    figure = preflight_figure.predicted_vs_executed(
        rows, out / "figures" / preflight_figure.FIGURE, limit=limits.pop() if len(limits) == 1 else None)
    if figure is not None:
        lines += ["", "Worst under-prediction of the executed peak joint speed ratio by the pre-flight twin "
                  "(executed − predicted): "
                  + ", ".join(f"{s.experiment} {s.worst_under_prediction:+.4f}" for s in checked)
                  + f"; every checked rollout: `figures/{preflight_figure.FIGURE}`."]
    return lines + ["", "Every rollout: `safety_rollouts.csv`.", ""]


def _ablation_section(experiments) -> list[str]:
    ablations = [e for e in experiments if e.config.get("baseline")]
    lines = ["## Ablations", ""]
    if not ablations:
        return lines + ["No ablation results given.", ""]
    for e in ablations:
        row = table2_row(e)
        safety = summarize_safety(e.label, "", safety_rows(e))
        text = (f"- **{e.label}** ({e.config.get('description') or 'no description'}): "
                f"learned {row.learned}/{row.trials}, {_f(row.mean_to_converge)} rollouts to converge, "
                f"{_f(row.mean_after_first)} after the first success, "
                f"peak joint speed ratio max {_f(safety.speed[2], '.2f')}, {safety.stops} KRC safety stops")
        base = _baseline(e, experiments)
        if base is not None:
            same = base.restricted_to(t.seed for t in e.trials)
            b = table2_row(same)
            bs = summarize_safety(base.label, "", safety_rows(same))
            text += (f"; baseline {base.label} on the same seeds: {b.learned}/{b.trials}, "
                     f"{_f(b.mean_to_converge)}, {_f(b.mean_after_first)}, {_f(bs.speed[2], '.2f')}, "
                     f"{bs.stops}")
            learns, slower = thesis_tests(same, e), thesis_tests(e, same)  # Table 3's tests, one-sided
            text += (f"; Table 3's tests against it: p = {_p(learns.p_learned)} that the baseline learns "
                     f"more often (Fisher exact p = {_p(learns.p_fisher)}), p = {_p(slower.p_rollouts)} "
                     f"that the ablation needs more rollouts to converge")
        else:
            text += f"; baseline {e.config['baseline']} not among the results given"
        lines.append(text + ".")
    return lines + [""]


def _baseline(experiment: Experiment, experiments) -> Experiment | None:
    """The results of ``experiment``'s baseline, run by the same executor if both are given."""
    candidates = [e for e in experiments if e.name == experiment.config["baseline"]]
    same = [e for e in candidates if e.executor == experiment.executor]
    return (same or candidates or [None])[0]


def _code(session: dict) -> str:
    git = session.get("git")
    if not git or not git.get("commit"):
        return "not recorded"
    if git.get("archive"):
        return f"{git['commit'][:8]} (git archive)"
    modified = git.get("modified_files") or []
    return f"{git['commit'][:8]}" + (f" + {len(modified)} modified files" if modified else "")


def _pool(session: dict) -> tuple[str, ...]:
    """The experiments a runner session ran from one queue (more than one: they shared the cores)."""
    return tuple(session.get("pool", ()))


def _rendering_floor(sessions) -> float:
    """Seconds the runner sessions' Kinect rendering alone needs on their cores (render CPU / jobs)."""
    return sum(s.get("render_cpu", 0.0) / max(s.get("jobs", 1), 1) for s in sessions)


def _wall_section(experiments) -> list[str]:
    lines = ["## Wall time", "",
             "| experiment | sessions | jobs | wall time | rollouts executed | rollouts per minute "
             "| code | executor | wall / rendering floor |", "|---|---|---|---|---|---|---|---|---|"]
    pools: dict[tuple, dict] = {}
    for e in experiments:
        wall, rollouts = _wall(e)
        sessions = e.meta.get("sessions", [])
        pooled = [s for s in sessions if len(_pool(s)) > 1]
        for s in pooled:
            pool = pools.setdefault((_pool(s), s.get("started")),
                                    {"wall": s.get("wall_time", 0.0), "rollouts": 0, "floor": 0.0,
                                     "complete": True})
            pool["rollouts"] += rollouts
            pool["floor"] += _rendering_floor([s])
            pool["complete"] &= len(sessions) == 1  # the experiment ran only in this pool
        rate = rollouts / wall * 60 if wall > 0 and not pooled else None
        jobs = ", ".join(sorted({str(s.get("jobs", "?")) for s in sessions})) or "–"
        code = "; ".join(sorted({_code(s) for s in sessions})) or "–"
        shown = f"{wall / 60:.1f} min" if not pooled else "pool: " + ", ".join(
            f"last trial done after {s['finished_after'] / 60:.1f} min" if "finished_after" in s
            else "in a pool"
            for s in pooled)
        floor = _rendering_floor(sessions)
        ratio = wall / floor if floor and not pooled else None
        lines.append(f"| {e.label} | {len(sessions)} | {jobs} | {shown} | {rollouts} | {_f(rate)} | {code} | "
                     f"{e.executor} | {_f(ratio, '.2f')} |")
    lines += ["", "Wall time is the runner's (all trials, in parallel as run); rollouts include discarded "
                  "ones and evaluations. Code: the commit of each session and how many tracked files "
                  "differed from it when the session started. Rendering floor: the CPU time the in-process "
                  "executor spent rendering the Kinect frames, divided by the jobs (measured in the same "
                  "run; the graph's trials do not measure it).", ""]
    if pools:
        lines += ["Experiments run from one queue share the cores, so only the pool has a wall time:", "",
                  "| pool | started | wall time | rollouts executed | rollouts per minute "
                  "| wall / rendering floor |",
                  "|---|---|---|---|---|---|"]
        for (names, started), pool in pools.items():
            rollouts = pool["rollouts"] if pool["complete"] else None
            rate = rollouts / pool["wall"] * 60 if rollouts and pool["wall"] > 0 else None
            ratio = pool["wall"] / pool["floor"] if pool["floor"] else None
            lines.append(f"| {' + '.join(names)} | {started} | {pool['wall'] / 60:.1f} min | "
                         f"{rollouts if rollouts is not None else '–'} | {_f(rate)} | {_f(ratio, '.2f')} |")
        lines.append("")
    return lines


# -- one run ------------------------------------------------------------------------------------------
RUN_PLOTS = ("learning_curve.png", "paths.png")


def is_run_dir(path) -> bool:
    """A trial's run directory (bringup's or an experiment's ``trial_<seed>/``), not a results directory."""
    path = Path(path)
    return (path / "trial.json").is_file() and not (path / "experiment.json").is_file()


def write_run_plots(run_dir, out_dir=None) -> list[Path]:
    """``learning_curve.png`` and ``paths.png`` of one trial into ``out_dir`` (default: the run directory).

    Only reads the run's records; each PNG is written whole (a failure leaves the records as they
    were). The demonstrated path needs the trial's bag: without it ``paths.png`` is left out.
    """
    run = TrialRun.load(run_dir)
    out = Path(out_dir) if out_dir else run.path
    if not run.rollouts:
        return []
    title = f"{run.path.name}: " + (run.summary["outcome"] if run.summary else "not finished")
    written = [figures.run_learning_curve(run.rollouts, run.updates, out / RUN_PLOTS[0], title=title)]
    bag = Path(run.trial.get("bag_path", ""))
    if bag.exists():
        demo = load_demo(bag)
        policy = BallInCupPolicy(demo, run.trial.get("n_kernels", 55),
                                 perturbed=run.trial.get("perturbed", PLANE_DOFS))
        written.append(figures.run_paths(demo, policy, run.rollouts[0], run.rollouts[-1], out / RUN_PLOTS[1]))
    return written


def plot_run(run_dir) -> str:
    """:func:`write_run_plots` at the end of a trial (bringup, the in-process worker): returns the line
    to show. A plot must never cost the trial its records: any failure is that one line."""
    if not (Path(run_dir) / "rollouts.jsonl").exists():
        return ""
    try:
        plots = write_run_plots(run_dir)
    except Exception as err:  # noqa: BLE001 - the records are written; only a picture is missing
        return f"plots of the run not written: {type(err).__name__}: {err}"
    return f"plots: {', '.join(p.name for p in plots)}" if plots else ""


def write_run_report(run_dir, out_dir=None) -> Path:
    """``REPORT.md`` of one trial (its settings, outcome and the two plots) in ``out_dir``
    (default ``<run dir>/report``)."""
    run = TrialRun.load(run_dir)
    out = Path(out_dir) if out_dir else run.path / "report"
    out.mkdir(parents=True, exist_ok=True)
    plots = write_run_plots(run.path, out)
    rewards = run.rewards
    lines = [f"# bic_ros trial `{run.path.name}`", "",
             f"Seed {run.seed}, reward from {run.trial.get('reward_source')}, "
             f"{run.trial.get('n_kernels')} kernels, "
             f"demonstration `{_shown(run.trial.get('bag_path', ''), experiment_repository(run.path))}`.",
             "",
             "| outcome | rollouts (counted) | first success | converged at | best reward | final β |",
             "|---|---|---|---|---|---|",
             f"| {run.summary['outcome'] if run.summary else 'not finished'} | {len(run.rollouts)} "
             f"({len(run.counted)}) | {_f(run.first_success, 'd')} | {_f(run.converged_at, 'd')} | "
             f"{_f(float(np.max(rewards)) if len(rewards) else None, '.3f')} | "
             f"{_f(run.rollouts[-1]['beta'] if run.rollouts else None, '.3g')} |", ""]
    lines += [f"![{p.stem}]({p.name})" for p in plots]
    report = out / "REPORT.md"
    report.write_text("\n".join(lines) + "\n")
    return report
