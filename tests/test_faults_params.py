"""Fault injection, parameters: NaN, typos, mistyped values, bad params files: one line, nothing moved."""

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters, SetParameters
from rclpy.parameter import Parameter

from bic_ros import exit_codes
from bic_ros.experiments.config import ConfigError, parse_config
from bic_ros.nodes.fri_sim_node import FriSimNode
from bic_ros.nodes.logic_node import LogicNode
from bic_ros.nodes.power_node import PowerNode
from bic_ros.nodes.recorder_node import RecorderNode
from bic_ros.nodes.teacher_node import TeacherNode
from bic_ros.nodes.vision_node import VisionNode

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "data" / "demos" / "teacher_demo"


def run(args: list[str], timeout: float = 60.0) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.run([sys.executable, *args], cwd=REPO, env=env, capture_output=True, text=True,
                          timeout=timeout)


def bringup(*args: str) -> subprocess.CompletedProcess:
    return run(["scripts/bringup.py", "--headless", "--reward", "ground_truth", "--rollouts", "1", *args])


def assert_refused_in_one_line(result: subprocess.CompletedProcess, *fragments: str) -> str:
    errors = result.stderr.strip().splitlines()
    assert result.returncode == exit_codes.BAD_INPUT, result.stdout + result.stderr
    assert len(errors) == 1, result.stderr
    assert "started" not in result.stdout, "a process was started before the refusal"
    for fragment in fragments:
        assert fragment in errors[0]
    return errors[0]


@pytest.mark.parametrize("value", [".nan", ".inf"])
def test_bringup_set_nan_or_inf(value):
    """bringup --set logic.reward_alpha=.nan/.inf -> one line, exit 2, no process started"""
    result = bringup("--demo", str(DEMO), "--set", f"logic.reward_alpha={value}")
    assert_refused_in_one_line(result, "logic.reward_alpha", "not a finite number", "(0, 1e+06]")


def test_bringup_set_typo():
    """bringup --set logic.n_kernel=40 (typo) -> one line naming n_kernels, exit 2, nothing started"""
    result = bringup("--demo", str(DEMO), "--set", "logic.n_kernel=40")
    assert_refused_in_one_line(result, "no parameter 'n_kernel'", "did you mean n_kernels?")


@pytest.mark.parametrize("item, fragment", [
    ("logic.reward_alpha=fast", "logic.reward_alpha = 'fast': a double is expected"),
    ("fri_sim.stiffness=[5000, 5000, 5000, 300, 300]", "got 5 values"),
])
def test_bringup_set_wrong_type_or_value(item, fragment):
    """bringup --set with a wrong type or array length -> one line naming the parameter, exit 2"""
    assert_refused_in_one_line(bringup("--demo", str(DEMO), "--set", item), fragment)


@pytest.mark.parametrize("script", ["scripts/bench_learning.py", "scripts/bench_twin.py"])
@pytest.mark.parametrize("item, fragment", [
    ("logic.n_kernel=40", "did you mean n_kernels?"),
    ("logic.initial_rollouts=many", "an integer is expected"),
    ("initial_rollouts", "--set wants NODE.PARAM=VALUE"),
])
def test_bench_set_is_checked_before_anything_runs(script, item, fragment):
    """a benchmark's --set with a typo, a wrong type or no node -> one line, exit 2, no trial run"""
    result = run([script, "--set", item])
    assert_refused_in_one_line(result, script.split("/")[1].removesuffix(".py"), fragment)
    assert "trial" not in result.stdout


INT_FOR_DOUBLE = ["logic.reward_alpha=50", "fri_sim.stiffness=[4000, 4000, 4000, 200, 200, 200]"]


@pytest.mark.parametrize("item", INT_FOR_DOUBLE, ids=["int_for_double", "int_list_for_double_array"])
def test_bringup_set_int_for_double_is_accepted(item, tmp_path):
    """bringup --set logic.reward_alpha=50 or an int list for stiffness -> accepted (the next check speaks)"""
    result = bringup("--demo", str(tmp_path / "missing_bag"), "--set", item)
    assert_refused_in_one_line(result, "demonstration bag", "does not exist")


