"""The drive identification of baselines.drive_identification: E(3b)'s momentum balance closes
on the plant's springs and motors, and with them the elastic controllers hold the cycle where
the description's K and B are wrong; each check paired with a wrong variant that must fail."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import lc_envs  # noqa: F401
from baselines import drive_identification, make_controller

#: springs softer and motors heavier than the description, differently on each joint
WRONG_DRIVE = {"stiffness_scale": [0.9, 0.85, 0.95], "motor_inertia_scale": [1.2, 1.1, 1.3]}


def _run(controller: str, env_kwargs: dict, seconds: float, **kwargs):
    """(energy rmse over the last second [J], the controller, the plant, the commands)."""
    env = gym.make("lc_envs/ElasticArm-v0", initial_state="random", max_episode_steps=-1, episode_seconds=seconds,
                   **env_kwargs)
    ctrl = make_controller(controller, env, **kwargs)
    obs, _ = env.reset(seed=20001)
    ctrl.reset(obs)
    h, commands = [], []
    for _ in range(int(seconds / env.unwrapped.dt)):
        u = ctrl.act(obs)
        commands.append(u)
        obs, _, _, _, info = env.step(u)
        h.append(info["H_tilde"])
    last = int(1.0 / env.unwrapped.dt)
    return float(np.sqrt(np.mean(np.square(h[-last:])))), ctrl, env.unwrapped, np.array(commands)


@pytest.mark.parametrize("controller", ["elastic-lc", "cascaded"])
def test_the_momentum_balance_finds_the_plants_springs_and_motors(controller):
    options = {"feedforward": "full"} if controller == "cascaded" else {}
    _, ctrl, plant, _ = _run(controller, WRONG_DRIVE, 4.0, identify_drive=True, **options)
    np.testing.assert_allclose(ctrl.K, plant.stiffness, rtol=1e-3)
    np.testing.assert_allclose(ctrl.B, plant.motor_inertia, rtol=1e-3)
    assert np.abs(plant.stiffness / plant.nominal.stiffness - 1.0).min() >= 0.05  # the check is not vacuous
    # the regulated potential U(η_d, q) has the identified springs, and η_d holds the links at q*
    # with the description's gravity torque through them
    potential, eta_d = ((ctrl.potential, ctrl.eta_d) if controller == "elastic-lc"  # its potential's η is the motor's
                        else (ctrl.task.potential, ctrl.task.potential.eta))
    np.testing.assert_array_equal(potential.stiffness, ctrl.K)
    described, q_star = plant.nominal, plant.task.q_bar
    np.testing.assert_allclose(ctrl.K * (eta_d - q_star), described.stiffness * (described.eta_d - q_star), rtol=1e-12)


def test_behind_a_delay_the_balance_finds_the_delay_too_and_without_it_does_not(monkeypatch):
    delayed = {**WRONG_DRIVE, "action_delay": 3}
    _, ctrl, plant, _ = _run("elastic-lc", delayed, 4.0, identify_drive=True)
    assert ctrl.drive.delay[0] == 3
    np.testing.assert_allclose(ctrl.K, plant.stiffness, rtol=1e-3)
    np.testing.assert_allclose(ctrl.B, plant.motor_inertia, rtol=1e-3)
    # the balance with the command as sent, the delay not considered: K and B take its error
    monkeypatch.setattr(drive_identification, "MAX_DELAY", 0)
    _, blind, plant, _ = _run("elastic-lc", delayed, 4.0, identify_drive=True, drive_threshold=1.0)
    error = np.abs(np.concatenate([blind.drive.estimate[:, 1] / plant.stiffness,
                                   blind.drive.estimate[:, 0] / plant.motor_inertia]) - 1.0)
    assert error.max() > 1e-2


def test_with_the_drive_identified_elastic_lc_holds_the_cycle_the_wrong_springs_cost():
    base = _run("elastic-lc", WRONG_DRIVE, 8.0)[0]
    identified = _run("elastic-lc", WRONG_DRIVE, 8.0, identify_drive=True)[0]
    assert identified < base / 100


def test_under_the_descriptions_drive_the_identification_changes_nothing_it_should_not():
    nominal = _run("elastic-lc", {}, 6.0)[0]
    identified, ctrl, plant, _ = _run("elastic-lc", {}, 6.0, identify_drive=True)
    np.testing.assert_allclose(ctrl.K, plant.stiffness, rtol=1e-4)
    assert identified < 1.25 * nominal


def test_the_identification_restarts_with_each_episode_and_restores_its_state():
    env = gym.make("lc_envs/ElasticArm-v0", initial_state="random", max_episode_steps=-1, **WRONG_DRIVE)
    ctrl = make_controller("elastic-lc", env, identify_drive=True)
    obs, _ = env.reset(seed=3)
    ctrl.reset(obs)
    for _ in range(2000):
        obs, *_ = env.step(ctrl.act(obs))
    described = env.unwrapped.nominal
    assert np.abs(ctrl.K / described.stiffness - 1.0).min() > 0.04
    state, identified, u_next = ctrl.state_dict(), ctrl.K.copy(), ctrl.act(obs)
    ctrl.reset(obs)  # a new episode starts from the description's drive
    np.testing.assert_array_equal(ctrl.K, described.stiffness)
    np.testing.assert_array_equal(ctrl.eta_d, described.eta_d)
    ctrl.load_state_dict(state)
    np.testing.assert_array_equal(ctrl.K, identified)
    # the same command, up to q̄_x(η) re-solved from another warm start (Newton's method to 1e-10)
    np.testing.assert_allclose(ctrl.act(obs), u_next, rtol=1e-9)


@pytest.mark.parametrize("controller", ["elastic-lc", "cascaded"])
def test_the_adaptation_identifies_the_drive_unless_told_not_to(controller):
    env = gym.make("lc_envs/ElasticArm-v0")
    assert make_controller(controller + "+adaptation", env).drive is not None
    assert make_controller(controller + "+adaptation", env, identify_drive=False).drive is None
    assert make_controller(controller, env).drive is None
    assert make_controller(controller, env, identify_drive=True).drive is not None


def test_drive_options_need_the_identification_and_a_window_that_holds_its_blocks():
    env = gym.make("lc_envs/ElasticArm-v0")
    with pytest.raises(ValueError, match="drive_window set.*identify_drive=True"):
        make_controller("elastic-lc", env, drive_window=0.2)
    with pytest.raises(ValueError, match="drive_window .* longer than twice drive_blend"):
        make_controller("elastic-lc", env, identify_drive=True, drive_window=0.04, drive_blend=0.02)
    with pytest.raises(ValueError, match="drive_prior must be > 0"):
        make_controller("elastic-lc", env, identify_drive=True, drive_prior=0.0)


def test_under_a_residual_the_balance_takes_the_command_sent_once_per_tick():
    # mode "torque" adds the residual after the base's act and tells the base what was sent: the
    # second report of a tick replaces the first (here the same command: a zero residual)
    env = gym.make("lc_envs/ElasticArmResidual-v0", base="elastic-lc+adaptation", mode="torque",
                   base_kwargs={"identify_drive": True}, initial_state="random", action_delay=3, **WRONG_DRIVE)
    env.reset(seed=20001)
    for _ in range(300):  # 3 s at the agent's 100 Hz
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    base, plant = env.unwrapped.base, env.unwrapped._plant_env.unwrapped
    assert base.drive.delay[0] == 3
    np.testing.assert_allclose(base.K, plant.stiffness, rtol=1e-3)
