"""Logic node: the learning session of one trial, run through the node graph.

A thin adapter. The trial — sample, perform, evaluate, record, update, the thesis' trial rules,
the journal and resume — is :class:`bic_ros.learning.session.LearningSession` (no ROS); this node
gives it its parameters (:func:`bic_ros.learning.trial.trial_setup`), the graph's rollout executor
(:class:`~bic_ros.nodes.graph_executor.GraphExecutor`: FRI, vision, the simulator's scene
services) and the PoWER node as its policy search, and it reports: every state change on
``/logic/state``, every rollout on ``/logic/episode``. ``/logic/evaluate`` makes the next rollout
an evaluation (no noise, no update).

The flow is the thesis' Figure 25: learn the DMP (eq 14) → wait for the FRI and PoWER nodes →
per rollout: noise → move to start → steady the ball → execute the perturbed DMP, one commanded
pose per FRI cycle → the vision outcome → reward (eq 36) → PoWER update → report, until converged
(5 successes in a row), failed (10 rollouts in a row outside the j best) or the rollout limit.

The node runs its own loop (:meth:`LogicNode.run`), spinning the executor that holds it until
each step's answer arrived; nothing waits inside a callback.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import String
from std_srvs.srv import Trigger

from bic_ros import exit_codes
from bic_ros.learning.executor import RolloutInterrupted
from bic_ros.learning.journal import JournalWriter
from bic_ros.learning.session import LearningSession, describe
from bic_ros.learning.trial import resumed_journal, trial_setup
from bic_ros.nodes._main import run_node
from bic_ros.nodes.hot_path import LatestClock
from bic_ros.nodes._parameters import declare_parameters
from bic_ros.nodes.graph_executor import GraphExecutor, NodeUnavailable
from bic_ros.nodes.messages import report
from bic_ros.nodes.power_client import PowerClient, PowerError, PowerNodeSearch
from bic_ros.params.nodes import LOGIC
from bic_ros.ros_env import bic_ros_home
from bic_ros.nodes.qos import LATCHED



class LogicNode(Node):
    """See the module docstring. ``ValueError`` from the constructor = refuse to start."""

    def __init__(self, **kwargs):
        super().__init__("logic", **kwargs)
        self._sim_clock = LatestClock(self)  # report stamps in sim time, no wake-up per /clock
        self.values = declare_parameters(self, LOGIC)
        self.run_dir = Path(self.values["run_dir"]
                            or bic_ros_home() / "runs" / time.strftime("%Y%m%d_%H%M%S"))
        self.setup = trial_setup(self.values)  # ValueError names the problem (bag, kernels, γ factors)
        # A damaged journal, or a resume with other settings, is refused here: before anything moves.
        self.journal, self._records = resumed_journal(self.run_dir, self.values["resume"], self.setup.header,
                                                      self.get_logger().warning)
        policy = self.setup.policy
        self.get_logger().info(
            f"learned the DMP from {self.values['bag_path']}: tau {policy.tau:.3f} s, "
            f"{policy.n_kernels} kernels, "
            f"perturbing {'/'.join(policy.perturbed)} ({policy.theta0.size} parameters)")
        self._state_pub = self.create_publisher(String, "/logic/state", LATCHED)
        self._episode_pub = self.create_publisher(DiagnosticArray, "/logic/episode", QoSProfile(depth=100))
        self._ball_ready = False
        if not self.values["scene"]:
            self.create_service(Trigger, "/logic/ball_ready", self._on_ball_ready)
        self.graph_executor = GraphExecutor(self, self._spin, self.values["service_timeout"],
                                            self.values["rollout_timeout"],
                                            steady_ball=None if self.values["scene"] else self._ask_operator)
        self.power = PowerClient(self)
        self.create_service(Trigger, "/logic/evaluate", self._on_evaluate)
        self.session: LearningSession | None = None
        self._evaluation_requested = False
        self.spin_once = None
        self.summary: dict | None = None

    @property
    def policy(self):
        return self.setup.policy

    @property
    def streamer(self):
        """The FRI streamer of the rollouts (tests watch it to interrupt a rollout mid-stream)."""
        return self.graph_executor.streamer

    def _spin(self, timeout: float) -> None:
        self.spin_once(timeout)

    # -- the operator (a robot without the simulator's scene services) -----------------------
    def _ask_operator(self) -> None:
        """Wait until the operator has steadied the ball under the cup and said so."""
        self._ball_ready, rollout_state = False, self.state
        self.set_state("waiting for the operator: steady the ball under the cup, then call /logic/ball_ready "
                       "(bringup: press ENTER)")
        while not self._ball_ready:
            self.spin_once(0.05)
        self.set_state(rollout_state)

    def _on_ball_ready(self, _request, response):
        self._ball_ready = True
        response.success, response.message = True, "the next rollout starts"
        return response

    # -- reports -----------------------------------------------------------------------------
    def set_state(self, state: str):
        self.state = state
        self._state_pub.publish(String(data=state))
        self.get_logger().info(f"state: {state}")

    def _log(self, level: str, text: str) -> None:
        # one call site per severity: rclpy refuses a call site whose severity changes
        logger = self.get_logger()
        if level == "error":
            logger.error(text)
        elif level == "warning":
            logger.warning(text)
        else:
            logger.info(text)

    def _on_evaluate(self, _request, response):
        if self.session is not None:
            self.session.evaluation_requested = True
        else:
            self._evaluation_requested = True
        response.success, response.message = True, "the next rollout is an evaluation (no noise, no update)"
        return response

    def _report(self, record: dict, in_best: bool | None, session: LearningSession) -> None:
        truth = record["ground_truth"] or {}
        values = {"rollout": record["rollout_id"], "phase": record["phase"], "outcome": record["outcome"],
                  "reward": record["reward"], "distance_m": record["distance"], "success": record["success"],
                  "discarded": record["discarded"], "in_best": in_best, "beta": session.beta,
                  "ground_truth_in_cup": record["ground_truth_in_cup"],
                  "ground_truth_distance_m": truth.get("crossing_distance"),
                  "peak_joint_speed_ratio": truth.get("peak_joint_speed_ratio"),
                  "aborted": record["aborted"], "counted_rollouts": session.progress.rollouts,
                  "success_streak": session.progress.streak, "wall_time_s": round(record["wall_time"], 3),
                  "sim_time_s": round(record["sim_time"], 3)}
        if "miss_x" in record:  # free space: the x miss the reward read, and the truth's
            values.update(miss_x_m=record["miss_x"], ground_truth_miss_x_m=truth.get("crossing_x_distance"))
        level = DiagnosticStatus.WARN if record["discarded"] or record["aborted"] else DiagnosticStatus.OK
        self._episode_pub.publish(report("logic/episode", record["outcome"], values, level=level,
                                         stamp=self._sim_clock.now()))
        self.get_logger().info(f"{describe(record)} beta={session.beta:.3g}")

    # -- the trial ---------------------------------------------------------------------------
    def run(self, spin_once) -> dict:
        """Run the trial to its end; ``spin_once(timeout)`` spins the executor holding this node."""
        self.spin_once = spin_once
        self.set_state("waiting_for_nodes")
        self.graph_executor.wait_for_robot()
        search = PowerNodeSearch(self.power, spin_once, {
            "n_kernels": self.values["n_kernels"], "theta0": self.setup.policy.theta0,
            "n_best": self.values["n_best"], "n_initial": self.values["initial_rollouts"]})
        self.session = LearningSession(
            self.setup.policy, self.setup.task, self.graph_executor, search, self.journal,
            self.setup.progress,
            self.setup.settings, records=self._records, log=self._log, on_record=self._report,
            on_state=self.set_state,
            new_journal=lambda trial_settings: JournalWriter.create(
                self.run_dir, {**self.setup.header, **trial_settings}),
            preflight=self.setup.preflight)
        self.session.evaluation_requested = self._evaluation_requested
        self.summary = self.session.run()
        return self.summary


def run_trial(node: LogicNode, executor) -> int:
    """Run the trial; the exit code follows :mod:`bic_ros.exit_codes`.

    SIGINT/SIGTERM end the trial where it is: every finished rollout is in the journal and the
    rollout under way is redone by ``resume:=true``; ``run_node`` turns them into 130/143.
    """
    try:
        summary = node.run(lambda t: executor.spin_once(timeout_sec=t))
    except (NodeUnavailable, PowerError, RolloutInterrupted, RuntimeError) as err:
        if not node.context.ok():  # the error is the shutdown itself (SIGTERM mid-call)
            raise ExternalShutdownException() from None
        node.get_logger().error(f"trial stopped: {err}")
        return exit_codes.TRIAL_FAILED
    print(f"logic: trial {summary['outcome']} after {summary['rollouts']} counted rollouts "
          f"({summary['rollouts_recorded']} recorded); summary in {node.run_dir / 'summary.json'}",
          flush=True)
    return exit_codes.OK


def main(argv=None):
    return run_node(LogicNode, "logic", argv, body=run_trial)


if __name__ == "__main__":
    sys.exit(main(sys.argv))
