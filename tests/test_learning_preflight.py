"""The pre-flight KRC-limit check (issue 16): the twin's accuracy, the scaling policy, θ₀ refused,
the journal fields, determinism."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bic_ros import exit_codes
from bic_ros.kuka_fri_sim import SimConfig, execute_trajectory
from bic_ros.kuka_fri_sim.model import TORQUE_LIMITS
from bic_ros.learning.inprocess import InProcessExecutor
from bic_ros.learning.journal import (JournalWriter, executed_peaks, predicted_peaks, read_records,
                                      without_wall_clock)
from bic_ros.learning.preflight import PeakRatios, PreflightCheck, UnsafePolicy
from bic_ros.learning.session import held_path
from bic_ros.learning.trial import node_values, run_inprocess_trial, search_settings, trial_setup
from bic_ros.power.search import PolicySearch

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "data" / "demos" / "teacher_demo"
SEED = 1  # case A's first seed: its rollout 1 is over the rated speed of A7 (1.004) without the check


def logic_values(**overrides) -> dict:
    return node_values("logic", {"bag_path": str(DEMO), "seed": SEED, **overrides})


@pytest.fixture(scope="module")
def setup():
    return trial_setup(logic_values())


def sampled(setup, rollout_id: int) -> np.ndarray:
    search = PolicySearch.build(search_settings(node_values("power", {"seed": SEED}), logic_values()),
                                setup.policy.weights)
    return search.ask(rollout_id).noise


# -- the predictor ---------------------------------------------------------------------------------

#: The twin is the plant's nominal arm and KRC without the ball and string. Their pull on the cup is
#: the string tension, which stays below 2 N (20 times the 10.3 g ball's weight: a taut string swinging
#: it at 4 m/s on 0.42 m pulls 0.4 N); through at most 1 m of lever it moves a joint torque by 2 Nm,
#: 2/38 of the weakest joints' (A6, A7) rated torque. Against 5000 N/m it moves the cup 0.4 mm, and
#: the joint speeds by the impedance loop's response to it: a 1 % of the rated speed bound.
TORQUE_RATIO_BOUND = 2.0 * 1.0 / TORQUE_LIMITS.min()
SPEED_RATIO_BOUND = 0.01


def test_the_twin_predicts_executed_peaks_within_the_strings_share(setup):
    """Four real rollouts of seed 1 (one of them over A7's rated speed): the arm-only twin's peak
    ratios against those the simulated KRC measured at 1 ms on the plant with ball and string."""
    executor = InProcessExecutor(SimConfig(camera_enabled=False, seed=SEED))
    errors = []
    for rollout_id in range(4):
        path = held_path(setup.policy, setup.policy.theta0 + sampled(setup, rollout_id), 0.01, 1.5)
        predicted = setup.preflight.twin.predict(*path)
        truth = executor.perform(*path, use_vision=False, rollout=rollout_id).ground_truth
        errors.append((predicted.speed.max() - truth["peak_joint_speed_ratio"],
                       predicted.torque.max() - truth["peak_joint_torque_ratio"]))
    errors = np.abs(errors)
    assert errors[:, 0].max() <= SPEED_RATIO_BOUND and errors[:, 1].max() <= TORQUE_RATIO_BOUND, errors
    executor.close()


def test_a_path_the_twins_krc_stops_ends_at_the_stop_with_the_whole_paths_verdict(setup):
    """The twin stops simulating at the KRC's stop (a stop is a verdict: worst = inf); the stop
    and its reason are those of the whole path run on, as the twin ran it before."""
    twin = setup.preflight.twin
    positions, quaternions = held_path(setup.policy, setup.policy.theta0, 0.01, 0.0)
    # the demonstration's path at twice its speed: the stop comes in its first half
    fast = (positions[::2], quaternions[::2])
    twin.sim.reset(twin.config.seed)
    whole = execute_trajectory(twin.sim, *fast, hold_time=0.0)
    whole_end = twin.sim.time
    predicted = twin.predict(*fast)
    assert whole.safety_stop is not None and predicted.stop == whole.safety_stop
    assert predicted.worst == float("inf")
    assert twin.sim.time < 0.75 * whole_end


# -- the policy for unsafe samples ------------------------------------------------------------------

class LinearTwin:
    """A twin whose peak speed ratios are |A x| per joint (convex in the scale), or bent down above
    0.9 like the KRC's velocity brake bends the executed peak (concave)."""

    cycle_time = 0.01

    def __init__(self, matrix: np.ndarray, concave: bool = False) -> None:
        self.matrix, self.concave = matrix, concave

    def predict(self, params: np.ndarray, _quaternions) -> PeakRatios:
        speed = np.abs(self.matrix @ params)
        if self.concave:
            speed = np.where(speed > 0.9, 0.9 + 0.3 * np.tanh((speed - 0.9) / 0.3), speed)
        return PeakRatios(speed, np.zeros(7), None, np.zeros(7))


def linear_check(concave: bool, limit: float = 0.98) -> tuple[PreflightCheck, np.ndarray]:
    rng = np.random.default_rng(5)
    matrix = rng.normal(0.0, 0.12, (7, 20))
    theta0 = np.zeros(20)
    return PreflightCheck(LinearTwin(matrix, concave), theta0, lambda x: (x, None), limit=limit), theta0


@pytest.mark.parametrize("concave", [False, True])
def test_safe_samples_run_as_drawn_and_unsafe_ones_are_scaled_back_along_their_direction(concave):
    """Inside the safe set the executed ε is the Gaussian sample itself; outside it is s ε with
    0 <= s < 1, predicted within the limit: the unsafe tail is pulled inside, nothing is dropped."""
    check, theta = linear_check(concave)
    rng = np.random.default_rng(11)
    unchanged = scaled = 0
    for _ in range(300):
        eps = rng.normal(0.0, 1.0, 20)
        safe = check.make_safe(theta, eps)
        assert check.predict(theta + safe.noise).worst <= check.limit
        if check.predict(theta + eps).worst <= check.limit:
            np.testing.assert_array_equal(safe.noise, eps)
            assert safe.scale == 1.0
            unchanged += 1
        else:
            assert 0.0 <= safe.scale < 1.0 and safe.anchor == "theta"
            np.testing.assert_allclose(safe.noise, safe.scale * eps, rtol=1e-12, atol=1e-12)
            scaled += 1
    assert unchanged > 30 and scaled > 30  # both branches exercised by the Gaussian


def test_on_a_convex_peak_the_first_secant_step_passes():
    """p(s) convex: p(s) <= (1 - s) p(0) + s p(1), so s = (limit - p(0)) / (p(1) - p(0)) passes at once."""
    check, theta = linear_check(concave=False)
    rng = np.random.default_rng(2)
    tested = 0
    for _ in range(50):
        eps = rng.normal(0.0, 1.0, 20)
        if check.predict(theta + eps).worst > check.limit and check.predict(theta).worst == 0.0:
            runs = check.twin_runs
            safe = check.make_safe(theta, eps)
            assert check.twin_runs - runs == safe.checks == 1  # θ + ε and θ were predicted before
            expected = check.limit / check.predict(theta + eps).worst  # p(0) = 0 for θ = 0
            assert safe.scale == pytest.approx(expected, rel=1e-5)
            tested += 1
    assert tested > 5


class StoppingTwin:
    """One joint's peak speed ratio 0.81 + 0.5 s along the scale s of the test's sample, and a KRC
    stop above 1.0: the free-space trials' first rollouts (A7 at 81 % at θ₀, θ₀ + ε stopped)."""

    cycle_time = 0.01

    def predict(self, params: np.ndarray, _quaternions) -> PeakRatios:
        speed = np.array([0.81 + 0.5 * params[0], *np.zeros(6)])
        return PeakRatios(speed, np.zeros(7), "speed limit of a1 exceeded" if speed[0] > 1.0 else None,
                          np.zeros(7))


def test_a_sample_the_twin_would_stop_is_scaled_back_to_the_limit_not_to_nothing():
    """A stop has no peak to draw a secant to: the search bisects towards it. Before, the stop's
    peak was capped at 1000 x the limit, every secant step came out a few thousandths and passed,
    and the free-space trials ran at s = 0.001 (no exploration) where s = 0.34 was safe."""
    check = PreflightCheck(StoppingTwin(), np.zeros(1), lambda x: (x, None), limit=0.98)
    safe = check.make_safe(np.zeros(1), np.ones(1))
    largest_safe = (0.98 - 0.81) / 0.5
    assert safe.predicted.stop is None and safe.predicted.worst <= 0.98
    assert safe.scale == pytest.approx(largest_safe, abs=0.005 / 0.5)  # within SCALE_TOLERANCE of the limit
    assert safe.checks <= check.max_checks + 2  # the search, after θ + ε and θ themselves



class LimitSwitchTwin:
    """a6 at 0.90 + 0.1 s of its software limit along the scale s, speeds and torques far below
    theirs, the KRC stop past the limit switch (s > 1)."""

    cycle_time = 0.01

    def predict(self, params: np.ndarray, _quaternions) -> PeakRatios:
        position = np.array([*np.zeros(5), 0.90 + 0.1 * params[0], 0.0])
        stop = "a6 reached its software limit (119.5 deg)" if position[5] >= 1.0 else None
        return PeakRatios(np.full(7, 0.5), np.full(7, 0.3), stop, position)


def test_a_sample_is_kept_within_the_limit_of_the_joint_range_too():
    """The limit is a margin for the plant's deviation from the twin: it holds for the software
    position limits as for speeds and torques. Without it the search put case A realistic's samples
    right at the twin's limit switch, and the elastic plant went past it (seed 1, rollout 9 at
    043729b: a6 stopped at its software limit)."""
    check = PreflightCheck(LimitSwitchTwin(), np.zeros(1), lambda x: (x, None), limit=0.98)
    safe = check.make_safe(np.zeros(1), np.full(1, 0.999))  # a6 at 99.99 %: no stop, no margin
    assert safe.predicted.position[5] <= 0.98
    assert safe.scale == pytest.approx((0.98 - 0.90) / 0.1 / 0.999, abs=0.05)
    assert "a6 at 98% of its software limit" in safe.predicted.binding()
    assert safe.record(np.full(1, 0.999))["predicted_position_ratio"][5] == safe.predicted.position[5]

def test_a_theta_over_the_limit_is_pulled_towards_theta0():
    """A θ updated from safe samples need not be safe: then the executed point lies on the segment
    from θ₀ to θ + ε, within the limit, and the search is told its offset from θ."""
    check, theta0 = linear_check(concave=False)
    direction = np.linalg.lstsq(check.twin.matrix, np.ones(7), rcond=None)[0]
    theta = 1.5 * direction  # every joint at 150 %
    assert check.predict(theta).worst > check.limit
    safe = check.make_safe(theta, np.zeros(20))
    executed = theta + safe.noise
    assert safe.anchor == "theta0" and check.predict(executed).worst <= check.limit
    np.testing.assert_allclose(executed, theta0 + safe.scale * (theta - theta0), atol=1e-12)


def test_the_check_leaves_the_search_rng_alone_same_seed_same_executed_noise(setup):
    first = [setup.preflight.make_safe(setup.policy.theta0, sampled(setup, k)).noise for k in range(3)]
    again = [setup.preflight.make_safe(setup.policy.theta0, sampled(setup, k)).noise for k in range(3)]
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)


