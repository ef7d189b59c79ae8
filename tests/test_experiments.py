"""Experiments (bic_ros.experiments, scripts/run_experiment.py, scripts/report.py).

The statistics are checked on fabricated run directories whose answers are known in closed form
(Table 2 means, the thesis' own Table 3 p-value, exact hypergeometric tails); the report is
rendered end to end on a tiny fabricated results set; the runner runs one real graph trial of two
rollouts on the synthetic demonstration with the ground-truth reward, then resumes it, and the
same trial in process gives the graph's journal; two in-process trials write what the report reads.
"""

import json
import math
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import stats

from bic_ros.demo_bag import load_demo
from bic_ros.experiments.config import ConfigError, load_config, parse_config, resolve_demo
from bic_ros.experiments import runner
from bic_ros.experiments.report import FIGURES, write_report
from bic_ros.experiments.results import Experiment, TrialRun
from bic_ros.experiments.stats import (SafetyRow, learning_curve, measured_dt, one_sided_t,
                                       peak_cartesian_acceleration, summarize_safety, table2_row,
                                       thesis_tests, thesis_tests_from_thesis_numbers)
from bic_ros.experiments.synthetic_demo import write_swing_demo
from bic_ros.learning.journal import read_records, read_trial, without_wall_clock
from bic_ros.policy import BallInCupPolicy

REPO = Path(__file__).resolve().parents[1]
GOOD = {"name": "x", "trials": 2, "first_seed": 5, "rollouts": 10, "reward": "vision", "demo": "record"}


# -- configuration ----------------------------------------------------------------------------------

def test_config_expands_first_seed_and_turns_overrides_into_bringup_arguments():
    c = parse_config({**GOOD, "set": {"logic.initial_rollouts": 11, "power.gamma_factors": [0.03, 0.04],
                                      "power.noise": "diagonal"}})
    assert c.seeds == (5, 6) and c.trials == 2
    args = c.set_arguments()
    assert args[::2] == ["--set"] * 3
    # bringup reads each value with yaml.safe_load: the round trip must give the original value
    parsed = {a.partition("=")[0]: yaml.safe_load(a.partition("=")[2]) for a in args[1::2]}
    assert parsed == {"logic.initial_rollouts": 11, "power.gamma_factors": [0.03, 0.04],
                      "power.noise": "diagonal"}
    assert c.with_trials(1).seeds == (5,)


@pytest.mark.parametrize("change, message", [
    ({"reward": "camera"}, "reward must be one of"),
    ({"trials": 0}, "trials must be an integer >= 1"),
    ({"seeds": [1, 2]}, "exactly one of seeds"),
    ({"first_seed": None, "seeds": [1]}, "seeds must be a list of 2"),
    ({"first_seed": None, "seeds": [3, 3]}, "seeds must be distinct"),
    ({"rollouts": 2.5}, "rollouts must be an integer"),
    ({"colour": "red"}, "unknown keys"),
    ({"set": {"logic.seed": 3}}, "set by the runner; use seeds"),
    ({"set": {"logic.scene": False}}, "logic.scene is set by the runner"),
    ({"set": {"teacher.tremor_std": 0.0}}, "is not NODE.PARAM"),
    ({"set": {"noise": "diagonal"}}, "is not NODE.PARAM"),
    ({"set": {"power.gamma_factors": {"y": 1}}}, "power.gamma_factors = {.y.: 1}: expected a double array"),
    ({"reward": "ground_truth"}, "logic.success_judge: ground_truth"),
    ({"name": "a b"}, "name must be"),
    ({"trial_timeout": -1}, "trial_timeout must be a positive"),
    ({"executor": "threads"}, "executor must be one of .'graph', 'inprocess'."),
])
def test_bad_config_is_refused_with_a_message_naming_the_problem(change, message):
    raw = {k: v for k, v in {**GOOD, **change}.items() if v is not None}
    with pytest.raises(ConfigError, match=message):
        parse_config(raw)


def test_missing_keys_bad_yaml_and_missing_file_are_clear_errors(tmp_path):
    with pytest.raises(ConfigError, match=r"missing keys \['demo', 'rollouts'\]"):
        parse_config({k: v for k, v in GOOD.items() if k not in ("demo", "rollouts")})
    (tmp_path / "bad.yaml").write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(tmp_path / "bad.yaml")
    (tmp_path / "list.yaml").write_text("- 1\n")
    with pytest.raises(ConfigError, match="must be a YAML mapping"):
        load_config(tmp_path / "list.yaml")
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nothing.yaml")


def test_extends_inherits_settings_but_not_identity_and_merges_overrides(tmp_path):
    (tmp_path / "base.yaml").write_text(yaml.safe_dump({**GOOD, "name": "base", "case": "A",
                                                        "set": {"logic.initial_rollouts": 11,
                                                                "logic.n_best": 8}}))
    (tmp_path / "child.yaml").write_text(yaml.safe_dump({"extends": "base.yaml", "name": "child",
                                                         "seeds": [7, 9],
                                                         "set": {"logic.initial_rollouts": 0}}))
    c = load_config(tmp_path / "child.yaml")
    assert (c.name, c.case, c.seeds, c.rollouts) == ("child", None, (7, 9), 10)
    assert c.overrides == {"logic.initial_rollouts": 0, "logic.n_best": 8}
    (tmp_path / "loop.yaml").write_text(yaml.safe_dump({"extends": "loop.yaml", "name": "loop"}))
    with pytest.raises(ConfigError, match="loops back"):
        load_config(tmp_path / "loop.yaml")


