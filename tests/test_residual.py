"""Residual-action wrappers, lc-train and learned policies in lc-eval."""

from __future__ import annotations

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3 import SAC
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import lc_envs  # noqa: F401
from baselines import make_controller
from baselines.residual import RESIDUAL_BASES, ResidualAction, TaskFeatures

RESIDUAL_IDS = ["lc_envs/ElasticArmResidual-v0", "lc_envs/FrictionArmResidual-v0"]


def _states(env, policy_action, steps):
    out = []
    for _ in range(steps):
        obs, *_ = env.step(policy_action())
        out.append(np.concatenate([env.unwrapped.data.qpos, env.unwrapped.data.qvel, env.unwrapped.data.ctrl]))
    return np.array(out)


@pytest.mark.parametrize("rid", RESIDUAL_IDS)
@pytest.mark.parametrize("mode", ["torque", "nullspace"])
def test_zero_residual_reproduces_the_base_bit_for_bit(rid, mode):
    plant_id = rid.replace("Residual-v0", "-v0")
    residual = gym.make(rid, mode=mode, initial_state="random")
    residual.reset(seed=5)
    zero = np.zeros(residual.action_space.shape, dtype=np.float32)
    with_residual = _states(residual, lambda: zero, 200)
    plant = gym.make(plant_id, initial_state="random")
    obs, _ = plant.reset(seed=5)
    ctrl = make_controller(RESIDUAL_BASES[plant_id]["base"], plant)
    ctrl.reset(obs)
    holder = {"obs": obs}

    def act():
        return ctrl.act(holder["obs"])

    rows = []
    for _ in range(200):
        holder["obs"], *_ = plant.step(act())
        d = plant.unwrapped.data
        rows.append(np.concatenate([d.qpos, d.qvel, d.ctrl]))
    np.testing.assert_array_equal(with_residual, np.array(rows))


@pytest.mark.parametrize("rid", RESIDUAL_IDS)
@pytest.mark.filterwarnings("ignore:.*different from the unwrapped version.*:UserWarning")
def test_residual_envs_pass_both_checkers(rid):
    """The wrapped environment itself is checked (the plants are checked in test_envs)."""
    env = gym.make(rid)
    check_env(env, skip_render_check=True)
    sb3_check_env(env)
    assert env.action_space.dtype == np.float32 and np.all(env.action_space.high == 1.0)


def test_nullspace_residual_acts_along_the_submanifold_only():
    env = gym.make("lc_envs/FrictionArmResidual-v0", mode="nullspace", scale=3.0)
    obs, _ = env.reset(seed=0)
    inner = env.get_wrapper_attr("residual_torque")
    plant = env.unwrapped
    u_res = inner(np.array([0.5]), obs)
    q = obs[plant.obs_slices["q"]]
    dec = plant.task.nullspace.evaluate(q, np.zeros(6), gamma=False)
    # in the transformed dynamics the residual is [0; f] with f = scale · a
    np.testing.assert_allclose(dec.J_N_inv.T @ u_res, np.r_[np.zeros(5), 1.5], atol=1e-12)


def test_action_repeat_holds_the_residual_and_sums_rewards():
    kwargs = {"episode_seconds": 1.0}
    repeated = gym.make("lc_envs/FrictionArmResidual-v0", action_repeat=5, **kwargs)
    single = gym.make("lc_envs/FrictionArmResidual-v0", **kwargs)
    repeated.reset(seed=1)
    single.reset(seed=1)
    a = np.full(6, 0.3, dtype=np.float32)
    _, r5, _, _, info5 = repeated.step(a)
    total = 0.0
    for _ in range(5):
        _, r, _, _, info1 = single.step(a)
        total += r
    assert r5 == pytest.approx(total, rel=1e-12)
    assert info5["time"] == pytest.approx(0.005)
    np.testing.assert_array_equal(repeated.unwrapped.data.qpos, single.unwrapped.data.qpos)
    np.testing.assert_allclose(info5["residual_torque"], 0.3 * 2.0, rtol=1e-6)
    assert "base_torque" in info5


