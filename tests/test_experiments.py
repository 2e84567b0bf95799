"""Fig. 1, the benchmark, the CLI and the project's own promises (README, CI)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from eval.bench import run_bench
from eval.fig1 import write_fig1

ROOT = Path(__file__).resolve().parents[1]


def test_fig1_position_control_feels_more_than_twice_the_force(tmp_path):
    summary = write_fig1(tmp_path)
    on_disk = json.loads((tmp_path / "position_vs_effort.json").read_text())
    assert on_disk == summary
    assert {"peak_force_position_N", "peak_force_effort_N", "ratio"} <= set(summary)
    assert summary["ratio"] == pytest.approx(summary["peak_force_position_N"] / summary["peak_force_effort_N"])
    assert summary["ratio"] >= 2.0
    assert summary["peak_force_effort_N"] > summary["preload_N"]  # the push did reach the finger
    # the paper's feedback term makes the finger more compliant than feed-forward alone
    assert summary["peak_force_effort_N"] < summary["peak_force_effort_no_feedback_N"]
    assert (tmp_path / "position_vs_effort.png").stat().st_size > 10_000


def test_bench_reports_its_figures_from_one_run():
    figures = run_bench()
    assert figures["physics_steps_per_s"] > 0 and figures["world_steps_per_s"] > 0
    assert figures["world_over_physics"] == pytest.approx(
        figures["world_steps_per_s"] / figures["physics_steps_per_s"])
    assert 0.0 < figures["world_over_physics"] < 1.0


def test_cli_bench_writes_json(tmp_path):
    out = subprocess.run([sys.executable, "-m", "eval.cli", "bench", "--out", str(tmp_path)],
                         capture_output=True, text=True, check=True)
    printed = json.loads(out.stdout)
    assert json.loads((tmp_path / "bench.json").read_text()).keys() == printed.keys()


def test_cli_rejects_an_unknown_figure(tmp_path):
    out = subprocess.run([sys.executable, "-m", "eval.cli", "figure", "fig9", "--out", str(tmp_path)],
                         capture_output=True, text=True)
    assert out.returncode == 2
    assert "position-vs-effort" in out.stderr


def test_ci_runs_exactly_the_readmes_test_command():
    readme = (ROOT / "README.md").read_text()
    blocks = [b.split("```", 1)[0].strip() for b in readme.split("```bash\n")[1:]]
    test_command = next(b for b in blocks if "pytest" in b)
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert test_command in ci


def test_product_never_reads_shared_at_run_time():
    for source in (ROOT / "handover_gym").rglob("*.py"):
        assert "shared/" not in source.read_text(), source