def test_the_shipped_configurations_load_and_differ_from_case_a_only_where_they_say():
    configs = {c.name: c for c in map(load_config, sorted((REPO / "config" / "experiments").glob("*.yaml")))}
    a, b = configs["table2_case_a"], configs["table2_case_b"]
    assert (a.case, a.trials, a.rollouts, a.overrides["logic.initial_rollouts"]) == ("A", 14, 150, 11)
    assert (b.case, b.trials, b.overrides["logic.initial_rollouts"]) == ("B", 14, 0)
    assert a.overrides["logic.success_streak"] == 5 and a.overrides["logic.failure_window"] == 10
    assert a.overrides["logic.n_best"] == 8 and a.overrides["logic.n_kernels"] == 55
    assert set(a.seeds).isdisjoint(b.seeds)
    expected = {"ablation_uncorrelated_noise": {"power.noise": "diagonal"},
                "ablation_no_beta_annealing": {"power.anneal_beta": False},
                "ablation_pi2": {"power.algorithm": "pi2", "power.anneal_beta": False, "power.batch_size": 10,
                                 "power.n_reuse": 5, "power.beta_growth": 1.1},
                "ablation_ground_truth_reward": {"logic.success_judge": "ground_truth"}}
    for name, changed in expected.items():
        c = configs[name]
        # paired with case A's trials, all 14 (issue 14: the 8-trial ablations rerun at 14), and its limit
        assert c.baseline == "table2_case_a" and (c.seeds, c.rollouts) == (a.seeds, a.rollouts)
        assert {k: v for k, v in c.overrides.items() if a.overrides.get(k) != v} == changed
        # under the realistic profile: the same change against realistic case A, on all its seeds
        realistic, a_realistic = configs[f"{name}_realistic"], configs["table2_case_a_realistic"]
        assert realistic.baseline == "table2_case_a_realistic" and realistic.seeds == a_realistic.seeds
        assert (realistic.profile, realistic.executor, realistic.rollouts) == (
            "realistic", "inprocess", a_realistic.rollouts)
        assert realistic.reward == c.reward and realistic.demo == a_realistic.demo
        assert {k: v for k, v in realistic.overrides.items() if a_realistic.overrides.get(k) != v} == changed
    assert configs["ablation_ground_truth_reward"].reward == "ground_truth"
    no_rule, a_realistic = (configs["table2_case_a_realistic_no_failure_rule"],
                            configs["table2_case_a_realistic"])
    assert {k: v for k, v in no_rule.overrides.items() if a_realistic.overrides.get(k) != v} == {
        "logic.failure_window": a_realistic.rollouts}  # the rule cannot end a trial before its limit


# -- fabricated run directories --------------------------------------------------------------------

def write_trial(path: Path, seed: int, successes, in_cup=None, rewards=None, outcome=None, n_params=4,
                discard_at=(), measured=None, theta0=None):
    """A run directory as the logic node writes it; ``successes`` are per counted rollout."""
    path.mkdir(parents=True)
    n = len(successes)
    in_cup = list(successes) if in_cup is None else in_cup
    rewards = [0.9 if s else 0.1 for s in successes] if rewards is None else rewards
    theta = np.zeros(n_params) if theta0 is None else np.asarray(theta0, float)
    trial = {"bag_path": "demo", "seed": seed, "n_kernels": n_params // 2, "perturbed": ["y", "z"],
             "noise": "correlated", "gamma": [1.0, 1.0], "initial_rollouts": 0, "n_best": 8,
             "reward_source": "vision", "success_judge": "vision", "beta_mode": "shrink", "tau": 1.0,
             "max_rollouts": 150}
    (path / "trial.json").write_text(json.dumps(trial))
    lines, rid, streak, first, converged = [], 0, 0, None, None
    for k in range(n):
        while rid in discard_at:  # vision lost: recorded, not counted
            lines.append(rollout_record(rid, None, False, False, n_params, theta, measured, discarded=True))
            rid += 1
        lines.append(rollout_record(rid, rewards[k], successes[k], in_cup[k], n_params, theta, measured))
        lines.append({"type": "update", "rollout_id": rid, "theta": theta.tolist(), "beta": 1.0,
                      "in_best": True, "success": successes[k], "status": "ok"})
        streak = streak + 1 if successes[k] else 0
        first = first or (k + 1 if successes[k] else None)
        converged = converged or (k + 1 if streak == 5 else None)
        rid += 1
    (path / "rollouts.jsonl").write_text("".join(json.dumps(line) + "\n" for line in lines))
    summary = {"outcome": outcome or ("converged" if converged else "limit"), "rollouts": n,
               "first_success": first, "converged_at": converged, "successes": int(sum(successes)),
               "rollouts_recorded": rid, "final_beta": 1.0}
    (path / "summary.json").write_text(json.dumps(summary))


def rollout_record(rid, reward, success, in_cup, n_params, theta, measured, discarded=False):
    yz = measured if measured is not None else [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]
    return {"type": "rollout", "rollout_id": rid, "phase": "learning", "evaluation": False,
            "noise": np.full(n_params, 0.01 * (rid + 1)).tolist(), "theta": theta.tolist(), "beta": 1.0,
            "reward": reward, "outcome": "VISION_LOST" if discarded else "CROSSING", "distance": 0.01,
            "success": success, "discarded": discarded, "ground_truth_in_cup": in_cup,
            "ground_truth": {"ball_in_cup": in_cup, "crossing_distance": 0.01, "peak_joint_speed_ratio": 0.5,
                             "peak_joint_torque_ratio": 0.25, "safety_stop": None},
            "aborted": None, "measured_yz": yz, "wall_time": 2.0, "sim_time": 4.0, "vision": None}