@pytest.mark.parametrize("text, fragment", [
    ("fri_sim:\n  ros__parameters:\n    seed: [1\n", "is not valid YAML"),
    ("fri_sim:\n  camera_enabled: true\n", "must hold exactly ros__parameters"),
    ("fri_sim:\n  ros__parameters:\n    stifness: [1, 2, 3, 4, 5, 6]\n", "did you mean stiffness?"),
])
def test_bringup_bad_params_file(tmp_path, text, fragment):
    """bringup --config-dir with a non-YAML, mis-structured or misspelt params file -> one line naming it"""
    (tmp_path / "fri_sim.yaml").write_text(text)
    result = bringup("--demo", str(DEMO), "--config-dir", str(tmp_path))
    line = assert_refused_in_one_line(result, str(tmp_path / "fri_sim.yaml"), fragment)
    assert line.startswith("bringup: params file ")


def test_logic_node_started_with_nan_refuses():
    """python -m bic_ros.nodes.logic_node -p reward_alpha:=.nan -> one line, exit 3 (refused)"""
    result = run(["-m", "bic_ros.nodes.logic_node", "--ros-args", "-p", f"bag_path:={DEMO}",
                  "-p", "reward_alpha:=.nan"])
    assert result.returncode == exit_codes.REFUSED
    assert result.stderr.strip().splitlines() == [
        "logic: refusing to start: logic.reward_alpha = nan: not a finite number; expected (0, 1e+06]"]


def _node(factory, ros_context, **values):
    overrides = [Parameter(name, value=value) for name, value in values.items()]
    return factory(context=ros_context, parameter_overrides=overrides)


@pytest.mark.parametrize("factory, name", [
    (FriSimNode, "settle_time"), (LogicNode, "reward_alpha"), (PowerNode, "beta_growth"),
    (TeacherNode, "tremor_std"),
])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_node_refuses_nan_or_inf(ros_context, factory, name, bad):
    """a float parameter of each node set to NaN or inf -> one-line ValueError naming it, nothing built"""
    with pytest.raises(ValueError, match=rf"\.{name} = {bad}: not a finite number") as err:
        _node(factory, ros_context, **{name: bad})
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("factory, values, fragment", [
    (VisionNode, dict(in_cup_frames=0), "vision.in_cup_frames = 0: out of range; expected [1, 1000]"),
    (RecorderNode, dict(interactive="yes"), "recorder.interactive"),
    (LogicNode, dict(reward_alpha=50), "logic.reward_alpha = 50: double declared; write 50.0"),
    (FriSimNode, dict(stiffness=[4000] * 3 + [200] * 3),
     "fri_sim.stiffness = [4000, 4000, 4000, 200, 200, 200]: double array declared"),
    (LogicNode, dict(n_kernel=40), "logic has no parameter 'n_kernel' (did you mean n_kernels?)"),
])
def test_node_refuses_wrong_types_and_unknown_names(ros_context, factory, values, fragment):
    """a node started with a mistyped, out-of-range or unknown parameter -> ValueError of one line"""
    with pytest.raises(ValueError) as err:
        _node(factory, ros_context, **values)
    assert fragment in str(err.value) and "\n" not in str(err.value)


def test_descriptors_are_visible_through_describe_parameters(ros_context, executor, make_node, spin_until):
    """DescribeParameters on /fri_sim -> stiffness with units and element ranges, scalar ranges, read-only"""
    executor.add_node(_node(FriSimNode, ros_context, idle_realtime_factor=0.0))
    client = make_node("describer").create_client(DescribeParameters, "/fri_sim/describe_parameters")
    spin_until(client.service_is_ready, what="/fri_sim/describe_parameters")
    names = ["stiffness", "lock_step_timeout", "handshake_cycles"]
    future = client.call_async(DescribeParameters.Request(names=names))
    spin_until(future.done, timeout=10, what="the descriptors")
    stiffness, timeout, handshake = future.result().descriptors
    assert stiffness.type == ParameterType.PARAMETER_DOUBLE_ARRAY and stiffness.dynamic_typing is False
    for text in ("N/m", "Nm/rad", "6 values", "[0, 5000]", "[0, 300]"):
        assert text in stiffness.description
    assert not stiffness.read_only and timeout.read_only
    fp = timeout.floating_point_range[0]
    assert (fp.from_value, fp.to_value) == (0.0, 3600.0) and "(0, 3600]" in timeout.additional_constraints
    assert (handshake.integer_range[0].from_value, handshake.integer_range[0].to_value) == (1, 1000)