# -- θ₀ over the limit ------------------------------------------------------------------------------

def test_a_theta0_over_the_limit_refuses_the_trial_with_one_line_naming_the_joint(tmp_path):
    """θ₀ peaks at 94 % of A7's rated speed: with a 90 % limit nothing may move."""
    with pytest.raises(UnsafePolicy, match=r"a7 at 94% of its rated speed \(the pre-flight check allows "
                                           r"90%\); nothing was moved"):
        trial_setup(logic_values(preflight_limit=0.9))
    with pytest.raises(UnsafePolicy):
        run_inprocess_trial(tmp_path / "run", DEMO, {"logic": {"preflight_limit": 0.9}},
                            reward="ground_truth")
    assert not (tmp_path / "run" / "rollouts.jsonl").exists()
    assert trial_setup(logic_values(preflight=False, preflight_limit=0.9)).preflight is None


def test_the_in_process_worker_exits_with_bad_input_before_anything_moves(tmp_path):
    command = [sys.executable, "-m", "bic_ros.experiments.worker", "--run-dir", str(tmp_path / "run"),
               "--demo", str(DEMO), "--seed", "1", "--reward", "ground_truth", "--rollouts", "3",
               "--set", "logic.preflight_limit=0.9"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=120)
    lines = [line for line in result.stdout.splitlines() if "error" in line]
    assert result.returncode == exit_codes.BAD_INPUT, result.stdout + result.stderr
    assert len(lines) == 1 and "a7 at 94% of its rated speed" in lines[0]
    assert not (tmp_path / "run" / "rollouts.jsonl").exists()