def converging(first_success: int, converged_at: int) -> list[bool]:
    """Counted-rollout successes with the first success and the fifth in a row where asked."""
    assert first_success < converged_at - 5, "the first success must stand apart from the streak"
    s = [False] * converged_at
    s[first_success - 1] = True
    s[converged_at - 5:] = [True] * 5
    return s


def write_experiment(path: Path, name: str, trials: dict, case=None, baseline=None, demo_bag=None, **kwargs):
    """``trials``: seed -> successes list (or (successes, options))."""
    path.mkdir(parents=True)
    config = {"name": name, "seeds": sorted(trials), "rollouts": 150, "reward": "vision", "demo": "record",
              "overrides": {}, "case": case, "baseline": baseline, "description": f"{name} test",
              "trial_timeout": None}
    meta = {"config": config, "demo_bag": None if demo_bag is None else str(demo_bag), "trials": {},
            "sessions": [{"wall_time": 60.0}]}
    (path / "experiment.json").write_text(json.dumps(meta))
    for seed, spec in trials.items():
        successes, options = spec if isinstance(spec, tuple) else (spec, {})
        write_trial(path / f"trial_{seed}", seed, successes, **{**kwargs, **options})
    return path


def test_table2_counts_learned_trials_and_their_rollouts(tmp_path):
    trials = {1: converging(6, 12), 2: converging(10, 20),
              3: ([False] * 10, {"outcome": "failed"}),
              4: (converging(3, 9), {"in_cup": converging(3, 9)[:-1] + [False]})}  # judged in, missed the cup
    e = Experiment.load(write_experiment(tmp_path / "a", "a", trials, case="A"))
    row = table2_row(e)
    assert row.verdicts == {"learned": 2, "front_or_behind": 1, "failed": 1, "limit": 0, "incomplete": 0}
    assert (row.learned, row.trials) == (2, 4)
    assert row.mean_to_converge == pytest.approx((12 + 20) / 2)
    assert row.mean_after_first == pytest.approx(((12 - 6) + (20 - 10)) / 2)


def test_discarded_rollouts_are_not_counted_and_a_torn_last_line_is_ignored(tmp_path):
    write_trial(tmp_path / "t", 1, converging(1, 7), discard_at=(1, 4))
    with open(tmp_path / "t" / "rollouts.jsonl", "a") as f:
        f.write('{"type": "rollout", "rollout_id": 99, "no')  # a crash mid-write
    trial = TrialRun.load(tmp_path / "t")
    assert len(trial.rollouts) == 9 and len(trial.counted) == 7
    assert [r["rollout_id"] for r in trial.counted] == [0, 2, 3, 5, 6, 7, 8]
    assert trial.verdict == "learned" and trial.converged_at == 7
    (tmp_path / "t" / "summary.json").unlink()
    assert TrialRun.load(tmp_path / "t").verdict == "incomplete"
    (tmp_path / "u").mkdir()
    first, second = (tmp_path / "t" / "rollouts.jsonl").read_text().splitlines(keepends=True)[:2]
    (tmp_path / "u" / "rollouts.jsonl").write_text(first + "not json\n" + second)
    with pytest.raises(ValueError, match="line 2: not JSON"):
        read_records(tmp_path / "u" / "rollouts.jsonl")


def test_table3_reproduces_the_thesis_p_value_from_trials_like_the_thesis(tmp_path):
    """12 learned + 1 failed + 1 front/behind against 6 + 7 + 1, as section 6.3.1 describes."""
    def case(path, name, learned, failed, rollouts):
        trials = {k: converging(1, r) for k, r in enumerate(rollouts[:learned])}
        trials.update({100 + k: ([False] * 10, {"outcome": "failed"}) for k in range(failed)})
        trials[999] = (converging(1, 8), {"in_cup": [False] * 8})
        return Experiment.load(write_experiment(path, name, trials, case=name))

    a_rollouts = [10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30, 32]
    b_rollouts = [8, 9, 10, 11, 12, 13]
    tests = thesis_tests(case(tmp_path / "A", "A", 12, 1, a_rollouts),
                         case(tmp_path / "B", "B", 6, 7, b_rollouts))
    assert tests.p_learned == pytest.approx(0.004647, abs=5e-7)  # Table 3 of the thesis
    assert tests.a[:3] == pytest.approx((12 / 13, np.sqrt(12 / 13 * (1 / 13) * 13 / 12), 13))
    assert tests.b[:3] == pytest.approx((6 / 13, np.sqrt(6 / 13 * 7 / 13 * 13 / 12), 13))
    # pooled-variance t by hand
    a, b = np.array(a_rollouts, float), np.array(b_rollouts, float)
    sp2 = ((len(a) - 1) * a.var(ddof=1) + (len(b) - 1) * b.var(ddof=1)) / (len(a) + len(b) - 2)
    t = (a.mean() - b.mean()) / np.sqrt(sp2 * (1 / len(a) + 1 / len(b)))
    assert tests.p_rollouts == pytest.approx(stats.t.sf(t, len(a) + len(b) - 2), rel=1e-9)
    # Fisher, one-sided: P(at least 12 of A's 14 among the 18 learned of 28), hypergeometric tail
    tail = sum(math.comb(18, k) * math.comb(10, 14 - k) for k in range(12, 15)) / math.comb(28, 14)
    assert tests.p_fisher == pytest.approx(tail, rel=1e-9)