def test_run_time_set_is_checked(ros_context, executor, make_node, spin_until):
    """param set of a NaN stiffness element or of a read-only parameter -> refused, the running value kept"""
    sim = _node(FriSimNode, ros_context, idle_realtime_factor=0.0)
    executor.add_node(sim)
    client = make_node("setter").create_client(SetParameters, "/fri_sim/set_parameters")
    spin_until(client.service_is_ready, what="/fri_sim/set_parameters")

    def set_remotely(name, value):
        """Through the service, as ros2 param set does (arrays arrive as array.array)."""
        request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        future = client.call_async(request)
        spin_until(future.done, timeout=10, what=f"setting {name}")
        return future.result().results[0]

    before = list(sim.sim.controller.stiffness)
    nan_result = set_remotely("stiffness", [5000.0] * 3 + [300.0, 300.0, math.nan])
    read_only_result = set_remotely("cycle_time", 0.02)
    assert not nan_result.successful and "not a finite number" in nan_result.reason
    assert not read_only_result.successful and list(sim.sim.controller.stiffness) == before
    assert set_remotely("stiffness", [4000.0] * 3 + [200.0] * 3).successful
    assert list(sim.sim.controller.stiffness) == [4000.0] * 3 + [200.0] * 3


def _experiment(**set_entries) -> dict:
    return {"name": "x", "trials": 1, "first_seed": 1, "rollouts": 2, "reward": "vision", "demo": "record",
            "set": set_entries}


def test_experiment_set_keys_are_checked():
    """experiment config set: with a typo or NaN -> one-line ConfigError; an int for a double -> converted"""
    with pytest.raises(ConfigError, match=r"no parameter 'reward_alfa' \(did you mean reward_alpha\?\)"):
        parse_config(_experiment(**{"logic.reward_alfa": 50}))
    with pytest.raises(ConfigError, match="not a finite number"):
        parse_config(_experiment(**{"logic.reward_alpha": math.nan}))
    config = parse_config(_experiment(**{"logic.reward_alpha": 50}))
    assert config.overrides == {"logic.reward_alpha": 50.0}
    assert config.set_arguments() == ["--set", "logic.reward_alpha=50.0"]


def test_a_float_written_without_a_dot_is_a_float():
    """--set or an experiment's set: of 1e-5 (no dot) -> a double, as rcl reads it; 1e-5x refused.

    YAML 1.1 reads ``1e-05`` as a string, and ``json.dumps(1e-05)`` writes it so: an experiment's
    ``set: {fri_sim.joint_position_noise: 1.0e-5}`` reached the worker as the string '1e-05' and every
    trial was refused. Values are read as YAML 1.2 (and rcl) read them."""
    from bic_ros.experiments import worker
    from bic_ros.params import SCHEMAS as NODE_SCHEMAS
    from bic_ros.params import ParameterError
    from bic_ros.params.launch import parse_set

    items = ["fri_sim.joint_position_noise=1e-5", "fri_sim.joint_stiffness=[1e4, 1E4, 2e+3, 1, 2, 3, 4]"]
    assert parse_set(items, NODE_SCHEMAS) == {"fri_sim": {"joint_position_noise": 1e-5,
                                                    "joint_stiffness": [1e4, 1e4, 2e3, 1.0, 2.0, 3.0, 4.0]}}
    config = parse_config(_experiment(**{"fri_sim.joint_position_noise": 1.0e-5}))
    args = config.set_arguments()
    assert args == ["--set", "fri_sim.joint_position_noise=1e-05"]
    values = worker.parse_args(["--run-dir", "r", "--demo", "b", "--seed", "1", "--reward", "vision",
                                "--rollouts", "2", *args]).set
    assert parse_set(values, NODE_SCHEMAS) == {"fri_sim": {"joint_position_noise": 1e-5}}
    with pytest.raises(ParameterError, match="a double is expected"):
        parse_set(["fri_sim.joint_position_noise=1e-5x"], NODE_SCHEMAS)