# -- journal and determinism ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def checked_runs(tmp_path_factory):
    """Seed 1, ground-truth reward, the check on, rollout 3 an evaluation of θ: twice."""
    runs = []
    for name in ("a", "b"):
        run_dir = tmp_path_factory.mktemp(name) / "run"
        run_inprocess_trial(run_dir, DEMO, {"logic": {"initial_rollouts": 2, "evaluate_every": 3}}, seed=SEED,
                            reward="ground_truth", max_rollouts=4)
        runs.append(read_records(run_dir / "rollouts.jsonl"))
    return runs


def test_the_journal_records_the_prediction_the_executed_peaks_and_the_scaling(checked_runs):
    rollouts = [r for r in checked_runs[0] if r["type"] == "rollout"]
    assert len(rollouts) == 5
    for r in rollouts:
        speed, torque = predicted_peaks(r)
        executed = executed_peaks(r)
        assert speed <= 0.98 and torque <= 0.98 and executed[0] <= 1.0 and executed[1] <= 1.0
        assert abs(executed[0] - speed) <= SPEED_RATIO_BOUND
    scaled = rollouts[1]["preflight"]  # 1.004 of A7's rated speed as drawn
    assert 0 < scaled["scale"] < 1 and scaled["anchor"] == "theta"
    np.testing.assert_allclose(rollouts[1]["noise"], scaled["scale"] * np.asarray(scaled["sampled_noise"]),
                               rtol=1e-12, atol=1e-9)
    assert rollouts[0]["preflight"]["scale"] == 1.0 and rollouts[0]["preflight"]["sampled_noise"] is None
    assert rollouts[3]["evaluation"] and rollouts[3]["preflight"]["checks"] >= 1  # θ_k is checked too