def test_the_tests_applied_to_the_thesis_numbers():
    p_learned, p_rollouts = thesis_tests_from_thesis_numbers()
    assert p_learned == pytest.approx(0.004647, abs=5e-7)
    assert p_rollouts < 0.05  # the thesis prints 0.0964: not what these published figures give
    assert one_sided_t([1.0, 1.0], [0.0, 0.0]) is None and one_sided_t([1.0], [0.0, 1.0]) is None


def test_learning_curve_is_the_mean_and_spread_over_the_trials_still_running(tmp_path):
    write_trial(tmp_path / "1", 1, [False] * 3, rewards=[0.1, 0.5, 0.9])
    write_trial(tmp_path / "2", 2, [False] * 2, rewards=[0.3, 0.7], discard_at=(0,))
    mean, std, count = learning_curve([TrialRun.load(tmp_path / "1"), TrialRun.load(tmp_path / "2")])
    np.testing.assert_allclose(mean, [0.2, 0.6, 0.9])
    np.testing.assert_allclose(std, [np.sqrt(0.02), np.sqrt(0.02), 0.0])
    np.testing.assert_array_equal(count, [2, 2, 1])


def test_peak_cartesian_acceleration_is_exact_for_a_parabola():
    t = np.arange(20) * 0.02
    yz = np.column_stack([0.5 * 3.0 * t**2, 0.5 * -4.0 * t**2 + 0.3])
    assert peak_cartesian_acceleration(yz) == pytest.approx(5.0)
    assert peak_cartesian_acceleration(yz[:2]) is None


def test_measured_path_period_comes_from_its_stamps():
    # first pose held, then every 2nd cycle
    handshake_then_50hz = [0.0, 0.0, 0.0] + [0.04 * k for k in range(1, 20)]
    assert measured_dt({"measured_t": handshake_then_50hz}) == pytest.approx(0.04)
    assert measured_dt({"measured_yz": [[0, 0]] * 5}) == 0.02  # records from before the stamps: 50 Hz


def test_safety_summary_separates_krc_stops_fri_aborts_repeats_and_truncated_rollouts():
    def row(speed, samples=200, stop=None, aborted=None, attempts=1):
        return SafetyRow("e", 1, 0, "learning", speed, 0.3, 10.0, samples, stop, aborted, attempts)

    rows = [row(0.9), row(1.05, 50, "speed limit of a7", "safety stop: speed limit of a7"),
            row(0.95, 90, None, "started in monitor mode"), row(0.01, 40), row(0.8, attempts=3), row(1.2)]
    s = summarize_safety("e", "correlated", rows)
    assert (s.rollouts, s.over_speed, s.over_torque, s.stops, s.fri_aborts, s.short) == (6, 2, 0, 1, 1, 1)
    assert s.repeated == 2  # the third attempt of one rollout ran in full
    assert s.speed == pytest.approx((np.median([0.9, 1.05, 0.95, 0.01, 0.8, 1.2]),
                                     np.percentile([0.9, 1.05, 0.95, 0.01, 0.8, 1.2], 95), 1.2))


# -- report end to end --------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def swing_bag(tmp_path_factory):
    return write_swing_demo(tmp_path_factory.mktemp("demo") / "swing")