def test_task_features_in_the_observation():
    env = gym.make("lc_envs/FrictionArmResidual-v0", base_state=True)
    obs, info = env.reset(seed=0)
    slices = env.get_wrapper_attr("obs_slices")
    assert obs[slices["H_tilde"]][0] == pytest.approx(info["H_tilde"])
    np.testing.assert_array_equal(obs[slices["x"]], info["x"])
    np.testing.assert_array_equal(obs[slices["xdot"]], info["xdot"])
    assert obs[slices["v"]][0] == info["v"]
    assert slices["base_state"].stop - slices["base_state"].start == 5 + 5 + 12  # s_d, σ, π̂ of friction-lc
    assert obs.shape == env.observation_space.shape


def test_wrapper_validation():
    plant = gym.make("lc_envs/FrictionArm-v0")
    with pytest.raises(ValueError, match="mode"):
        ResidualAction(plant, "friction-lc", 1.0, mode="joint")
    with pytest.raises(ValueError, match="action_repeat"):
        ResidualAction(plant, "friction-lc", 1.0, action_repeat=0)
    with pytest.raises(ValueError, match="scale"):
        ResidualAction(plant, "friction-lc", -1.0)
    with pytest.raises(ValueError, match="base_state"):
        TaskFeatures(plant, base_state=True)
    env = gym.make("lc_envs/FrictionArmResidual-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.full(6, np.nan))
    with pytest.raises(TypeError, match="unknown keyword"):
        gym.make("lc_envs/FrictionArmResidual-v0", bogus=1)


def test_no_base_commands_the_torques():
    env = gym.make("lc_envs/FrictionArmResidual-v0", base="none")
    env.reset(seed=0)
    env.step(np.full(6, 0.5, dtype=np.float32))
    np.testing.assert_allclose(env.unwrapped.data.ctrl, 0.5 * 100.0)


def test_tiny_training_run_through_the_cli_then_lc_eval(tmp_path):
    run = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "train.cli", "--env", "lc_envs/FrictionArmResidual-v0", "--algo", "sac",
         "--timesteps", "300", "--seed", "0", "--out", str(run), "--env-kwargs", '{"episode_seconds": 0.2}',
         "--hyperparams", str(_write(tmp_path / "hp.json", {"learning_starts": 100, "batch_size": 32})), "--quiet"],
        capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    config = json.loads((run / "config.json").read_text())
    assert config["env_id"] == "lc_envs/FrictionArmResidual-v0" and config["base"] == "friction-lc"
    assert config["algo"] == "sac" and config["seed"] == 0 and config["hyperparams"]["batch_size"] == 32
    assert "stable-baselines3" in config["versions"]
    model = SAC.load(run / "model.zip")
    assert model.num_timesteps == 300
    assert (run / "best_model.zip").exists() and (run / "evaluations.jsonl").read_text().strip()
    out = tmp_path / "eval"
    proc = subprocess.run([sys.executable, "-m", "eval.cli", "--policy", str(run), "--episodes", "1", "--out",
                           str(out), "--quiet"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    record = json.loads((out / "episodes.jsonl").read_text().splitlines()[0])
    assert record["controller"] == "sac+friction-lc" and record["env"] == "lc_envs/FrictionArmResidual-v0"
    assert record["metrics"]["energy_rmse"] is not None and record["metrics"]["floquet_max"] is None
    # resuming continues the same run
    proc = subprocess.run(
        [sys.executable, "-m", "train.cli", "--env", "lc_envs/FrictionArmResidual-v0", "--algo", "sac",
         "--timesteps", "400", "--seed", "0", "--out", str(run), "--env-kwargs", '{"episode_seconds": 0.2}',
         "--hyperparams", str(tmp_path / "hp.json"), "--resume", "--quiet"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert SAC.load(run / "model.zip").num_timesteps == 400


def _write(path, value):
    path.write_text(json.dumps(value))
    return path
