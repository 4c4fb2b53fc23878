"""The command-line tools, run as a user runs them: in a subprocess, reading the files they write."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from eval.metrics import METRIC_NAMES

ROOT = Path(__file__).resolve().parents[1]


def _run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, cwd=cwd, timeout=600)


@pytest.mark.slow
def test_lc_eval_adhoc_run_writes_episodes_summary_and_plots(tmp_path):
    out = tmp_path / "run"
    proc = _run("eval.cli", "--env", "lc_envs/FrictionArm-v0", "--controller", "friction-lc", "--controller",
                "rigid-lc", "--episodes", "2", "--seed", "3", "--env-kwargs", '{"episode_seconds": 0.3}',
                "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    lines = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert [(r["case"], r["seed"]) for r in lines] == [("friction-lc", 3), ("friction-lc", 4), ("rigid-lc", 3),
                                                       ("rigid-lc", 4)]
    for rec in lines:
        assert rec["env"] == "lc_envs/FrictionArm-v0" and rec["env_kwargs"]["initial_state"] == "random"
        assert set(METRIC_NAMES) <= set(rec["metrics"])
        assert rec["steps"] == 300
    summary = json.loads((out / "summary.json").read_text())
    stats = summary["cases"]["friction-lc"]["metrics"]["energy_rmse"]
    assert stats["n"] == 2 and stats["mean"] is not None and stats["std"] is not None
    md = (out / "summary.md").read_text()
    assert "| friction-lc | friction-lc | 2 |" in md
    # the table explains itself: its columns, the units of x on this arm, the reason of every null
    assert "cycle_reached |" in md and "- energy_rmse: RMS of H − H_d" in md
    assert "Units of x: rad on lc_envs/FrictionArm-v0." in md
    nulls = [(case, m) for case, s in summary["cases"].items() for m, st in s["metrics"].items()
             if m in ("floquet_max", "period", "convergence_time") and st["n"] < s["episodes"]]
    assert nulls and all(f"- {case}, {m}: " in md for case, m in nulls)
    assert "| friction-lc |" in proc.stdout  # the table is printed
    for name in ("friction-lc.png", "rigid-lc.png", "energy.png"):
        assert (out / "plots" / name).stat().st_size > 10_000


def _exit_status(main, args: list[str]) -> int:
    """A CLI's exit status in this process: main's return value, or argparse's exit."""
    try:
        return main(args)
    except SystemExit as exc:
        return exc.code


def test_lc_eval_list_and_errors(tmp_path, capsys):
    from eval.cli import main as lc_eval

    proc = _run("eval.cli", "--list")  # the module runs as a program
    assert proc.returncode == 0
    for name in ("friction-paper", "default", "rigid-lc", "friction-lc"):
        assert name in proc.stdout
    for args, message in ((["--scenario", "nope"], "unknown scenario"),
                          (["--env", "lc_envs/FrictionArm-v0", "--controller", "pid"], "unknown controller"),
                          (["--env", "lc_envs/FrictionArm-v0", "--controller", "rigid-lc", "--env-kwargs", "{oops"],
                           "not valid JSON"),
                          (["--env", "lc_envs/FrictionArm-v0", "--controller", "rigid-lc", "--env-kwargs", '{"H_d": -1}'],
                           "H_d")):
        assert _exit_status(lc_eval, [*args, "--out", str(tmp_path)]) == 2, args
        assert message in capsys.readouterr().err, args


def test_lc_eval_help():
    proc = _run("eval.cli", "--help")
    assert proc.returncode == 0 and "usage" in proc.stdout.lower() and "--scenario" in proc.stdout


def test_lc_train_help_and_errors(tmp_path, capsys):
    from train.cli import main as lc_train

    proc = _run("train.cli", "--help")  # the module runs as a program
    assert proc.returncode == 0 and "--timesteps" in proc.stdout and "--base" in proc.stdout
    assert _exit_status(lc_train, ["--env", "lc_envs/Nope-v0", "--timesteps", "10", "--out", str(tmp_path)]) == 2
    assert "no residual environment" in capsys.readouterr().err
    assert _exit_status(lc_train, ["--env", "lc_envs/FrictionArm-v0", "--timesteps", "10", "--out", str(tmp_path),
                                   "--env-kwargs", '{"scale": -1}']) == 2
    assert "scale" in capsys.readouterr().err



def test_plant_side_conditions_and_rules_run_through_lc_eval_and_lc_train(tmp_path):
    """A plant-side condition by name and by keyword, a rule by name, and lc-train under a
    condition (in this process: the subprocess runs are the tests above)."""
    from eval.cli import main as lc_eval
    from train.cli import main as lc_train

    out = tmp_path / "payload"
    assert lc_eval(["--env", "lc_envs/FrictionArmResidual-v0", "--controller", "push-sign-v", "--controller",
                    "zero-residual", "--condition", "payload-0.5kg", "--episodes", "1", "--no-floquet", "--no-plots",
                    "--env-kwargs", '{"episode_seconds": 0.3, "mode": "push"}', "--out", str(out), "--quiet"]) == 0
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert {r["case"] for r in records} == {"push-sign-v", "zero-residual"}
    assert all(r["condition"] == "payload-0.5kg" and r["env_kwargs"]["payload"]["mass"] == 0.5 for r in records)
    assert lc_eval(["--env", "lc_envs/ElasticArm-v0", "--controller", "elastic-lc", "--episodes", "1", "--no-floquet",
                    "--no-plots", "--env-kwargs", '{"episode_seconds": 0.2, "stiffness_scale": 0.9}',
                    "--out", str(tmp_path / "kwargs"), "--quiet"]) == 0
    run, hyperparams = tmp_path / "train", tmp_path / "hp.json"
    hyperparams.write_text('{"learning_starts": 20, "eval_freq": 1000}')
    assert lc_train(["--env", "lc_envs/ElasticArmResidual-v0", "--algo", "td3", "--timesteps", "40", "--seed", "0",
                     "--condition", "link-friction", "--out", str(run), "--env-kwargs", '{"episode_seconds": 0.1}',
                     "--hyperparams", str(hyperparams), "--quiet"]) == 0
    config = json.loads((run / "config.json").read_text())
    assert config["env_kwargs"]["link_coulomb_friction"] == 0.2


def test_a_policy_runs_beside_its_base_its_rule_and_given_controllers(tmp_path):
    """lc-eval --policy DIR: the policy, its base alone (its model adapted already), the
    hand-written rule of its mode, on the same starts, with the ratios to the base; a
    --controller runs beside them on the policy's plant."""
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "eval.cli", "--policy", "eval/policies/friction-lc-residual",
                           "--controller", "friction-lc", "--episodes", "1", "--env-kwargs", '{"episode_seconds": 1.0}',
                           "--no-floquet", "--no-plots", "--quiet", "--out", str(out)],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    records = {json.loads(line)["case"]: json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()}
    assert set(records) == {"friction-lc", "friction-lc-residual", "friction-lc-residual:base",
                            "friction-lc-residual:push-sign-v"}
    assert records["friction-lc"]["env"] == "lc_envs/FrictionArm-v0"
    assert records["friction-lc-residual:base"]["controller"] == "zero-residual"
    assert "| friction-lc-residual | friction-lc-residual:base |" in proc.stdout
    assert "| friction-lc-residual:push-sign-v | friction-lc-residual:base |" in proc.stdout