def test_report_renders_every_figure_and_the_tables_from_the_run_directories(tmp_path, swing_bag):
    policy = BallInCupPolicy(load_demo(swing_bag), 55)
    n = policy.theta0.size
    t = np.arange(60) * 0.02
    measured = np.column_stack([0.05 + 0.1 * np.sin(3 * t), 0.3 + 0.05 * t**2]).tolist()
    common = dict(n_params=n, measured=measured, theta0=policy.theta0, demo_bag=swing_bag)
    a = write_experiment(tmp_path / "a", "case_a", {1: converging(6, 12), 2: converging(10, 20),
                                                    3: ([False] * 10, {"outcome": "failed"})},
                         case="A", **common)
    b = write_experiment(tmp_path / "b", "case_b",
                         {4: converging(2, 8), 5: ([False] * 10, {"outcome": "failed"})},
                         case="B", **common)
    abl = write_experiment(tmp_path / "c", "ablation", {1: ([False] * 12, {"outcome": "limit"})},
                           baseline="case_a", **common)
    # the thesis' cases once more, in process, beside the graph's (their Table 2 rows stand side by side)
    a_in = write_experiment(tmp_path / "a_in", "case_a", {1: converging(6, 12)}, case="A", **common)
    b_in = write_experiment(tmp_path / "b_in", "case_b", {4: converging(2, 8)}, case="B", **common)
    pool = ["case_a", "case_b"]
    sessions = {a: {"pool": pool, "started": "T0", "finished_after": 42.0},
                b: {"pool": pool, "started": "T0", "finished_after": 90.0},
                a_in: {"pool": pool, "started": "T1", "finished_after": 50.0, "render_cpu": 30.0},
                b_in: {"pool": pool, "started": "T1", "finished_after": 90.0, "render_cpu": 15.0},
                abl: {"render_cpu": 40.0}}
    for path, session in sessions.items():
        meta = json.loads((path / "experiment.json").read_text())
        if "render_cpu" in session:
            meta["config"]["executor"] = "inprocess"
        meta["sessions"] = [{"wall_time": 90.0 if "pool" in session else 60.0, "jobs": 2, **session}]
        (path / "experiment.json").write_text(json.dumps(meta))
    report = write_report([a, b, abl, a_in, b_in], tmp_path / "out", n_replays=2)
    text = report.read_text()
    for name in FIGURES:
        png = tmp_path / "out" / "figures" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert f"figures/{name}" in text
    assert "| case_a | A | 0 | 2 / 3 | 16.0 | 8.0 |" in text
    assert "| case_b | B | 0 | 1 / 2 | 8.0 | 6.0 |" in text
    assert "| case_a (in process) | A | 0 | 1 / 1 | 12.0 | 6.0 |" in text
    assert "| case_b (in process) | B | 0 | 1 / 1 | 8.0 | 6.0 |" in text
    assert "| thesis (KUKA LWR4+) | A | 11 | 12 / 14 | 79.9 | 11 |" in text
    assert "p, H_a: μ_A,0 > μ_B,0" in text and "0.004647" in text
    assert "- **ablation (in process)** (ablation test): learned 0/1" in text
    assert "baseline case_a (in process) on the same seeds: 1/1, 12.0, 6.0" in text  # its executor's case_a
    # 1 of 1 learned against 0 of 1: P(the baseline holds the one learned trial) = 1/2; one trial a
    # side has no t-test, and no learned ablation trial no rollouts to compare
    assert ("Table 3's tests against it: p = – that the baseline learns more often (Fisher exact p = 0.5), "
            "p = – that the ablation needs more rollouts to converge.") in text
    rows = (tmp_path / "out" / "safety_rollouts.csv").read_text().splitlines()
    assert len(rows) == 1 + (12 + 20 + 10) + (8 + 10) + 12 + 12 + 8  # header + every executed rollout
    crossings = (tmp_path / "out" / "crossings.csv").read_text().splitlines()
    assert len(crossings) == len(rows) and crossings[0].endswith("ground_truth_x,in_cup")
    assert "## Successes against the ground truth" in text
    assert "| case_a | correlated | 42 | – | 0.50, 0.50, 0.50 | 0 | 0.25, 0.25, 0.25 | 0 |" in text
    assert "| case_a | 1 | 2 | pool: last trial done after 0.7 min | 42 | – | not recorded | graph | – |" \
        in text
    assert "| case_a + case_b | T0 | 1.5 min | 60 | 40.0 | – |" in text  # the pool's 42 + 18 rollouts in 90 s
    # in process: 12 + 8 rollouts in 90 s; the rendering took (30 + 15) CPU-s on 2 cores, a floor of 22.5 s
    assert "| case_a + case_b | T1 | 1.5 min | 20 | 13.3 | 4.00 |" in text
    assert "| ablation (in process) | 1 | 2 | 1.0 min | 12 | 12.0 | not recorded | inprocess | 3.00 |" in text


@pytest.mark.parametrize("problem", ["missing demonstration", "no replays"])
def test_a_report_refused_writes_nothing(tmp_path, swing_bag, problem):
    """a results directory whose demonstration is gone, or --replays 0 -> ValueError, no report directory"""
    bag = tmp_path / "gone" if problem == "missing demonstration" else swing_bag
    a = write_experiment(tmp_path / "a", "case_a", {1: converging(6, 12)}, case="A", demo_bag=bag,
                         n_params=BallInCupPolicy(load_demo(swing_bag), 55).theta0.size)
    with pytest.raises(ValueError, match="is missing" if problem == "missing demonstration" else "n_replays"):
        write_report([a], tmp_path / "out", n_replays=0 if problem == "no replays" else 2)
    assert not (tmp_path / "out").exists()


# -- the runner -------------------------------------------------------------------------------------------

