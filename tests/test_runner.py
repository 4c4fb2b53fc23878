"""lc-eval as a harness: parallel and distributed runs, resume, summaries, CIs, sweeps."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from eval.records import read_episodes
from eval.report import finish_run
from eval.runner import RunOptions, run_cases
from eval.scenarios import Case, Scenario, Sweep
from eval.summary import stats

F = "lc_envs/FrictionArm-v0"
SHORT = '{"episode_seconds": 1.0}'


def _lc_eval(*args):
    return subprocess.run([sys.executable, "-m", "eval.cli", *args, "--quiet"], capture_output=True, text=True,
                          timeout=900)


def _metrics_by_seed(path):
    return {(r["case"], r["seed"]): r["metrics"] for r in read_episodes(path)}


def test_workers_give_the_same_numbers_as_a_serial_run(tmp_path):
    common = ["--env", F, "--controller", "friction-lc", "--episodes", "3", "--seed", "0", "--env-kwargs", SHORT]
    a = _lc_eval(*common, "--workers", "2", "--out", str(tmp_path / "A"))
    b = _lc_eval(*common, "--workers", "1", "--out", str(tmp_path / "B"))
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    ma, mb = _metrics_by_seed(tmp_path / "A" / "episodes.jsonl"), _metrics_by_seed(tmp_path / "B" / "episodes.jsonl")
    assert sorted(ma) == [("friction-lc", 0), ("friction-lc", 1), ("friction-lc", 2)]
    assert ma == mb
    summary = json.loads((tmp_path / "A" / "summary.json").read_text())
    stat = summary["cases"]["friction-lc"]["metrics"]["energy_rmse"]
    assert stat["ci_low"] <= stat["mean"] <= stat["ci_high"]
    for name in ("orbit_error", "period", "amplitude", "floquet_max"):
        assert name in ma[("friction-lc", 0)]


def test_ray_backend_on_a_local_instance(tmp_path):
    pytest.importorskip("ray")
    proc = _lc_eval("--env", F, "--controller", "rigid-lc", "--episodes", "2", "--env-kwargs", SHORT, "--backend",
                    "ray", "--workers", "2", "--no-floquet", "--out", str(tmp_path / "R"))
    assert proc.returncode == 0, proc.stderr
    serial = _lc_eval("--env", F, "--controller", "rigid-lc", "--episodes", "2", "--env-kwargs", SHORT,
                      "--no-floquet", "--out", str(tmp_path / "S"))
    assert serial.returncode == 0
    assert _metrics_by_seed(tmp_path / "R" / "episodes.jsonl") == _metrics_by_seed(tmp_path / "S" / "episodes.jsonl")


def test_interrupted_run_resumes_without_repeating_episodes(tmp_path):
    out = tmp_path / "run"
    args = ["--env", F, "--controller", "rigid-lc", "--episodes", "4", "--env-kwargs", SHORT, "--no-floquet",
            "--out", str(out)]
    assert _lc_eval(*args).returncode == 0
    lines = (out / "episodes.jsonl").read_text().splitlines()
    # as if killed while writing the third episode: two complete lines and a cut one
    (out / "episodes.jsonl").write_text("\n".join(lines[:2]) + "\n" + lines[2][: len(lines[2]) // 2])
    assert [r["seed"] for r in read_episodes(out / "episodes.jsonl")] == [0, 1]
    refused = _lc_eval(*args)
    assert refused.returncode == 2 and "--resume" in refused.stderr
    resumed = _lc_eval(*args, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    records = read_episodes(out / "episodes.jsonl")
    assert sorted(r["seed"] for r in records) == [0, 1, 2, 3]
    assert (out / "episodes.jsonl").read_text().splitlines()[:2] == lines[:2]  # finished ones kept as they were
    assert {(r["seed"], json.dumps(r["metrics"], sort_keys=True)) for r in records} == \
        {(json.loads(x)["seed"], json.dumps(json.loads(x)["metrics"], sort_keys=True)) for x in lines}


def test_summary_can_be_rebuilt_from_episodes_alone(tmp_path):
    out = tmp_path / "run"
    assert _lc_eval("--env", F, "--controller", "rigid-lc", "--episodes", "2", "--env-kwargs", SHORT,
                    "--no-floquet", "--save-trajectories", "--out", str(out)).returncode == 0
    original = json.loads((out / "summary.json").read_text())
    for name in ("summary.json", "summary.md", "report.md"):
        (out / name).unlink()
    proc = _lc_eval("--summarize", str(out))
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "summary.json").read_text()) == original
    report = (out / "report.md").read_text()
    assert "lc-eval --env" in report and "numpy" in report and "![energy](plots/energy.png)" in report
    traj = np.load(out / "trajectories" / "rigid-lc__seed0.npz")
    assert traj["t"].shape[0] == traj["H"].shape[0] == traj["q"].shape[0] > 100


def test_bootstrap_interval():
    values = list(np.random.default_rng(3).normal(1.0, 0.1, 20))
    s = stats(values)
    assert s["ci_low"] < s["mean"] < s["ci_high"] and s["n"] == 20
    assert stats(values) == s  # fixed resampling seed
    assert stats(values * 4)["ci_high"] - stats(values * 4)["ci_low"] < s["ci_high"] - s["ci_low"]
    assert stats([None, 2.0])["mean"] == 2.0 and stats([None])["mean"] is None
    assert stats([5.0])["ci_low"] == stats([5.0])["ci_high"] == 5.0


def test_sweep_scenario_writes_its_plot(tmp_path):
    cases = tuple(Case(f"{ctrl}@{f:g}", F, ctrl, {"episode_seconds": 0.5, "viscous_friction": f,
                                                  "coulomb_friction": f}, sweep_value=f)
                  for ctrl in ("rigid-lc", "friction-lc") for f in (0.1, 0.3))
    scenario = Scenario("tiny-sweep", "test", cases, sweep=Sweep("friction", ("energy_rmse",)))
    results = run_cases(cases, [0, 1], tmp_path, RunOptions(floquet=False, show_progress=False))
    finish_run(scenario, results, tmp_path)
    assert (tmp_path / "plots" / "sweep_energy_rmse.png").stat().st_size > 10_000
    assert "![sweep_energy_rmse](plots/sweep_energy_rmse.png)" in (tmp_path / "report.md").read_text()
