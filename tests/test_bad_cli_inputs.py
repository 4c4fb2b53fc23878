"""Bad input to the two command-line tools gets a clear error (exit status 2, one line, no
traceback); an interrupted or refused run leaves its directory and no process behind."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from eval import cli as lc_eval
from train import cli as lc_train

E, F = "lc_envs/ElasticArm-v0", "lc_envs/FrictionArm-v0"

# --- the command-line tools ---------------------------------------------------------------------

def _cli(main, args, capsys):
    """(exit status, stderr) of an in-process run of a CLI's main."""
    try:
        status = main(args)
    except SystemExit as exit_:  # argparse
        status = exit_.code
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return status, err


def _policy_dir(tmp_path, name, config, model=True):
    directory = tmp_path / name
    directory.mkdir()
    (directory / "config.json").write_text(json.dumps(config))
    if model:
        (directory / "model.zip").write_bytes(b"not a model")
    return directory


LC_EVAL = [
    (["--env", "lc_envs/Nope-v0", "--controller", "rigid-lc"], "not an lc_envs environment"),
    (["--env", "CartPole-v1", "--controller", "rigid-lc"], "not an lc_envs environment"),
    (["--env", F, "--controller", "rigid-lc", "--seed", "-1"], "--seed"),
    (["--env", F, "--controller", "pid"], "unknown controller"),
    (["--env", F, "--controller", "rigid-lc", "--env-kwargs", "{oops"], "not valid JSON"),
    (["--env", F, "--controller", "rigid-lc", "--env-kwargs", "[1]"], "JSON object"),
    (["--env", F, "--controller", "rigid-lc", "--env-kwargs", '{"H_d": -1}'], "H_d"),
    (["--env", F, "--controller", "rigid-lc", "--env-kwargs", '{"H_d": "0.2"}'], "H_d"),
    (["--env", F, "--controller", "rigid-lc", "--controller-kwargs", '{"K_q": 1}'], "K_q"),
    (["--env", F, "--controller", "rigid-lc", "--workers", "0"], "--workers"),
    (["--env", F, "--controller", "rigid-lc", "--episodes", "0"], "--episodes"),
    (["--scenario", "nope"], "unknown scenario"),
    (["--scenario", "default", "--env-kwargs", '{"H_d": 0.3}'], "--env-kwargs"),
    (["--controller", "rigid-lc"], "--controller needs --env"),
    (["--env", F, "--controller", "rigid-lc", "--scenario", "default"], "argument --scenario"),
    (["--env", F, "--controller", "rigid-lc", "--controller", "rigid-lc"], "given more than once"),
    (["--env", F, "--controller", "rigid-lc", "--condition", "obs-noise", "--env-kwargs", '{"obs_noise": 0.1}'],
     "--env-kwargs sets obs_noise, which --condition obs-noise fixes"),
    (["--env", F, "--controller", "rigid-lc", "--condition", "model-mass+20%",
      "--controller-kwargs", '{"model_mass_scale": 1.1}'], "--controller-kwargs sets model_mass_scale"),
    (["--env", F, "--controller", "rigid-lc", "--ray-address", "127.0.0.1:6379"], "add --backend ray"),
]


@pytest.mark.parametrize(("args", "match"), LC_EVAL, ids=[f"{i}" for i in range(len(LC_EVAL))])
def test_lc_eval(args, match, tmp_path, capsys):
    status, err = _cli(lc_eval.main, [*args, "--out", str(tmp_path / "run"), "--quiet"], capsys)
    assert status == 2 and match in err, err


def test_lc_eval_output_directory_problems(tmp_path, capsys):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for out in (a_file, a_file / "below", Path("/proc/lc-eval-cannot-write-here")):
        status, err = _cli(lc_eval.main, ["--env", F, "--controller", "rigid-lc", "--out", str(out), "--quiet",
                                          "--env-kwargs", '{"episode_seconds": 0.01}'], capsys)
        assert status == 2 and "cannot write" in err, err
    status, err = _cli(lc_eval.main, ["--summarize", str(tmp_path / "nothing")], capsys)
    assert status == 2 and "run.json" in err