def leftover_processes(domain_id: int) -> list[int]:
    """Processes the runner started for a trial on ``domain_id`` (they carry its marker variable)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and int(entry.name) != os.getpid():
            try:
                env = (entry / "environ").read_bytes().split(b"\0")
            except OSError:
                continue
            if (f"ROS_DOMAIN_ID={domain_id}".encode() in env
                    and any(v.startswith(b"BIC_ROS_TRIAL_TOKEN=") for v in env)):
                found.append(int(entry.name))
    return found


def test_a_run_from_a_git_archive_records_the_commit_it_was_exported_from(tmp_path):
    from bic_ros.code_at_commit import environment, exported_commit, resolve

    show = "import json; from bic_ros.experiments.runner import git_state; print(json.dumps(git_state()))"
    with exported_commit("HEAD") as tree:  # no repository there: git wrote the commit into the tree
        done = subprocess.run([sys.executable, "-c", show], env=environment(tree), cwd=tmp_path,
                              capture_output=True, text=True, check=True)
    assert json.loads(done.stdout) == {"commit": resolve("HEAD"), "modified_files": None, "archive": True}
    here = runner.git_state()
    assert here["commit"] == resolve("HEAD") and not here["archive"]


def test_trials_take_a_domain_no_dds_participant_on_this_host_uses():
    start = runner.free_domain(20)
    assert 1 <= start <= 50
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:  # as a participant of that domain would
        sock.bind(("127.0.0.1", 7400 + 250 * start + 11))
        assert start in runner.domains_in_use()
        moved = runner.free_domain(20)
        assert moved != start and 1 <= moved <= 50 and moved not in runner.domains_in_use()
    assert runner.free_domain(20, exclude={start}) != start


def test_the_runners_totals_state_the_wall_time_as_a_multiple_of_the_rendering_floor():
    usage = runner.Usage(rollouts=10, render_cpu=12.0, detector_cpu=3.0)
    text = usage.describe(wall=60.0, jobs=2)  # the render alone needs 12 CPU-s / 2 cores = 6 s
    assert text.startswith("0:01:00 wall, 10 rollouts, 10.0 rollouts/min; CPU in render 12.0 s "
                           "(1.20 s/rollout), detector 3.0 s (0.30 s/rollout); rendering floor 0:00:06 "
                           "(render CPU / 2 jobs)")
    assert text.endswith("wall = 10.00 x the floor")
    no_camera = runner.Usage(rollouts=4).describe(wall=30.0, jobs=1)
    assert no_camera == "0:00:30 wall, 4 rollouts, 8.0 rollouts/min"


def run_experiment(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(REPO / "scripts" / "run_experiment.py"), "--jobs", "1",
                           *map(str, args)], capture_output=True, text=True, timeout=300)


def tiny_config(path: Path, bag: Path, trials: int = 1, rollouts: int = 2, **extra) -> Path:
    """A ground-truth experiment of a few short rollouts on ``bag`` (seeds from 3)."""
    path.write_text(yaml.safe_dump({
        "name": path.stem, "trials": trials, "first_seed": 3, "rollouts": rollouts, "reward": "ground_truth",
        "demo": str(bag), **extra,
        "set": {"logic.success_judge": "ground_truth", "logic.hold_time": 0.3, "logic.initial_rollouts": 1}}))
    return path


def journal(run_dir: Path) -> list[dict]:
    return [without_wall_clock(r) for r in read_records(run_dir / "rollouts.jsonl")]


@pytest.fixture(scope="module")
def graph_results(tmp_path_factory, swing_bag):
    """One graph trial (seed 3, 2 rollouts) run by the runner: (config, results directory, first run)."""
    home = tmp_path_factory.mktemp("graph_runner")
    config, out = tiny_config(home / "tiny.yaml", swing_bag), home / "results"
    return config, out, run_experiment("--config", config, "--out", out)


def test_runner_runs_a_trial_skips_it_when_done_and_resumes_an_unfinished_one(graph_results, swing_bag):
    config, out, first = graph_results
    assert first.returncode == 0, first.stderr
    summary = json.loads((out / "trial_3" / "summary.json").read_text())
    assert summary["rollouts"] == 2 and summary["outcome"] == "limit"
    records = read_records(out / "trial_3" / "rollouts.jsonl")
    assert [(r["type"], r["rollout_id"]) for r in records] == [("rollout", 0), ("update", 0),
                                                                ("rollout", 1), ("update", 1)]
    assert [r["phase"] for r in records if r["type"] == "rollout"] == ["initial", "learning"]
    meta = json.loads((out / "experiment.json").read_text())
    assert meta["trials"]["3"]["status"] == "done" and 1 <= meta["trials"]["3"]["domain_id"] <= 50
    assert meta["demo_bag"] == str(swing_bag) and meta["config"]["executor"] == "graph"
    assert meta["sessions"][-1]["rollouts"] == 2 and meta["sessions"][-1]["executor"] == "graph"
    assert "2 rollouts" in first.stderr and "rollouts/min" in first.stderr
    domain_id = meta["trials"]["3"]["domain_id"]
    assert leftover_processes(domain_id) == []

    again = run_experiment("--config", config, "--out", out)  # everything done: nothing runs
    assert again.returncode == 0 and "1 already done" in again.stderr
    assert read_records(out / "trial_3" / "rollouts.jsonl") == records

    (out / "trial_3" / "summary.json").unlink()  # as if it had crashed after its last update
    resumed = run_experiment("--config", config, "--out", out)
    assert resumed.returncode == 0, resumed.stderr
    assert json.loads((out / "trial_3" / "summary.json").read_text())["rollouts"] == 2
    assert read_records(out / "trial_3" / "rollouts.jsonl") == records  # nothing lost or repeated
    assert "resuming seed 3 (graph)" in (out / "trial_3" / "trial.log").read_text()
    assert leftover_processes(
        json.loads((out / "experiment.json").read_text())["trials"]["3"]["domain_id"]) == []

    for change, named in ((("--rollouts", "3"), "rollouts"), (("--executor", "inprocess"), "executor")):
        changed = run_experiment("--config", config, "--out", out, *change)
        assert changed.returncode == 2 and f"different settings ({named})" in changed.stderr


def test_an_in_process_trial_gives_the_graph_trials_journal_bit_for_bit(graph_results, tmp_path):
    config, graph_out, first = graph_results
    assert first.returncode == 0, first.stderr
    out = tmp_path / "inprocess"
    done = run_experiment("--config", config, "--out", out, "--executor", "inprocess")
    assert done.returncode == 0, done.stderr
    graph_run, inprocess_run = graph_out / "trial_3", out / "trial_3"
    graph_records, inprocess_records = journal(graph_run), journal(inprocess_run)
    assert len(inprocess_records) == 4
    for a, b in zip(graph_records, inprocess_records, strict=True):
        differing = ", ".join(k for k in a if a[k] != b.get(k))
        assert a == b, f"record {a['type']} {a['rollout_id']} differs: {differing}"
    assert read_trial(inprocess_run) == read_trial(graph_run)
    assert (inprocess_run / "summary.json").read_text() == (graph_run / "summary.json").read_text()
    meta = json.loads((out / "experiment.json").read_text())
    assert meta["trials"]["3"]["domain_id"] is None and meta["sessions"][-1]["executor"] == "inprocess"


def test_two_in_process_trials_write_the_results_directory_the_report_reads(tmp_path, swing_bag):
    config = tiny_config(tmp_path / "pair.yaml", swing_bag, trials=2, executor="inprocess")
    done = run_experiment("--config", config, "--out", tmp_path / "results")
    assert done.returncode == 0, done.stderr
    experiment = Experiment.load(tmp_path / "results")
    assert [t.seed for t in experiment.trials] == [3, 4] and experiment.config["executor"] == "inprocess"
    assert [t.verdict for t in experiment.trials] == ["limit", "limit"]
    assert [len(t.counted) for t in experiment.trials] == [2, 2]
    row = table2_row(experiment)
    assert (row.learned, row.trials) == (0, 2)
    session = experiment.meta["sessions"][-1]
    assert session["rollouts"] == 4 and session["render_cpu"] == 0.0  # ground truth: the camera is off
    for seed in (3, 4):
        run_dir = tmp_path / "results" / f"trial_{seed}"
        assert {p.name for p in run_dir.iterdir()} == {"trial.json", "rollouts.jsonl", "power_state.npz",
                                                        "summary.json", "trial.log", "cpu_time.json",
                                                        "learning_curve.png", "paths.png"}  # the run's plots
        assert f"starting seed {seed} (inprocess)" in (run_dir / "trial.log").read_text()
    assert "[experiment] pair: 2/2 trials have a summary; " in done.stderr and "4 rollouts" in done.stderr


def test_results_of_a_runner_from_before_the_executor_key_are_graph_results(tmp_path):
    config = parse_config({**GOOD, "reward": "vision"})
    experiment = Experiment.open(tmp_path, config, REPO)
    del experiment.meta["config"]["executor"]  # as the runner wrote experiment.json before the key
    experiment.save()
    assert Experiment.open(tmp_path, config, REPO).config["executor"] == "graph"
    with pytest.raises(ConfigError, match=r"different settings \(executor\)"):
        Experiment.open(tmp_path, config.with_executor("inprocess"), REPO)


def test_runner_runs_several_experiments_from_one_queue(tmp_path, swing_bag):
    configs = []
    for name, seed in (("first", 5), ("second", 6)):
        path = tmp_path / f"{name}.yaml"
        path.write_text(yaml.safe_dump({
            "name": name, "trials": 1, "first_seed": seed, "rollouts": 1, "reward": "ground_truth",
            "demo": str(swing_bag), "set": {"logic.success_judge": "ground_truth", "logic.hold_time": 0.3}}))
        configs += ["--config", str(path)]
    done = run_experiment(*configs, "--executor", "inprocess", "--out", tmp_path / "results")
    assert done.returncode == 0, done.stderr
    for name, seed in (("first", 5), ("second", 6)):
        out = tmp_path / "results" / name
        assert json.loads((out / f"trial_{seed}" / "summary.json").read_text())["rollouts"] == 1
        session = json.loads((out / "experiment.json").read_text())["sessions"][-1]
        assert session["pool"] == ["first", "second"] and session["status"] == "finished"
        assert 0 < session["finished_after"] <= session["wall_time"]
    first, second = (json.loads((tmp_path / "results" / n / "experiment.json").read_text())["sessions"][-1]
                     for n in ("first", "second"))
    assert first["finished_after"] < second["finished_after"]  # one slot: the queue ran them in turn


def test_figure_33_replays_a_trial_under_its_own_profile():
    """A realistic trial's learned DMP is replayed on the realistic plant, not the ideal one."""
    from bic_ros.experiments.replay import replay_learned_dmp

    demo = load_demo(REPO / "data" / "demos" / "teacher_demo")
    _, ideal = replay_learned_dmp(demo, 1, ball_position_noise=0.0)
    _, again = replay_learned_dmp(demo, 1, ball_position_noise=0.0, profile="ideal")
    _, realistic = replay_learned_dmp(demo, 1, ball_position_noise=0.0, profile="realistic")
    assert ideal[0].crossing_distance == again[0].crossing_distance  # ideal is the default
    assert not np.array_equal(ideal[0].result.positions, realistic[0].result.positions)


