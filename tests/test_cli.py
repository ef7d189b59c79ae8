"""Bad command lines of the scripts: one line on stderr, exit code 2, nothing simulated or written.

Each case once let the script start work (a simulation, nodes, a trial) or end in a traceback.
"""

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bic_ros import exit_codes
from bic_ros.cli import (ArgumentParser, domain_id, existing_path, non_negative_float, non_negative_int,
                         positive_float, positive_int)

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "data" / "demos" / "teacher_demo"
#: A bad command line is refused at parse time or after reading its inputs: seconds, not a run.
REFUSAL_S = 30.0


def test_a_usage_error_is_one_line_naming_help(capsys):
    p = ArgumentParser(prog="tool")
    p.add_argument("--n", type=positive_int)
    with pytest.raises(SystemExit) as exit_:
        p.parse_args(["--n", "0"])
    assert exit_.value.code == exit_codes.BAD_INPUT
    assert capsys.readouterr().err == "tool: error: argument --n: must be >= 1, got 0 (see tool --help)\n"


@pytest.mark.parametrize("convert, good, bad", [
    (positive_int, [("1", 1), ("40", 40)], ["0", "-3", "abc", "1.5"]),
    (non_negative_int, [("0", 0), ("7", 7)], ["-1", "x"]),
    (positive_float, [("0.5", 0.5), ("1e-3", 1e-3)], ["0", "-1", "nan", "inf", "fast"]),
    (non_negative_float, [("0", 0.0), ("2.5", 2.5)], ["-0.1", "nan"]),
    (domain_id, [("0", 0), ("232", 232)], ["233", "-1"]),
])
def test_converters_accept_their_range_and_refuse_the_rest(convert, good, bad):
    for text, value in good:
        assert convert(text) == value and type(convert(text)) is type(value)
    for text in bad:
        with pytest.raises(argparse.ArgumentTypeError):
            convert(text)


def test_existing_path(tmp_path):
    assert existing_path(str(tmp_path)) == tmp_path
    with pytest.raises(argparse.ArgumentTypeError, match="does not exist"):
        existing_path(str(tmp_path / "missing"))


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("bad_inputs")
    (root / "not_a_bag").mkdir()
    (root / "typo_path.yaml").write_text("strokes: [[0.3, 0.1, 0.0]]\nhold_tme: 1.0\n")
    (root / "not_mcap.mcap").write_text("not an MCAP file\n")
    (root / "a_file").write_text("")
    (root / "broken.yaml").write_text("name: x\ntrials: [1, 2\n")
    (root / "demo_not_a_bag.yaml").write_text(
        "name: bad_demo\ntrials: 1\nfirst_seed: 1\nrollouts: 2\nreward: vision\n"
        f"demo: {root / 'not_a_bag'}\n")
    return {p.stem: p for p in root.iterdir()}


CASES = [  # script, arguments ({name} from the inputs fixture), a fragment of the one line
    ("bench_sim.py", ["--repeats", "0", "--only", "node"], "--repeats: must be >= 1"),
    ("bench_sim.py", ["--domain-id", "300", "--only", "node"], "a ROS domain id is 0-232"),
    ("bench_sim.py", ["--against", "no_such_commit", "--only", "node"], "is not a commit"),
    ("bench_twin.py", ["--profile", "bogus"], "invalid choice"),
    ("bench_twin.py", ["--demo", "/no/such/bag"], "does not exist"),
    ("bench_twin.py", ["--against", "no_such_commit", "--rollouts", "1"], "is not a commit"),
    ("bench_learning.py", ["--rollouts", "-3"], "--rollouts: must be >= 1"),
    ("bench_foxglove.py", ["--repeats", "0"], "--repeats: must be >= 1"),
    ("bench_power.py", ["--steps", "0"], "--steps: must be >= 1"),
    ("bench_preflight.py", ["--max-draws", "0"], "--max-draws: must be >= 1"),
    ("bench_vision.py", ["--rounds", "0", "--kinect-cost"], "--rounds: must be >= 1"),
    ("bench_vision_fused.py", ["--save-views", "{a_file}"], "is a file, not a directory"),
    ("bench_vision_fused.py", ["--kinect", "-3"], "--kinect: must be >= 0"),
    ("bench_dds.py", ["--bogus"], "unrecognized arguments"),
    ("bench_dmp.py", ["--repeats", "0"], "unrecognized arguments"),
    ("find_teacher_path.py", ["--start", "{typo_path}"], "unknown teacher path keys"),
    ("find_teacher_path.py", ["--trials", "0"], "--trials: must be >= 1"),
    ("foxglove_snapshot.py", ["{not_mcap}", "{a_file}.png"], "not a bridge recording"),
    ("report.py", ["{not_a_bag}", "--replays", "-3"], "--replays: must be >= 1"),
    ("run_experiment.py", ["--config", "{broken}"], "is not valid YAML"),
    ("run_experiment.py", ["--config", "{demo_not_a_bag}", "--out", "{not_a_bag}/results"],
     "is not a complete rosbag2 bag"),
    ("run_experiment.py", ["--config", "{broken}", "--jobs", "0"], "--jobs: must be >= 1"),
    ("via_point.py", ["--seeds", "0"], "--seeds: must be >= 1"),
    ("teacher_landing.py", ["--seeds", "0", "--out", "{not_a_bag}"], "--seeds: must be >= 1"),
    ("sensitivity.py", ["--replays", "0", "--out", "{not_a_bag}"], "--replays: must be >= 1"),
    ("echo.py", ["/bad topic!"], "is not a topic name"),
    ("echo.py", ["--timeout", "-1", "/x"], "--timeout: must be >= 0"),
    ("bringup.py", ["--headless", "--demo", "{not_a_bag}"], "is not a complete rosbag2 bag"),
    ("bringup.py", ["--headless", "--record-only", "--demo-attempts", "0"], "--demo-attempts: must be >= 1"),
]


@pytest.mark.parametrize("script, arguments, fragment", CASES,
                         ids=[f"{c[0].removesuffix('.py')}:{' '.join(c[1])}" for c in CASES])
def test_a_bad_command_line_is_refused_in_one_line(script, arguments, fragment, inputs, tmp_path):
    args = [a.format_map({k: str(v) for k, v in inputs.items()}) for a in arguments]
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "ROS_DOMAIN_ID": "93", "BIC_ROS_HOME": str(tmp_path),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "MUJOCO_GL": "egl"}
    started = time.monotonic()
    done = subprocess.run([sys.executable, str(REPO / "scripts" / script), *args], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    errors = done.stderr.strip().splitlines()
    assert done.returncode == exit_codes.BAD_INPUT, done.stdout + done.stderr
    assert len(errors) == 1 and fragment in errors[0], done.stderr
    assert "Traceback" not in done.stderr
    assert "started" not in done.stdout, "a process was started before the refusal"
    assert time.monotonic() - started < REFUSAL_S, "it worked before it refused"
    assert not (inputs["not_a_bag"] / "results").exists(), "a results directory was made"
    assert not any(inputs["not_a_bag"].iterdir()), "something was written"