def test_lc_eval_policy_directory_problems(tmp_path, capsys):
    no_model = _policy_dir(tmp_path, "no-model", {"env_id": "lc_envs/FrictionArmResidual-v0", "env_kwargs": {},
                                                  "algo": "sac", "base": "friction-lc"}, model=False)
    incomplete = _policy_dir(tmp_path, "incomplete", {"env_id": "lc_envs/FrictionArmResidual-v0"})
    bad_algo = _policy_dir(tmp_path, "bad-algo", {"env_id": "lc_envs/FrictionArmResidual-v0", "env_kwargs": {},
                                                  "algo": "dqn", "base": "friction-lc"})
    other_env = _policy_dir(tmp_path, "other-env", {"env_id": "lc_envs/ElasticArmResidual-v0", "env_kwargs": {},
                                                    "algo": "sac", "base": "elastic-lc"})
    (tmp_path / "not-json").mkdir()
    (tmp_path / "not-json" / "config.json").write_text("{oops")
    for args, match in ((["--policy", str(no_model)], "no model.zip"), (["--policy", str(incomplete)], "lacks"),
                        (["--policy", str(bad_algo)], "algo"), (["--policy", str(tmp_path / "not-json")],
                                                                "not valid JSON"),
                        (["--policy", str(tmp_path)], "no config.json"),
                        (["--env", F, "--controller", "rigid-lc", "--policy", str(other_env)], "trained on")):
        status, err = _cli(lc_eval.main, [*args, "--out", str(tmp_path / "run"), "--quiet"], capsys)
        assert status == 2 and match in err, err


_QUICK = ["--env", F, "--controller", "rigid-lc", "--episodes", "2", "--env-kwargs", '{"episode_seconds": 0.02}',
          "--no-floquet", "--no-plots", "--quiet"]


def test_a_run_directory_whose_records_are_damaged_is_refused(tmp_path, capsys):
    """A deleted run.json, a repeated or foreign line, a garbled run.json: --resume and
    --summarize refuse with the file and the line, and change nothing."""
    out = tmp_path / "run"
    assert _cli(lc_eval.main, [*_QUICK, "--out", str(out)], capsys)[0] == 0
    lines = (out / "episodes.jsonl").read_text().splitlines()
    damaged = {
        "repeated": ("\n".join([lines[0], lines[1], lines[0]]) + "\n", "line 3 repeats the episode of line 1"),
        "not a record": ("\n".join([lines[0], "[1, 2]", lines[1]]) + "\n", "line 2 is not an episode record"),
        "garbage": ("\n".join([lines[0], "{oops", lines[1]]) + "\n", "line 2 is not valid JSON"),
    }
    for text, match in damaged.values():
        (out / "episodes.jsonl").write_text(text)
        for args in (["--summarize", str(out)], [*_QUICK, "--out", str(out), "--resume"]):
            status, err = _cli(lc_eval.main, args, capsys)
            assert status == 2 and match in err, (args, err)
        assert (out / "episodes.jsonl").read_text() == text
    (out / "episodes.jsonl").write_text("\n".join(lines) + "\n")
    info = (out / "run.json").read_text()
    (out / "run.json").write_text("{oops")
    for args in (["--summarize", str(out)], [*_QUICK, "--out", str(out), "--resume"]):
        status, err = _cli(lc_eval.main, args, capsys)
        assert status == 2 and f"{out / 'run.json'} is not valid JSON" in err, err
    for text, match in (("{}", "names no scenario"), ('{"scenario": "adhoc"}', "does not list the cases")):
        (out / "run.json").write_text(text)
        status, err = _cli(lc_eval.main, ["--summarize", str(out)], capsys)
        assert status == 2 and match in err, err
    (out / "run.json").unlink()
    status, err = _cli(lc_eval.main, [*_QUICK, "--out", str(out), "--resume"], capsys)
    assert status == 2 and "holds episodes but no run.json" in err, err
    (out / "run.json").write_text(info)
    assert _cli(lc_eval.main, [*_QUICK, "--out", str(out), "--resume"], capsys)[0] == 0