def test_figure_33_of_a_free_space_trial_replays_its_x_dmp_and_measures_the_miss_vector():
    """A trial that perturbed x learned an x DMP: its replay commands it (the plane policy holds x
    still), and the replay's miss is |(dx, dy)| as its reward measured it."""
    from bic_ros.experiments.replay import miss_statistics, replay_learned_dmp

    demo = load_demo(REPO / "data" / "demos" / "teacher_demo_free_space_realistic")
    plane_path, (plane,) = replay_learned_dmp(demo, 1, ball_position_noise=0.0)
    free_path, (free,) = replay_learned_dmp(demo, 1, ball_position_noise=0.0, perturbed=("x", "y", "z"))
    assert np.ptp(plane_path.positions[:, 0]) == 0.0 and np.ptp(free_path.positions[:, 0]) > 0.01
    crossing = free.result.crossing
    assert plane.miss == abs(plane.crossing_distance)
    assert free.miss == pytest.approx(np.hypot(crossing.distance, crossing.x_distance), rel=1e-12)
    assert miss_statistics([free])["mean_abs_miss"] == free.miss


def test_a_recorded_demonstration_is_recorded_under_the_experiments_profile(tmp_path):
    """``demo: record`` in a realistic experiment: bringup records under the realistic profile too."""
    command = runner.record_command(tmp_path / "demo", "realistic")
    assert command[command.index("--profile") + 1] == "realistic"
    parsed = subprocess.run([sys.executable, str(REPO / "scripts" / "bringup.py"), *command[7:], "--help"],
                            capture_output=True, text=True, timeout=60)
    assert parsed.returncode == 0, parsed.stderr  # bringup takes every option of the command


