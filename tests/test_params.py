"""The node parameter schemas (ROS-free): conversion, refusals, completeness, and what ships with them."""

import array
import math
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from bic_ros.params import (CONFIG_DIR, SCHEMAS, Param, ParameterError, load_config_dir, load_params_file,
                            parse_set)
from bic_ros.params.nodes import FRI_SIM, LOGIC, POWER

REPO = Path(__file__).resolve().parents[1]


def test_an_int_for_a_double_is_converted_and_ints_stay_ints():
    assert parse_set(["logic.reward_alpha=50"], SCHEMAS) == {"logic": {"reward_alpha": 50.0}}
    assert type(parse_set(["logic.reward_alpha=50"], SCHEMAS)["logic"]["reward_alpha"]) is float
    stiffness = parse_set(["fri_sim.stiffness=[4000, 4000, 4000, 200, 200, 200]"], SCHEMAS)["fri_sim"]
    stiffness = stiffness["stiffness"]
    assert stiffness == [4000.0] * 3 + [200.0] * 3 and all(type(v) is float for v in stiffness)
    assert type(parse_set(["logic.n_kernels=40"], SCHEMAS)["logic"]["n_kernels"]) is int
    assert FRI_SIM["damping"].check(array.array("d", [0.5] * 6)) == [0.5] * 6  # rclpy's run-time arrays


@pytest.mark.parametrize("item, refusal", [
    ("logic.n_kernels=40.5", r"logic\.n_kernels = 40\.5: an integer is expected .*got the double 40\.5"),
    ("logic.n_kernels=true", r"got the bool True"),
    ("logic.reward_alpha=fast", r"logic\.reward_alpha = 'fast': a double is expected"),
    ("logic.reward_alpha=.nan", r"not a finite number"),
    ("logic.reward_alpha=.inf", r"not a finite number"),
    ("logic.reward_alpha=0", r"out of range; expected \(0, 1e\+06\]"),
    ("fri_sim.stiffness=[5000, 5000, 5000, 300, 300, 301]", r"out of range; expected 6 values, element-wise"),
    ("fri_sim.stiffness=[5000, 5000]", r"got 2 values"),
    ("fri_sim.damping=[0.7, 0.7, 0.7, 0.7, 0.7, .nan]", r"not a finite number"),
    ("fri_sim.stiffness=5000", r"expected a double array"),
    ("power.noise=corelated", r"one of correlated, diagonal \(did you mean correlated\?\)"),
    ("logic.perturbed_dofs=[w]", r"each one of x, y, z"),
    ("logic.n_kernel=40", r"logic has no parameter 'n_kernel' \(did you mean n_kernels\?\)"),
    ("logik.n_kernels=40", r"there is no node 'logik' \(did you mean logic\?\)"),
    ("logic.n_kernels", r"--set wants NODE\.PARAM=VALUE"),
    ("power.gamma_factors=[0.1, ]]", r"the value is not YAML"),
])
def test_a_bad_set_is_one_line_naming_it(item, refusal):
    with pytest.raises(ParameterError, match=refusal) as err:
        parse_set([item], SCHEMAS)
    assert "\n" not in str(err.value)


def test_every_declared_parameter_has_a_description_and_every_number_a_finite_range():
    for schema in SCHEMAS.values():
        for param in schema.params:
            assert len(param.description) > 10, f"{schema.node}.{param.name}"
            if param.element_type in (int, float):
                for i in range(param.length[1] if param.is_array else 1):
                    assert all(math.isfinite(b) for b in param.bounds(i)), f"{schema.node}.{param.name}"


def test_a_number_without_a_range_cannot_be_declared():
    with pytest.raises(TypeError, match="needs a range"):
        Param("gain", 1.0, "a gain with no bounds")
    with pytest.raises(ParameterError, match="out of range"):
        Param("gain", 2.0, "a default outside its own range", low=0.0, high=1.0)


def test_array_descriptions_state_element_ranges_and_units():
    text = FRI_SIM["stiffness"].full_description()
    for fragment in ("N/m", "Nm/rad", "6 values", "[0, 5000]", "[0, 300]"):
        assert fragment in text
    assert FRI_SIM["stiffness"].dynamic and not FRI_SIM["cycle_time"].dynamic


def test_the_lock_step_pacing_parameters_are_declared_as_the_lead_defines_them():
    idle, timeout = FRI_SIM["idle_realtime_factor"], FRI_SIM["lock_step_timeout"]
    assert (idle.default, idle.bounds(), idle.low_open) == (0.0, (0.0, 100.0), False)
    assert (timeout.default, timeout.bounds(), timeout.low_open) == (10.0, (0.0, 3600.0), True)