def test_one_writer_per_run_directory(tmp_path, capsys):
    """A second lc-eval on a directory that a first one is writing is refused, and leaves the
    first one's files alone; the lock goes with the process that held it."""
    from eval.records import RunLock

    out = tmp_path / "run"
    with RunLock(out):
        status, err = _cli(lc_eval.main, [*_QUICK, "--out", str(out)], capsys)
        assert status == 2 and "another lc-eval is writing to" in err, err
        assert not (out / "run.json").exists()
        holder = subprocess.run([sys.executable, "-c", "from pathlib import Path; from eval.records import RunLock\n"
                                 f"with RunLock(Path({str(out)!r})): pass"], capture_output=True, text=True)
        assert holder.returncode != 0 and "another lc-eval" in holder.stderr
    killed = subprocess.Popen([sys.executable, "-c", "import time; from pathlib import Path; from eval.records import "
                               f"RunLock\nRunLock(Path({str(out)!r})).__enter__(); print('held', flush=True); "
                               "time.sleep(60)"], stdout=subprocess.PIPE, text=True)
    assert killed.stdout.readline().strip() == "held"
    killed.send_signal(signal.SIGKILL)
    killed.wait()
    assert _cli(lc_eval.main, [*_QUICK, "--out", str(out)], capsys)[0] == 0  # a crashed run leaves no lock behind


LC_TRAIN = [
    (["--env", "lc_envs/Nope-v0", "--timesteps", "10"], "no residual environment"),
    (["--env", "CartPole-v1", "--timesteps", "10"], "no residual environment"),
    (["--env", F, "--timesteps", "10", "--seed", "-1"], "seed"),
    (["--env", F, "--timesteps", "0"], "timesteps"),
    (["--env", F, "--timesteps", "10", "--n-envs", "0"], "n_envs"),
    (["--env", F, "--timesteps", "10", "--env-kwargs", '{"scale": -1}'], "scale"),
    (["--env", F, "--timesteps", "10", "--env-kwargs", '{"mode": "bogus"}'], "mode"),
    (["--env", F, "--timesteps", "10", "--env-kwargs", "{oops"], "not valid JSON"),
    (["--env", F, "--timesteps", "10", "--base", "pid"], "unknown controller"),
    (["--env", F, "--timesteps", "10", "--algo", "dqn"], "--algo"),
    (["--env", F, "--timesteps", "10", "--resume"], "holds no"),
]


@pytest.mark.parametrize(("args", "match"), LC_TRAIN, ids=[f"{i}" for i in range(len(LC_TRAIN))])
def test_lc_train(args, match, tmp_path, capsys):
    status, err = _cli(lc_train.main, [*args, "--out", str(tmp_path / "run"), "--quiet"], capsys)
    assert status == 2 and match in err, err