def test_successes_that_missed_the_cup_are_told_apart_by_their_x_miss(tmp_path):
    """A success not in the cup crossed beside it in x (the thesis' front/behind throw) or came down
    through the opening and was not kept; journals from before the x miss was recorded say so."""
    from bic_ros.experiments.stats import CrossingRow, crossing_rows, summarize_catches

    successes = converging(2, 9)
    in_cup = successes[:-2] + [False, False]
    e = Experiment.load(write_experiment(tmp_path / "a", "a", {1: (successes, {"in_cup": in_cup})}))
    rows = crossing_rows(e)
    assert [r.success for r in rows] == successes and all(r.counted for r in rows)
    catches = summarize_catches("a", rows, 0.035)
    assert (catches.successes, catches.in_cup, catches.unknown_x) == (6, 4, 2)
    base = dict(experiment="a", seed=1, phase="learning", counted=True, distance=0.0, ground_truth_y=0.0)
    made = [CrossingRow(rollout_id=k, success=s, ground_truth_x=x, in_cup=c, **base) for k, (s, x, c) in
            enumerate([(True, 0.001, True), (True, 0.036, False), (True, -0.05, False), (True, 0.01, False),
                       (False, 0.2, False), (True, None, False)])]
    catches = summarize_catches("a", made, 0.035)
    assert (catches.successes, catches.in_cup, catches.beside_in_x, catches.not_kept, catches.unknown_x) == \
        (5, 1, 2, 1, 1)


def test_compare_vision_measures_the_same_frames_with_a_second_detector(tmp_path, swing_bag):
    """The second detector sees the rollout's frames: with the trial's own settings it gives the
    same outcome to the bit; with other settings it is recorded beside the first, never rewarded."""
    path = tmp_path / "compared.yaml"
    path.write_text(yaml.safe_dump({
        "name": "compared", "trials": 1, "first_seed": 3, "rollouts": 1, "reward": "vision",
        "demo": str(swing_bag), "executor": "inprocess", "compare_vision": {"kalman": True},
        "set": {"logic.hold_time": 0.3, "logic.initial_rollouts": 1}}))
    done = run_experiment("--config", path, "--out", tmp_path / "results")
    assert done.returncode == 0, done.stderr
    (record,) = [r for r in read_records(tmp_path / "results" / "trial_3" / "rollouts.jsonl")
                 if r["type"] == "rollout"]
    seen = dict(record["vision"])
    assert seen.pop("compared") == seen and seen["frames"] > 0
    raw = yaml.safe_load(path.read_text())
    for bad, message in (({"executor": "graph"}, "needs the in-process executor"),
                         ({"reward": "ground_truth", "set": {"logic.success_judge": "ground_truth"}},
                          "and the vision reward"),
                         ({"compare_vision": {"kalmann": False}}, r"compare_vision: .*did you mean kalman")):
        with pytest.raises(ConfigError, match=message):
            parse_config({**raw, **bad})
    with pytest.raises(ConfigError, match="needs the in-process executor"):
        parse_config(raw).with_executor("graph")


def test_a_shipped_demonstration_is_the_one_recorded_by_the_teacher_of_the_experiments_profile(tmp_path):
    """``demo: shipped`` (table 2 case A and all that extend it): the ideal teacher's bag under the ideal
    profile, the realistic teacher's under ``profile: realistic``; a bag path is taken as it is."""
    case_a = REPO / "config" / "experiments" / "table2_case_a.yaml"
    demos = REPO / "data" / "demos"
    ideal = load_config(case_a)
    (tmp_path / "realistic.yaml").write_text(f"extends: {case_a}\nname: r\nprofile: realistic\n")
    realistic = load_config(tmp_path / "realistic.yaml")
    assert ideal.demo == realistic.demo == "shipped"
    assert (ideal.profile, realistic.profile) == ("ideal", "realistic")
    assert resolve_demo(ideal.demo, REPO, ideal.profile) == demos / "teacher_demo"
    assert resolve_demo(realistic.demo, REPO, realistic.profile) == demos / "teacher_demo_realistic"
    ideal_demo = load_demo(demos / "teacher_demo")
    realistic_demo = load_demo(demos / "teacher_demo_realistic")
    assert ideal_demo.position.shape != realistic_demo.position.shape or \
        not np.array_equal(ideal_demo.position, realistic_demo.position)
    explicit = parse_config({**GOOD, "demo": "data/demos/teacher_demo", "profile": "realistic"})
    assert resolve_demo(explicit.demo, REPO, explicit.profile) == demos / "teacher_demo"


def test_the_report_shows_the_demonstration_relative_to_the_repository_that_ran_the_experiment(tmp_path):
    """A run from a `git archive` elsewhere names its bag by the path every checkout has."""
    from bic_ros.experiments.report import _shown

    archive = tmp_path / "snaps" / "abc1234"
    bag = archive / "data" / "demos" / "teacher_demo_realistic"
    bag.mkdir(parents=True)
    assert _shown(bag, archive) == "data/demos/teacher_demo_realistic"
    assert _shown(bag, tmp_path / "elsewhere") == str(bag)  # outside both roots: as given
    assert _shown(bag) == str(bag)