def test_alpha_z_is_declared_and_reaches_the_dmp():
    from bic_ros.learning.trial import node_values, trial_setup

    assert LOGIC["alpha_z"].default == 25.0
    demo = str(REPO / "data" / "demos" / "teacher_demo")
    for alpha_z in (25.0, 10.0):
        policy = trial_setup(node_values("logic", {"bag_path": demo, "alpha_z": alpha_z})).policy
        assert policy.position_dmp.alpha_z == alpha_z and policy.position_dmp.beta_z == alpha_z / 4


def test_shipped_configuration_names_only_declared_parameters_and_differs_from_the_defaults():
    configured = load_config_dir(CONFIG_DIR, SCHEMAS)  # refuses an undeclared name or a wrong type
    assert configured["fri_sim"] == {"camera_enabled": True}
    for node, values in configured.items():
        for name, value in values.items():
            assert value != SCHEMAS[node][name].ros_default(), f"{node}.{name} repeats its default"


def test_shipped_configuration_is_package_data():
    assert CONFIG_DIR.is_relative_to(REPO / "src" / "bic_ros")
    assert (CONFIG_DIR / "teacher" / "reference_path.yaml").is_file()
    setuptools = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    patterns = setuptools["package-data"]["bic_ros"]
    assert "**/*.yaml" in patterns


def test_interfaces_doc_holds_every_nodes_parameter_table_as_declared():
    doc = (REPO / "docs/interfaces.md").read_text()
    for schema in SCHEMAS.values():
        section = doc.split(f"## {schema.node} (")[1].split("\n## ")[0]
        assert schema.markdown_table() in section, f"docs/interfaces.md: the {schema.node} table is stale"


@pytest.mark.parametrize("text, refusal", [
    ("fri_sim:\n  ros__parameters:\n    seed: [1\n", "is not valid YAML"),
    ("- camera_enabled: true\n", "got a list"),
    ("fri_sim:\n  camera_enabled: true\n", "must hold exactly ros__parameters"),
    ("fri_sm:\n  ros__parameters:\n    camera_enabled: true\n", r"not for node fri_sim \(did you mean"),
    ("fri_sim:\n  ros__parameters:\n    stifness: [1, 2, 3, 4, 5, 6]\n", r"did you mean stiffness\?"),
    ("fri_sim:\n  ros__parameters:\n    cycle_time: .nan\n", "not a finite number"),
])
def test_a_bad_params_file_is_one_line_naming_the_file(tmp_path, text, refusal):
    path = tmp_path / "fri_sim.yaml"
    path.write_text(text)
    with pytest.raises(ParameterError, match=refusal) as err:
        load_params_file(path, FRI_SIM)
    assert str(err.value).startswith(f"params file {path}") and "\n" not in str(err.value)


def test_a_params_file_converts_like_set_and_may_use_the_wildcard(tmp_path):
    path = tmp_path / "power.yaml"
    path.write_text("/**:\n  ros__parameters:\n    beta_growth: 2\n    gamma_factors: [1, 2]\n")
    assert load_params_file(path, POWER) == {"beta_growth": 2.0, "gamma_factors": [1.0, 2.0]}


def test_a_built_package_finds_its_configuration_outside_the_checkout(tmp_path):
    build = tmp_path / "lib"
    subprocess.run([sys.executable, "-c", "from setuptools import setup; setup()", "-q", "build_py",
                    "-d", str(build)], cwd=REPO, check=True, capture_output=True, timeout=120)
    probe = ("from bic_ros.params import CONFIG_DIR, SCHEMAS, load_config_dir; "
             "from bic_ros.nodes.teacher_node import DEFAULT_PATH; "
             "print(CONFIG_DIR, DEFAULT_PATH.is_file(), load_config_dir(CONFIG_DIR, SCHEMAS)['fri_sim'])")
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path,
                         env={**os.environ, "PYTHONPATH": str(build)}, check=True, capture_output=True,
                         text=True, timeout=120).stdout.split(maxsplit=1)
    assert out == [str(build / "bic_ros" / "config"), "True {'camera_enabled': True}\n"]


def test_the_runners_reserved_keys_are_declared_parameters():
    from bic_ros.experiments.config import NODES, RESERVED

    assert set(NODES) <= set(SCHEMAS)
    for key in RESERVED:
        node, _, name = key.partition(".")
        assert name in SCHEMAS[node], key