def test_lc_train_hyperparameter_files(tmp_path, capsys):
    bad_json, not_mapping, bad_yaml = tmp_path / "hp.json", tmp_path / "list.json", tmp_path / "hp.yaml"
    bad_json.write_text("{oops")
    not_mapping.write_text("[1, 2]")
    bad_yaml.write_text("a: [1, 2")
    quoted, zero = tmp_path / "quoted.json", tmp_path / "zero.yaml"
    quoted.write_text('{"normalize": "false"}')  # a string, which bool() would call true
    zero.write_text("eval_freq: 0")
    for path, match in ((bad_json, f"{bad_json} is not valid JSON"), (not_mapping, "mapping"),
                        (bad_yaml, f"{bad_yaml} is not valid YAML"), (tmp_path / "missing.json", "missing.json"),
                        (quoted, "normalize must be true or false"), (zero, "eval_freq must be an integer >= 1")):
        status, err = _cli(lc_train.main, ["--env", F, "--timesteps", "10", "--hyperparams", str(path), "--out",
                                           str(tmp_path / "run"), "--quiet"], capsys)
        assert status == 2 and match in err, err
    a_file = tmp_path / "file"
    a_file.write_text("x")
    status, err = _cli(lc_train.main, ["--env", F, "--timesteps", "10", "--out", str(a_file / "below"), "--quiet"],
                       capsys)
    assert status == 2 and "below" in err
    for values, match in (({"learning_rate": "abc"}, "learning_rate must be a number > 0"),
                          ({"batch_size": -1}, "batch_size must be an integer >= 1"),
                          ({"eval_freq": 0}, "eval_freq must be an integer >= 1"),
                          ({"gamma": 1.5}, "gamma must be a number > 0 and <= 1"),
                          ({"select": "reward"}, "select must be one of")):
        path = tmp_path / "values.json"
        path.write_text(json.dumps(values))
        status, err = _cli(lc_train.main, ["--env", F, "--timesteps", "10", "--hyperparams", str(path), "--out",
                                           str(tmp_path / "run"), "--quiet"], capsys)
        assert status == 2 and match in err, err


def test_the_best_model_is_chosen_by_the_selected_metric(tmp_path):
    from train.callbacks import score
    from train.run import _best_so_far

    rows = [{"mean_reward": -90.0, "energy_rmse": 0.85, "orbit_error": 0.07},
            {"mean_reward": -34.0, "energy_rmse": 0.02, "orbit_error": 0.14},
            {"mean_reward": float("nan"), "energy_rmse": 0.5, "orbit_error": None}]
    for select, best in (("orbit_error", 0), ("energy_rmse", 1), ("mean_reward", 1)):
        scores = [score(row, select) for row in rows]
        assert int(np.argmin(scores)) == best, select
        assert scores[2] == np.inf or select == "energy_rmse"  # a missing value never wins
    (tmp_path / "evaluations.jsonl").write_text("\n".join(json.dumps(row) for row in rows) + "\n")
    assert _best_so_far(tmp_path, "mean_reward") == 34.0  # a resumed run continues from the best return
    assert _best_so_far(tmp_path, "orbit_error") == 0.07


def test_a_budget_without_a_gradient_step_warns():
    from train.config import TrainConfig
    from train.run import TrainingBudgetWarning, train

    config = TrainConfig(F, 100, "sac", hyperparams={"learning_starts": 200})
    assert config.first_update == 200
    with pytest.warns(TrainingBudgetWarning, match="more than 200 steps"), pytest.raises(TypeError, match="bogus"):
        train(config.replace(env_kwargs={"bogus": 1}), Path("/nonexistent"))
    assert TrainConfig(F, 100, "ppo", hyperparams={"n_steps": 64}, n_envs=2).first_update == 128


# --- resume: a run of another identity is refused, its directory untouched ---------------------------

def _snapshot(directory: Path) -> dict[str, bytes]:
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


@pytest.mark.slow
@pytest.mark.parametrize(("change", "match"), [
    (["--env-kwargs", '{"H_d": 0.2, "episode_seconds": 0.05}'], "env_kwargs"),
    (["--seed", "1"], "seeds"),
    (["--controller", "friction-lc"], "cases"),
])
def test_resume_refuses_another_run(change, match, tmp_path, capsys):
    out = tmp_path / "run"
    base = {"--env": F, "--controller": "rigid-lc", "--seed": "0", "--env-kwargs": '{"H_d": 0.3, "episode_seconds": 0.05}'}
    args = [x for k, v in base.items() for x in (k, v)]
    status, _ = _cli(lc_eval.main, [*args, "--episodes", "1", "--no-floquet", "--no-plots", "--out", str(out),
                                    "--quiet"], capsys)
    assert status == 0
    before = _snapshot(out)
    changed = dict(base)
    changed[change[0]] = change[1]
    args = [x for k, v in changed.items() for x in (k, v)]
    status, err = _cli(lc_eval.main, [*args, "--episodes", "1", "--no-floquet", "--no-plots", "--out", str(out),
                                      "--resume", "--quiet"], capsys)
    assert status == 2 and "holds another run" in err and match in err, err
    assert _snapshot(out) == before