def test_the_search_is_told_the_executed_noise(checked_runs, setup):
    """Replaying the journal's ``noise`` (the executed ε) into a fresh search gives every update's θ;
    the scaled rollout 1 is in the memory of the update after rollout 2."""
    search = PolicySearch.build(search_settings(node_values("power", {"seed": SEED}),
                                                logic_values(initial_rollouts=2)), setup.policy.weights)
    rewards = {}
    for record in checked_runs[0]:
        if record["type"] == "rollout":
            rewards[record["rollout_id"]] = record
        else:
            rollout = rewards[record["rollout_id"]]
            told = search.tell(record["rollout_id"], rollout["reward"], np.asarray(rollout["noise"]))
            np.testing.assert_array_equal(told.theta, record["theta"])
    assert len(rewards) == 5  # 4 counted, and the evaluation (no update)


def test_a_seed_gives_the_same_journal_with_the_check_on(checked_runs):
    first, second = ([without_wall_clock(r) for r in run] for run in checked_runs)
    assert first == second


def test_preflight_fields_round_trip_and_a_record_without_them_reads_as_none(tmp_path):
    header = {"bag_path": str(DEMO), "seed": 1, "n_kernels": 55, "perturbed": ["y", "z"], "gamma": [1.0],
              "n_best": 8, "initial_rollouts": 0, "reward_source": "ground_truth",
              "success_judge": "ground_truth", "noise": "correlated", "beta_mode": "shrink", "tau": 1.0,
              "max_rollouts": 2, "preflight_limit": 0.98}
    check = {"predicted_speed_ratio": [0.5] * 6 + [0.97], "predicted_torque_ratio": [0.3] * 7,
             "predicted_stop": None, "scale": 0.5, "anchor": "theta", "checks": 3, "sampled_noise": [2.0]}
    base = {"type": "rollout", "rollout_id": 0, "phase": "learning", "evaluation": False, "noise": [1.0],
            "theta": [0.0], "beta": 1.0, "wall_time": 1.0, "sim_time": 3.0, "outcome": "NO_CROSSING",
            "distance": None, "reward": 0.0, "discarded": False, "success": False,
            "ground_truth_in_cup": False, "vision": None, "aborted": None, "measured_yz": [],
            "ground_truth": {"peak_joint_speed_ratio": 0.96, "peak_joint_torque_ratio": 0.31}}
    journal = JournalWriter.create(tmp_path, header)
    journal.append({**base, "preflight": check})
    journal.append({**base, "rollout_id": 1, "ground_truth": None})
    first, second = read_records(tmp_path / "rollouts.jsonl")
    assert first["preflight"] == check
    assert predicted_peaks(first) == (0.97, 0.3) and executed_peaks(first) == (0.96, 0.31)
    assert predicted_peaks(second) is None and executed_peaks(second) is None


