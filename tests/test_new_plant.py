"""A new plant from an MJCF string, declared in this file alone: a 2-link arm in the vertical
plane with joint friction, run with ``friction-lc`` and ``rigid-lc`` through ``gym.make`` and
``lc-eval``, and with a residual on top, without editing any module."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import lc_envs
from baselines import make_controller
from eval.cli import main as lc_eval
from lc_envs.registration import Plant, register_plant

TWO_LINK_MJCF = """
<mujoco model="two_link">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <default>
    <joint type="hinge" axis="0 1 0" damping="0.05" frictionloss="0.05"/>
    <geom type="capsule" size="0.03" contype="0" conaffinity="0" density="0"/>
  </default>
  <worldbody>
    <body name="upper" pos="0 0 1.0">
      <joint name="shoulder"/>
      <inertial pos="0 0 -0.15" mass="1.0" diaginertia="0.008 0.008 0.001"/>
      <geom fromto="0 0 0 0 0 -0.3"/>
      <body name="lower" pos="0 0 -0.3">
        <joint name="elbow"/>
        <inertial pos="0 0 -0.125" mass="0.8" diaginertia="0.004 0.004 0.0008"/>
        <geom fromto="0 0 0 0 0 -0.25"/>
        <site name="tip" pos="0 0 -0.25"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="shoulder"/>
    <motor joint="elbow"/>
  </actuator>
</mujoco>
"""

PLANT_ID = "lc_test/TwoLinkArm-v0"


@pytest.fixture(scope="module")
def plant_id(tmp_path_factory) -> str:
    """The 2-link arm declared once: its MJCF, task, controllers with their gains, conditions."""
    xml = tmp_path_factory.mktemp("two_link") / "two_link.xml"
    xml.write_text(TWO_LINK_MJCF)
    register_plant(Plant(
        id=PLANT_ID,
        env_class="lc_envs.friction_arm:FrictionArmEnv",
        max_episode_steps=12_000,
        kwargs={"xml_file": str(xml), "q_d": [0.0, -0.4], "coupled_joint": 1, "coupling": 1.0, "k_n": 10.0,
                "H_d": 0.05, "episode_seconds": 12.0, "torque_limit": 20.0},
        controllers={
            "friction-lc": {"K_H": 5.0, "kappa": 30.0, "Q_s": 0.07, "D_s": 40.0, "K_s": 1.0, "P": [10.0, 10.0, 1.0, 1.0]},
            "rigid-lc": {"K_H": 5.0, "K_x": 40.0, "D_x": 1.0},
        },
        conditions=("nominal", "obs-noise"),
        residual_base="friction-lc",
        residual_scale={"motor": 0.5, "link": 0.5},
    ))
    return PLANT_ID


def test_the_declared_plant_is_an_environment(plant_id):
    env = gym.make(plant_id)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (5,) and env.action_space.shape == (2,)
    assert env.spec.max_episode_steps == 12_000 == env.unwrapped.episode_steps
    assert env.unwrapped.link_joints == ("shoulder", "elbow")
    assert plant_id in lc_envs.PLANTS and lc_envs.plant_of(env).controllers.keys() == {"friction-lc", "rigid-lc"}


def test_friction_lc_regulates_the_energy_on_the_submanifold_and_rigid_lc_falls_short(plant_id):
    """Paper F Fig. 6 on the new arm, from the paper start (off the submanifold): friction-lc,
    once its friction estimate has converged, holds H at H_d and keeps x over 10× smaller than
    at the start (the sign term Q_s leaves a small offset, as on FrictionArm: docs/paper-f.md);
    rigid-lc, with no friction compensation, lets friction stop the arm (H → 0, H̃ → −H_d)."""
    finals = {}
    for name in ("friction-lc", "rigid-lc"):
        env = gym.make(plant_id)
        ctrl = make_controller(name, env)
        obs, info = env.reset(seed=0)
        ctrl.reset(obs)
        x0 = float(np.abs(info["x"]).max())
        h, x = [], []
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(ctrl.act(obs))
            h.append(info["H_tilde"])
            x.append(float(np.abs(info["x"]).max()))
            done = terminated or truncated
        assert not info["diverged"]
        finals[name] = float(np.mean(h[-2000:])), float(np.max(x[-2000:])), x0
    h_d = 0.05
    h_friction, x_friction, x0 = finals["friction-lc"]
    assert abs(h_friction) < 0.01 * h_d and x_friction < 0.1 * x0
    assert finals["rigid-lc"][0] < -0.9 * h_d


def test_lc_eval_runs_the_new_plant(plant_id, tmp_path, capsys):
    out = tmp_path / "run"
    code = lc_eval(["--env", plant_id, "--controller", "friction-lc", "--controller", "rigid-lc", "--episodes", "1",
                    "--env-kwargs", json.dumps({"episode_seconds": 2.0}), "--condition", "obs-noise",
                    "--no-plots", "--no-floquet", "--quiet", "--out", str(out)])
    assert code == 0
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert {r["controller"] for r in records} == {"friction-lc", "rigid-lc"}
    assert all(r["env"] == plant_id and r["condition"] == "obs-noise" for r in records)
    assert all(np.isfinite(r["metrics"]["energy_rmse"]) for r in records)
    code = lc_eval(["--env", plant_id, "--controller", "friction-lc", "--condition", "friction-x2", "--out", str(out)])
    message = capsys.readouterr().err
    assert code == 2 and "'friction-x2' applies to lc_envs/FrictionArm-v0, not to lc_test/TwoLinkArm-v0" in message


def test_the_new_plant_has_a_residual_environment(plant_id):
    env = gym.make(lc_envs.residual_id(plant_id), mode="nullspace")
    check_env(env.unwrapped, skip_render_check=True)
    assert env.unwrapped.plant.spec.id == plant_id and env.unwrapped.base.name == "friction-lc"
    assert env.unwrapped.scale == 0.5
    obs, _ = env.reset(seed=1)
    obs, *_ = env.step(np.ones(1, dtype=np.float32))
    assert obs.shape == env.observation_space.shape
