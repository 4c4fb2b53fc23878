"""The observation contract: a policy sees only what a robot's controller can measure.

The plant computes its reward from its exact task quantities (H, x, ẋ, v of the true state)
and reports them in ``info``; replacing every one of them with NaN, after the reward, must
leave every policy's observations and actions bit for bit unchanged: residual environments
of every mode (the features and the base's torque) and every adapting controller. A
deliberately leaking feature, one that reads ``info``, must fail the same check.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import lc_envs  # noqa: F401
from baselines import make_controller
from baselines.residual import ResidualEnv
from baselines.residual_modes import MODES
from baselines.rules import RULES
from eval.designs import LEARNED_DESIGNS, POLICIES, RULE_DESIGNS

#: the plant's exact task quantities in ``info``
TASK_KEYS = ("H", "H_tilde", "x", "xdot", "v")


class _Blind(gym.Wrapper):
    """Every task quantity of the plant's info replaced by NaN (its reward is already computed)."""

    def _blind(self, info):
        return {k: (np.full_like(np.asarray(v, dtype=float), np.nan) if k in TASK_KEYS else v) for k, v in info.items()}

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return obs, self._blind(info)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, self._blind(info)


def _residual_env(rid: str, blind: bool, env_class: type[ResidualEnv] = ResidualEnv, **kwargs) -> gym.Env:
    """The residual id's environment, rebuilt on its plant with the plant's info optionally
    blinded (what the residual environment receives from the plant)."""
    made = gym.make(rid, action_repeat=2, **kwargs).unwrapped
    plant = _Blind(made.plant) if blind else made.plant
    options = {k: kwargs[k] for k in ("base_kwargs", "base_state", "rule", "gate") if k in kwargs}
    return env_class(plant, kwargs.get("base", made.base), made.scale, mode=made.mode, action_repeat=2, **options)


def _run_residual(env: gym.Env, steps: int = 60):
    rng = np.random.default_rng(3)
    obs, _ = env.reset(seed=11)
    observations, torques = [obs], []
    for _ in range(steps):
        action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        obs, _, terminated, truncated, info = env.step(action)
        observations.append(obs)
        torques.append(np.concatenate([info["base_torque"], info["residual_torque"]]))
        if terminated or truncated:
            break
    return np.array(observations), np.array(torques)


_CASES = [("lc_envs/FrictionArmResidual-v0", mode, base) for mode in MODES
          for base in ("friction-lc", "friction-lc+adaptation")]
_CASES += [("lc_envs/ElasticArmResidual-v0", mode, "elastic-lc+adaptation") for mode in MODES]
_CASES += [("lc_envs/FrictionArmResidual-v0", "torque", "none"), ("lc_envs/FrictionArmResidual-v0", "nullspace", "none")]