def test_the_logic_node_refuses_such_a_theta0_in_one_line_with_exit_refused():
    """The graph's logic node sets the trial up in its constructor: refused before any rollout."""
    result = subprocess.run([sys.executable, "-m", "bic_ros.nodes.logic_node", "--ros-args",
                             "-p", f"bag_path:={DEMO}", "-p", "preflight_limit:=0.9"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == exit_codes.REFUSED, result.stdout + result.stderr
    assert result.stderr.strip().splitlines() == [
        "logic: refusing to start: the policy of the demonstration (theta0) is predicted over the KRC "
        "limits: a7 at 94% of its rated speed (the pre-flight check allows 90%); nothing was moved"]


def test_the_safety_summary_counts_rejected_samples_and_the_worst_under_prediction(tmp_path):
    from bic_ros.experiments.preflight_figure import predicted_vs_executed
    from bic_ros.experiments.stats import SafetyRow, summarize_safety

    def row(executed, predicted=None, scale=None):
        return SafetyRow("e", 1, 0, "learning", executed, 0.3, 10.0, 200, None, None, 1,
                         predicted, None if predicted is None else 0.31, scale)

    checked = [row(0.95, 0.96, 1.0), row(0.97, 0.9652, 0.4), row(0.90, 0.90, 0.7)]
    summary = summarize_safety("e", "correlated", checked)
    assert summary.rejected == 2 and summary.worst_under_prediction == pytest.approx(0.0048)
    unchecked = summarize_safety("e", "correlated", [row(0.9)])
    assert unchecked.rejected is None and unchecked.worst_under_prediction is None
    assert predicted_vs_executed(checked, tmp_path / "scatter.png", limit=0.98).stat().st_size > 10_000
    assert predicted_vs_executed([row(0.9)], tmp_path / "none.png") is None
