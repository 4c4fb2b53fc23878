"""What a Gymnasium / SB3 user meets first: episode lengths, video, rl-zoo3, SB3 training."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.wrappers import RecordVideo

import lc_envs  # noqa: F401
from baselines import make_controller
from lc_envs.plants import PLANT_IDS, SHIPPED_PLANTS
from lc_envs.registration import EpisodeLengthWarning
from lc_envs.rendering import RENDER_FPS

ROOT = Path(__file__).resolve().parents[1]
MAX_EPISODE_STEPS = {p.id: p.max_episode_steps for p in SHIPPED_PLANTS}
MAX_EPISODE_STEPS.update({p.residual_id: p.residual_max_episode_steps for p in SHIPPED_PLANTS})
ALL_IDS = list(MAX_EPISODE_STEPS)
ANALYTIC = {"lc_envs/ElasticArm-v0": "elastic-lc", "lc_envs/FrictionArm-v0": "friction-lc"}


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_max_episode_steps_agrees_with_the_episode(env_id):
    env = gym.make(env_id)
    assert gym.spec(env_id).max_episode_steps == env.spec.max_episode_steps == MAX_EPISODE_STEPS[env_id]
    assert env.get_wrapper_attr("episode_steps") == MAX_EPISODE_STEPS[env_id]


def test_longer_episodes_warn_and_max_episode_steps_minus_one_removes_the_limit():
    with pytest.warns(EpisodeLengthWarning, match="max_episode_steps=40000"):
        gym.make("lc_envs/FrictionArm-v0", episode_seconds=40.0)
    env = gym.make("lc_envs/FrictionArm-v0", episode_seconds=0.05, max_episode_steps=-1)
    assert env.spec.max_episode_steps is None


def _pixel(model, data, cam: int, point: np.ndarray, width: int, height: int) -> tuple[float, float]:
    """Image coordinates of a world point in camera ``cam`` (pinhole model of MuJoCo's cameras)."""
    rel = data.cam_xmat[cam].reshape(3, 3).T @ (point - data.cam_xpos[cam])  # camera frame: looks along −z
    assert rel[2] < 0.0, "behind the camera"
    f = 0.5 * height / np.tan(np.deg2rad(model.cam_fovy[cam]) / 2.0)
    return width / 2.0 + f * rel[0] / -rel[2], height / 2.0 - f * rel[1] / -rel[2]


@pytest.mark.slow
@pytest.mark.parametrize("env_id", PLANT_IDS)
@pytest.mark.parametrize("camera", ["side", "track"])
def test_record_video_is_real_time_and_keeps_the_arm_in_frame(env_id, camera, tmp_path):
    """RecordVideo over a 2 s episode: 50 frames per simulated second, and every link origin
    and the end of the arm are inside the image in every frame."""
    env = gym.make(env_id, render_mode="rgb_array_list", episode_seconds=2.0, camera_name=camera,
                   initial_state="random", width=240, height=240)
    env = RecordVideo(env, str(tmp_path), episode_trigger=lambda _: True, name_prefix="arm")
    plant = env.unwrapped
    model, data = plant.model, plant.data
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    bodies = [model.jnt_bodyid[model.joint(j).id] for j in plant.link_joints]
    ctrl = make_controller(ANALYTIC[env_id], env)
    obs, _ = env.reset(seed=0)
    ctrl.reset(obs)
    frames, outside, done = 1, [], False
    while not done:
        before = len(plant._frames)
        obs, _, terminated, truncated, _ = env.step(ctrl.act(obs))
        done = terminated or truncated
        if len(plant._frames) > before or frames == 1:
            frames += len(plant._frames) > before
            points = [data.xpos[b] for b in bodies] + [data.xipos[bodies[-1]]]
            for p in points:
                u, v = _pixel(model, data, cam, p, 240, 240)
                if not (0 <= u <= 240 and 0 <= v <= 240):
                    outside.append((data.time, u, v))
    assert env.metadata["render_fps"] == RENDER_FPS <= 60
    assert len(env.recorded_frames) == int(2.0 * RENDER_FPS) + 1  # t = 0, 0.02, ..., 2.0 s
    env.close()
    assert (tmp_path / "arm-episode-0.mp4").stat().st_size > 0
    assert not outside, f"arm outside the {camera} camera's image at {outside[:3]}"


def test_human_mode_is_offered_and_harmless_without_a_display(monkeypatch):
    monkeypatch.setattr("lc_envs.base_env.HAS_DISPLAY", False)
    env = gym.make("lc_envs/FrictionArm-v0", render_mode="human", episode_seconds=0.01)
    assert "human" in env.metadata["render_modes"]
    with pytest.warns(UserWarning, match="needs a display"):
        env.reset(seed=0)
    env.step(np.zeros(6, dtype=np.float32))


@pytest.mark.slow
def test_sb3_sac_run_completes_episodes_and_learns_after_them():
    from stable_baselines3 import SAC
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env("lc_envs/FrictionArmResidual-v0", n_envs=1, seed=0)
    model = SAC("MlpPolicy", venv, learning_starts=1000, seed=0, device="cpu", policy_kwargs={"net_arch": [32, 32]})
    model.learn(1200)  # one 1000-step episode, then 200 gradient steps
    assert model._n_updates == 200
    assert len(model.ep_info_buffer) >= 1
    assert model.ep_info_buffer[0]["l"] == 1000


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_rl_zoo3_trains_with_the_shipped_hyperparameters(algo, tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", "lc_envs/FrictionArmResidual-v0",
         "--gym-packages", "lc_envs", "--conf-file", str(ROOT / "hyperparams" / f"{algo}.yml"), "-n", "300",
         "-f", str(tmp_path), "--eval-freq", "-1", "--seed", "0", "--hyperparams", "n_steps:256"
         if algo == "ppo" else "learning_starts:100"],
        capture_output=True, text=True, timeout=900, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Loading hyperparameters from" in proc.stdout and f"{algo}.yml" in proc.stdout
    assert list(tmp_path.rglob("*.zip")), "rl-zoo3 saved no model"


@pytest.mark.slow
def test_lc_eval_video_writes_one_mp4_per_case(tmp_path):
    done = subprocess.run([sys.executable, "-m", "eval.cli", "--env", "lc_envs/FrictionArm-v0", "--controller",
                           "friction-lc", "--env-kwargs", '{"episode_seconds": 1.0}', "--episodes", "1",
                           "--no-floquet", "--no-plots", "--video", "--out", str(tmp_path), "--quiet"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert (tmp_path / "videos" / "friction-lc.mp4").stat().st_size > 0
