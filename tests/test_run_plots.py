"""Per-run plots and the one-run report: drawn from a real (in-process) trial's records; a plot that
fails costs one line and never the records."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from bic_ros import bringup
from bic_ros.experiments import figures, report
from bic_ros.learning.trial import run_inprocess_trial

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "data" / "demos" / "teacher_demo"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("run")
    run_inprocess_trial(run_dir, DEMO, seed=3, reward="ground_truth", max_rollouts=2)
    return run_dir


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_finished_trial_gets_its_learning_curve_and_paths(run_dir):
    written = report.write_run_plots(run_dir)
    assert [p.name for p in written] == ["learning_curve.png", "paths.png"]
    for path in written:
        assert path.parent == run_dir and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(run_dir.glob(".*.tmp"))  # written whole, no temporary left


def test_report_py_reports_one_run(run_dir, tmp_path):
    out = subprocess.run([sys.executable, str(REPO / "scripts" / "report.py"), str(run_dir), "--out",
                          str(tmp_path / "r")], capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 0, out.stderr
    text = (tmp_path / "r" / "REPORT.md").read_text()
    assert "| limit | 2 (2) |" in text and "![paths](paths.png)" in text
    assert (tmp_path / "r" / "learning_curve.png").exists()


def test_a_trial_of_an_experiment_names_its_demonstration_relative_to_the_experiments_repository(
        run_dir, tmp_path, monkeypatch):
    """A trial of an experiment run from a `git archive` names its bag as every checkout has it
    (the repository in its experiment's ``experiment.json``), from any working directory."""
    experiment = tmp_path / "experiment"
    shutil.copytree(run_dir, experiment / "trial_3")
    monkeypatch.chdir(tmp_path)
    alone = report.write_run_report(experiment / "trial_3", tmp_path / "alone").read_text()
    assert f"demonstration `{DEMO}`." in alone  # outside an experiment: the path as recorded
    (experiment / "experiment.json").write_text(json.dumps({"config": {}, "repository": str(REPO)}))
    text = report.write_run_report(experiment / "trial_3", tmp_path / "in_experiment").read_text()
    assert "demonstration `data/demos/teacher_demo`." in text


def test_report_py_refuses_a_directory_that_is_neither_with_one_line(tmp_path):
    out = subprocess.run([sys.executable, str(REPO / "scripts" / "report.py"), str(tmp_path)],
                         capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
    assert "not a results directory" in out.stderr


def test_a_failing_plot_is_one_line_and_leaves_the_records_and_the_earlier_plot(run_dir, monkeypatch, capsys):
    before = {name: digest(run_dir / name) for name in ("rollouts.jsonl", "trial.json", "summary.json")}
    curve = digest(run_dir / "learning_curve.png") if (run_dir / "learning_curve.png").exists() else None

    def broken(*_args, **_kwargs):
        raise RuntimeError("no space left for a figure")

    monkeypatch.setattr(figures, "run_learning_curve", broken)
    bringup.write_plots(run_dir)
    assert capsys.readouterr().out == ("[bringup] plots of the run not written: RuntimeError: "
                                       "no space left for a figure\n")
    assert before == {name: digest(run_dir / name) for name in before}
    if curve is not None:
        assert digest(run_dir / "learning_curve.png") == curve