@pytest.mark.slow
def test_resume_refuses_foreign_episodes_and_another_scenario(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["--env", F, "--controller", "rigid-lc", "--env-kwargs", '{"episode_seconds": 0.05}', "--episodes", "1",
            "--no-floquet", "--no-plots", "--out", str(out), "--quiet"]
    assert _cli(lc_eval.main, args, capsys)[0] == 0
    foreign = {"case": "someone-else", "seed": 0, "env": F, "controller": "rigid-lc", "env_kwargs": {},
               "controller_kwargs": {}, "metrics": {}}
    with (out / "episodes.jsonl").open("a") as f:
        f.write(json.dumps(foreign) + "\n")
    before = _snapshot(out)
    status, err = _cli(lc_eval.main, [*args, "--resume"], capsys)
    assert status == 2 and "an episode of another run" in err and "someone-else" in err, err
    status, err = _cli(lc_eval.main, ["--scenario", "default", "--out", str(out), "--resume", "--quiet"], capsys)
    assert status == 2 and "scenario 'adhoc' there, 'default' now" in err, err
    assert _snapshot(out) == before


# --- faults --------------------------------------------------------------------------------------

def _session_members(sid: int) -> list[int]:
    members = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[3]) == sid and fields[0] != "Z":  # session id; zombies are gone already
                members.append(int(entry.name))
    return members


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_a_killed_run_leaves_no_worker_behind(tmp_path):
    """SIGKILL of lc-eval's main process with --workers 2: its workers notice and exit."""
    proc = subprocess.Popen([sys.executable, "-m", "eval.cli", "--env", F, "--controller", "rigid-lc", "--episodes",
                             "4", "--workers", "2", "--no-floquet", "--env-kwargs", '{"episode_seconds": 60}',
                             "--out", str(tmp_path / "run"), "--quiet"], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while len(_session_members(proc.pid)) < 3 and time.time() < deadline:  # main and two workers
        time.sleep(0.5)
    assert len(_session_members(proc.pid)) >= 3
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    time.sleep(10)
    assert _session_members(proc.pid) == []


@pytest.mark.slow
def test_an_interrupted_training_exits_cleanly_and_can_be_extended(tmp_path):
    """SIGINT during lc-train: exit status 130, one line saying where the model is, no
    traceback; the saved run is extended by --resume."""
    out = tmp_path / "run"
    args = [sys.executable, "-m", "train.cli", "--env", F, "--algo", "td3", "--env-kwargs", '{"episode_seconds": 0.2}',
            "--hyperparams", str(tmp_path / "hp.json"), "--out", str(out), "--quiet"]
    (tmp_path / "hp.json").write_text(json.dumps({"learning_starts": 50, "batch_size": 16, "eval_freq": 100000,
                                                  "policy_kwargs": {"net_arch": [8]}}))
    proc = subprocess.Popen([*args, "--timesteps", "100000"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    # into the training loop: SB3 writes its TensorBoard events file when learning starts
    while not list(out.glob("tb/*/events.out.tfevents.*")) and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err and "interrupted; the model so far is saved" in err, err
    from stable_baselines3 import TD3

    done = TD3.load(out / "model.zip", device="cpu").num_timesteps
    assert done > 0
    extended = subprocess.run([*args, "--timesteps", str(done + 20), "--resume"], capture_output=True, text=True,
                              timeout=300)
    assert extended.returncode == 0, extended.stderr
    assert TD3.load(out / "model.zip", device="cpu").num_timesteps == done + 20
