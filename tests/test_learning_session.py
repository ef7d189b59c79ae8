"""The learning session without ROS: task rules, the in-process executor, and resume from the journal."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from bic_ros.demo_bag import load_demo
from bic_ros.kuka_fri_sim import SimConfig
from bic_ros.learning.executor import Observation, RolloutInterrupted
from bic_ros.learning.inprocess import InProcessExecutor
from bic_ros.learning.journal import JournalWriter, read_records
from bic_ros.learning.session import LearningSession, LocalSearch, SessionSettings
from bic_ros.learning.task import BallInCupTask
from bic_ros.learning.trial import node_values
from bic_ros.params import SCHEMAS
from bic_ros.params.nodes import sim_config
from bic_ros.params.profiles import load_profile
from bic_ros.policy import BallInCupPolicy
from bic_ros.power.search import PolicySearch, SearchSettings
from bic_ros.power.trial import TrialProgress

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "data" / "demos" / "teacher_demo"


def truth(distance=None, in_cup=False, stop=None):
    return {"crossing_distance": distance, "ball_in_cup": in_cup, "safety_stop": stop}


def seen(outcome, distance=None, in_cup=False):
    return {"outcome": outcome, "distance_m": distance, "ball_in_cup": in_cup}


@pytest.mark.parametrize("observed, expected", [
    (Observation(seen("CROSSING", 0.1, True), truth(0.05, True), None), (np.exp(-100 * 0.01), True, False)),
    (Observation(seen("NO_CROSSING"), truth(), None), (0.0, False, False)),
    (Observation(seen("VISION_LOST"), truth(0.02), None), (None, False, True)),
    (Observation(seen("CROSSING", 0.0, True), truth(0.0, True, "speed"), "safety stop: speed"),
     (0.0, False, False)),
])
def test_the_vision_task_rewards_by_eq_36_discards_lost_rollouts_and_zeroes_stopped_ones(observed, expected):
    result = BallInCupTask("vision", "vision", 100.0).evaluate(observed)
    assert (result["reward"], result["success"], result["discarded"]) == expected


def test_the_ground_truth_task_needs_no_camera_and_refuses_a_rollout_without_truth():
    task = BallInCupTask("ground_truth", "ground_truth")
    result = task.evaluate(Observation(None, truth(-0.03, True), None))
    assert result["reward"] == np.exp(-100 * 0.03**2) and result["success"] and not task.needs_vision
    with pytest.raises(ValueError, match="real robot"):
        task.evaluate(Observation(None, None, None))
    with pytest.raises(ValueError):
        BallInCupTask("vision", "oracle")
    with pytest.raises(ValueError):
        BallInCupTask(alpha=float("nan"))


def test_the_learning_core_imports_no_ros():
    import subprocess
    code = ("import sys, bic_ros.learning.session, bic_ros.learning.inprocess, bic_ros.power.search;"
            "sys.exit(any(m.split('.')[0] in ('rclpy', 'rosidl_runtime_py') for m in sys.modules))")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def build_session(run_dir: Path, executor, seed=3, max_rollouts=4, resume=False):
    policy = BallInCupPolicy(load_demo(DEMO), 55)
    policy_search = PolicySearch.build(SearchSettings(n_best=8, n_initial=2, seed=seed), policy.weights)
    gamma = policy_search.gamma
    search = LocalSearch(policy_search, run_dir / "power_state.npz")
    if resume:
        journal, _, records = JournalWriter.resume(run_dir)
    else:
        header = {"bag_path": str(DEMO), "seed": seed, "n_kernels": 55, "perturbed": ["y", "z"],
                  "gamma": gamma.tolist(), "n_best": 8, "initial_rollouts": 2,
                  "reward_source": "ground_truth", "success_judge": "ground_truth", "noise": "correlated",
                  "beta_mode": "shrink", "tau": policy.tau, "max_rollouts": max_rollouts}
        journal, records = JournalWriter.create(run_dir, header), []
    return LearningSession(policy, BallInCupTask("ground_truth", "ground_truth"), executor, search, journal,
                           TrialProgress(5, 10, max_rollouts), SessionSettings(),
                           records=records)


class Flaky:
    """An executor that is interrupted once, at its second rollout."""

    def __init__(self, inner):
        self.inner, self.calls, self.cycle_time = inner, 0, inner.cycle_time

    def perform(self, *args):
        self.calls += 1
        if self.calls == 2:
            raise RolloutInterrupted("a node restarted")
        return self.inner.perform(*args)


def test_an_in_process_trial_runs_records_and_resumes_to_the_same_journal(tmp_path):
    """Two rollouts (one interrupted and repeated), a stop, then a resumed session: the journal
    equals that of one run of four but for the wall clock and the attempts."""
    executor = InProcessExecutor(SimConfig(camera_enabled=False, seed=3))
    whole = build_session(tmp_path / "whole", executor, max_rollouts=4)
    summary = whole.run()
    assert summary["rollouts"] == 4 and summary["rollouts_recorded"] == 4
    records = read_records(tmp_path / "whole" / "rollouts.jsonl")
    rollouts = [r for r in records if r["type"] == "rollout"]
    assert [r["phase"] for r in rollouts] == ["initial", "initial", "learning", "learning"]
    assert all(r["aborted"] is None and len(r["measured_t"]) == len(r["measured_yz"]) > 100 for r in rollouts)
    # no update in the initial phase
    np.testing.assert_array_equal(rollouts[0]["theta"], rollouts[1]["theta"])
    assert rollouts[2]["theta"] != rollouts[1]["theta"]

    flaky = Flaky(InProcessExecutor(SimConfig(camera_enabled=False, seed=3)))
    first = build_session(tmp_path / "split", flaky, max_rollouts=2)
    first.run()
    assert [r["attempts"] for r in read_records(tmp_path / "split" / "rollouts.jsonl")
            if r["type"] == "rollout"] == [1, 2]
    second = build_session(tmp_path / "split", flaky.inner, max_rollouts=4, resume=True)
    second.run()
    split = [r for r in read_records(tmp_path / "split" / "rollouts.jsonl")]
    for a, b in zip(records, split, strict=True):
        differs = {k for k in a if a[k] != b.get(k)}
        assert differs <= {"wall_time", "attempts"}, (a["type"], a["rollout_id"], differs)


def test_a_realistic_trial_resumed_by_a_new_simulator_continues_as_the_uninterrupted_one(tmp_path):
    """As a trial resumed in a new process: the realistic arm (friction, model error, elastic
    joints) leaves the move to the start pose off q0, which once made every rollout depend on the
    ones before it in the same simulator."""
    values = node_values("fri_sim", load_profile("realistic", SCHEMAS)["fri_sim"],
                         {"seed": 3, "camera_enabled": False})
    def new_simulator():
        return InProcessExecutor(sim_config(values))

    build_session(tmp_path / "whole", new_simulator(), max_rollouts=4).run()
    build_session(tmp_path / "split", new_simulator(), max_rollouts=2).run()
    build_session(tmp_path / "split", new_simulator(), max_rollouts=4, resume=True).run()
    records, split = (read_records(tmp_path / name / "rollouts.jsonl") for name in ("whole", "split"))
    assert [r["type"] for r in records].count("rollout") == 4
    clock = ("time", "crossing_time")  # the new simulator's clock started again at 0: only that differs
    for a, b in zip(records, split, strict=True):
        if a["type"] == "rollout":
            truths = a.pop("ground_truth"), b.pop("ground_truth")
            assert [{k: v for k, v in t.items() if k not in clock} for t in truths][0] == \
                [{k: v for k, v in t.items() if k not in clock} for t in truths][1]
            assert truths[0]["time"] - truths[0]["crossing_time"] == \
                pytest.approx(truths[1]["time"] - truths[1]["crossing_time"], abs=1e-9)
        differs = {k for k in a if a[k] != b.get(k)}
        assert differs <= {"wall_time"}, (a["type"], a["rollout_id"], differs)


def test_a_session_refuses_a_pre_flight_twin_of_another_cycle_than_the_robot(tmp_path):
    """The twin must run the commanded path at the robot's FRI cycle, or it predicts another motion."""
    from bic_ros.learning.preflight import ArmTwin, PreflightCheck

    executor = InProcessExecutor(SimConfig(camera_enabled=False, cycle_time=0.005))
    twin = ArmTwin()
    session_parts = build_session(tmp_path, InProcessExecutor(SimConfig(camera_enabled=False)))
    check = PreflightCheck(twin, session_parts.policy.theta0, session_parts.commanded_path)
    with pytest.raises(RuntimeError, match="0.01 s cycle, the robot 0.005 s"):
        LearningSession(session_parts.policy, session_parts.task, executor, session_parts.search,
                        session_parts.journal, session_parts.progress, SessionSettings(), preflight=check)
