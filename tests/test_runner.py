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


@pytest.mark.slow
def test_workers_give_the_same_numbers_as_a_serial_run(tmp_path):
    # the episodes (the Floquet phase goes through the same backend map: test_runner's Ray test
    # and test_cli's runs check its records)
    common = ["--env", F, "--controller", "friction-lc", "--episodes", "3", "--seed", "0", "--env-kwargs", SHORT,
              "--no-floquet"]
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
    assert ma[("friction-lc", 0)]["orbit_error"] is not None


@pytest.mark.slow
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


def test_the_summary_of_an_unfinished_run_says_so(tmp_path):
    """A run with 1 of its 2 episodes (killed after the first), and one whose lc-eval still
    holds the directory: --summarize says which, first in each summary file."""
    from eval.records import RunLock

    out = tmp_path / "run"
    assert _lc_eval("--env", F, "--controller", "rigid-lc", "--episodes", "2", "--env-kwargs", SHORT,
                    "--no-floquet", "--no-plots", "--out", str(out)).returncode == 0
    assert json.loads((out / "summary.json").read_text())["complete"] is True
    lines = (out / "episodes.jsonl").read_text().splitlines()
    (out / "episodes.jsonl").write_text(lines[0] + "\n")
    proc = _lc_eval("--summarize", str(out), "--no-plots")
    assert proc.returncode == 0 and "**Incomplete run**: 1 of the 2 episodes" in proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and "1 of the 2 episodes" in summary["incomplete"]
    for name in ("summary.md", "report.md"):
        assert "**Incomplete run**" in (out / name).read_text()
    (out / "episodes.jsonl").write_text("\n".join(lines) + "\n")
    with RunLock(out):  # as if an lc-eval were writing
        from eval.report import summarize_dir

        assert "still writing" in summarize_dir(out, plots=False)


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


def test_a_diverged_episode_reports_no_numbers_but_its_reason(tmp_path):
    """A joint faster than max_joint_velocity ends the episode: its final-window metrics would
    describe the part before the divergence, so they are null and the summary counts it."""
    from eval.summary import summarize, summary_table

    diverging = Case("wild", F, "friction-lc", {"episode_seconds": 1.0, "max_joint_velocity": 0.5}, {})
    calm = Case("calm", F, "friction-lc", {"episode_seconds": 0.5}, {})
    run_cases((diverging, calm), [0], tmp_path, RunOptions(floquet=False, show_progress=False))
    records = {r["case"]: r["metrics"] for r in read_episodes(tmp_path / "episodes.jsonl")}
    wild = records["wild"]
    assert wild["diverged"] and wild["truncation_reason"].startswith("diverged")
    assert wild["cycle_reached"] == 0.0 and wild["phases"] == []
    assert all(wild[k] is None for k in ("energy_rmse", "H_final_mean", "constraint_rmse", "peak_torque"))
    assert records["calm"]["energy_rmse"] is not None
    table = summary_table(summarize(list(read_episodes(tmp_path / "episodes.jsonl"))), metrics=("energy_rmse",))
    assert "| wild | friction-lc | 1 | 1 | – |" in table


def test_an_arm_at_rest_on_the_orbit_has_not_reached_the_cycle():
    """At a turning point of L_d the arm has H = H_d, x = 0 and a zero distance to the orbit; held
    there by stiction it satisfies every energy and orbit criterion, and only the missing
    oscillation tells. The same samples moving along the orbit do reach the cycle."""
    import gymnasium as gym

    from eval.metrics import episode_metrics
    from eval.trajectory import Trajectory

    plant = gym.make(F).unwrapped
    orbit = plant.task.reference_orbit(0.2)
    n, t = 6001, np.linspace(0.0, 6.0, 6001)  # a final window (the last 20 %) of two periods

    def trajectory(k: np.ndarray) -> Trajectory:
        zeros = np.zeros(n)
        return Trajectory(t=t, H=np.full(n, 0.2), H_d=np.full(n, 0.2), x=np.zeros((n, 5)), q=orbit.q[k],
                          qdot=orbit.qdot[k], u=np.zeros((n, 6)), motor_power=zeros, ke_constraint=zeros,
                          ke_nullspace=zeros, torque_sq_integral=0.0, motor_work_pos=0.0, peak_torque=0.0, steps=n,
                          total_reward=0.0, episode_seconds=6.0, truncation_reason="time_limit", wall_seconds=0.0,
                          schedule=[[0.0, 0.2]])

    turning = int(np.argmin(np.linalg.norm(orbit.qdot, axis=1)))
    at_rest = episode_metrics(trajectory(np.full(n, turning)), {0.2: orbit})
    assert at_rest["orbit_error"] < 1e-9 and at_rest["energy_rmse"] == 0.0
    assert at_rest["period"] is None and at_rest["cycle_reached"] == 0.0
    phase = ((t / orbit.period) % 1.0 * (len(orbit.q) - 1)).astype(int)  # moving along L_d
    moving = episode_metrics(trajectory(phase), {0.2: orbit})
    assert moving["period"] == pytest.approx(orbit.period, rel=0.01) and moving["cycle_reached"] == 1.0


def test_a_controller_without_a_constrained_minimum_ends_the_episode_as_diverged(tmp_path):
    """Far from the submanifold q̄_x(η) may not exist; the episode ends with the reason instead
    of taking the run down (basin starts of 0.5 rad did)."""
    import gymnasium as gym

    from eval.metrics import episode_metrics
    from eval.trajectory import rollout
    from lc_envs.constrained_minimum import ConstrainedMinimumError

    class FailsAtTick:
        def __init__(self, base, tick):
            self.base, self.tick, self.calls = base, tick, 0
            self.name = base.name

        def check_env(self, env):
            self.base.check_env(env)

        def reset(self, obs):
            self.base.reset(obs)

        def act(self, obs):
            self.calls += 1
            if self.calls == self.tick:
                raise ConstrainedMinimumError("no constrained minimum found from q0=[...]")
            return self.base.act(obs)

    from baselines import make_controller

    env = gym.make(F, episode_seconds=1.0)
    traj = rollout(env, FailsAtTick(make_controller("friction-lc", env), 50), 0)
    assert traj.steps == 49 and traj.truncation_reason.startswith("diverged: controller failed at t=0.0490 s")
    metrics = episode_metrics(traj)
    assert metrics["diverged"] and metrics["energy_rmse"] is None


def test_a_case_without_floquet_skips_the_phase_and_says_why(tmp_path, monkeypatch):
    import eval.runner as runner

    estimated = []

    def fake_floquet(case, seed):
        estimated.append(case.name)
        return {"floquet_max": 0.5, "floquet_check": {"passed": True}, "contraction_rate": 0.5,
                "contraction_check": {"passed": True}}

    monkeypatch.setattr(runner, "case_floquet", fake_floquet)
    cases = (Case("with", F, "friction-lc", {"episode_seconds": 0.2}),
             Case("without", F, "friction-lc", {"episode_seconds": 0.2}, floquet=False))
    run_cases(cases, [0], tmp_path, RunOptions(backend="serial", show_progress=False))
    records = {r["case"]: r["metrics"] for r in read_episodes(tmp_path / "episodes.jsonl")}
    assert estimated == ["with"]
    assert records["with"]["floquet_max"] == 0.5
    assert records["without"]["floquet_max"] is None and records["without"]["contraction_rate"] is None
    assert "no return map for this case" in records["without"]["floquet_check"]["reason"]