@pytest.mark.parametrize(("rid", "mode", "base"), _CASES)
def test_residual_observations_and_actions_ignore_the_plants_task_info(rid, mode, base):
    kwargs = {"mode": mode, "base": base, "base_state": base != "none", "episode_seconds": 0.5}
    if base != "none":
        kwargs["base_kwargs"] = {"model_mass_scale": 1.15}
    seeing = _run_residual(_residual_env(rid, False, **kwargs))
    blind = _run_residual(_residual_env(rid, True, **kwargs))
    for a, b in zip(seeing, blind, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.isfinite(seeing[0]).all()


def _learned_environments() -> list[tuple[str, dict]]:
    """The environment of every learned design, once per set of keywords (the seeds share theirs)."""
    out = {}
    for designs in LEARNED_DESIGNS.values():
        for _, policy, _ in designs:
            spec = POLICIES[policy]
            kwargs = spec.trained_env_kwargs
            out.setdefault(repr(sorted(kwargs.items())), (spec.env_id, kwargs))
    return list(out.values())


@pytest.mark.parametrize(("rid", "kwargs"), _learned_environments())
def test_every_learned_designs_environment_ignores_the_plants_task_info(rid, kwargs):
    """The environment each shipped policy acts in, under the plant it was trained on (a rule and a
    gate included), gives the same observations and torques whatever the plant's info holds."""
    kwargs = {**kwargs, "episode_seconds": 0.5}
    seeing = _run_residual(_residual_env(rid, False, **kwargs))
    blind = _run_residual(_residual_env(rid, True, **kwargs))
    for a, b in zip(seeing, blind, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.abs(seeing[1]).max() > 0.0


@pytest.mark.parametrize(("env_id", "controller", "options"), [
    ("lc_envs/FrictionArm-v0", "friction-lc+adaptation", {}), ("lc_envs/FrictionArm-v0", "rigid-lc+adaptation", {}),
    ("lc_envs/ElasticArm-v0", "elastic-lc+adaptation", {}), ("lc_envs/ElasticArm-v0", "cascaded+adaptation", {}),
    ("lc_envs/ElasticArm-v0", "elastic-lc+adaptation", {"identify_drive": False})])
def test_adapting_controllers_act_from_the_measured_state_alone(env_id, controller, options):
    """An adapting controller's commands depend on the observation and its own state only: the
    same observations give the same commands whatever the plant's info holds (the controller
    never receives it), and the estimate moves (the check is not vacuous)."""
    env = gym.make(env_id, initial_state="random", obs_noise=0.001, max_episode_steps=-1)
    ctrl = make_controller(controller, env, model_mass_scale=1.15, **options)
    obs, _ = env.reset(seed=4)
    ctrl.reset(obs)
    observations, commands = [obs], []
    for _ in range(300):
        u = ctrl.act(obs)
        commands.append(u)
        obs, *_ = env.step(u)
        observations.append(obs)
    replay = make_controller(controller, env, model_mass_scale=1.15, **options)
    replay.reset(observations[0])
    again = [replay.act(o) for o in observations[:-1]]
    np.testing.assert_array_equal(np.array(commands), np.array(again))
    assert np.abs(ctrl.adaptation.estimate[:ctrl.adaptation.n] - 1.0).max() > 0.0
    if ctrl.drive is not None:
        assert np.abs(ctrl.drive.estimate[:, :2] / ctrl.drive.prior - 1.0).max() > 0.0


@pytest.mark.parametrize(("rid", "rule", "kwargs"), [(rid, rule, kwargs) for designs in RULE_DESIGNS.values()
                                                     for _, rule, rid, kwargs, _ in designs])
def test_hand_written_rules_act_from_the_measured_state_alone(rid, rule, kwargs):
    """Each rule design's observations and actions, under a plant-side payload with noise, are
    the same whatever the plant's info holds."""
    kwargs = {**kwargs, "episode_seconds": 0.5, "obs_noise": 0.001, "payload": {"mass_ratio": 0.3}}

    def run(blind: bool):
        env = _residual_env(rid, blind, **kwargs)
        policy = RULES[rule](env)
        obs, _ = env.reset(seed=5)
        policy.reset(obs)
        observations, actions = [obs], []
        for _ in range(40):
            action = policy.act(obs)
            obs, *_ = env.step(action)
            observations.append(obs)
            actions.append(action)
        return np.array(observations), np.array(actions)

    seeing, blind = run(False), run(True)
    for a, b in zip(seeing, blind, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.abs(seeing[1]).max() > 0.0


def test_a_feature_that_reads_info_fails_the_contract():
    """The control: a residual environment with H̃ taken from the plant's info is caught by the same check."""

    class Leaking(ResidualEnv):
        def step(self, action):
            obs, reward, terminated, truncated, info = super().step(action)
            obs[self.obs_slices["H_tilde"]] = info["H_tilde"]
            return obs, reward, terminated, truncated, info

    def run(blind: bool):
        env = _residual_env("lc_envs/FrictionArmResidual-v0", blind, Leaking, mode="torque", base="friction-lc",
                            episode_seconds=0.5)
        return _run_residual(env, steps=20)

    seeing, blind = run(False), run(True)
    assert not np.array_equal(seeing[0], blind[0], equal_nan=True)
