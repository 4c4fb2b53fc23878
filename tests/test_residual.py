"""Residual environments, lc-train and learned policies in lc-eval."""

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
from lc_envs.registration import PLANTS

RESIDUAL_IDS = ["lc_envs/ElasticArmResidual-v0", "lc_envs/FrictionArmResidual-v0"]


def _states(env, policy_action, steps):
    out = []
    for _ in range(steps):
        obs, *_ = env.step(policy_action())
        d = env.unwrapped.plant.data
        out.append(np.concatenate([d.qpos, d.qvel, d.ctrl]))
    return np.array(out)


@pytest.mark.parametrize("rid", RESIDUAL_IDS)
@pytest.mark.parametrize("mode", ["torque", "nullspace", "link", "link_target", "push", "push_target",
                                  "push_torque_target"])
def test_zero_residual_reproduces_the_base_bit_for_bit(rid, mode):
    plant_id = rid.replace("Residual-v0", "-v0")
    residual = gym.make(rid, mode=mode, action_repeat=1)
    residual.reset(seed=5)
    zero = np.zeros(residual.action_space.shape, dtype=np.float32)
    with_residual = _states(residual, lambda: zero, 200)
    plant = gym.make(plant_id, initial_state="random")
    obs, _ = plant.reset(seed=5)
    ctrl = make_controller(PLANTS[plant_id].residual_base, plant)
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
    """The residual environment is an environment of its own: ``env.unwrapped`` is what the
    agent sees, and both checkers check it (the plants are checked in test_envs)."""
    env = gym.make(rid)
    check_env(env, skip_render_check=True)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped)
    assert env.unwrapped.observation_space == env.observation_space
    assert env.unwrapped.action_space.dtype == np.float32 and np.all(env.unwrapped.action_space.high == 1.0)
    assert env.unwrapped.observation_space.shape[0] > env.unwrapped.plant.observation_space.shape[0]


def test_the_friction_residual_id_unwraps_to_what_the_agent_sees():
    unwrapped = gym.make("lc_envs/FrictionArmResidual-v0").unwrapped
    assert unwrapped.observation_space.shape == (26,)
    assert unwrapped.action_space == gym.spaces.Box(-1.0, 1.0, (6,), np.float32)
    assert unwrapped.plant.observation_space.shape == (13,) and unwrapped.base.name == "friction-lc"
    assert unwrapped.obs_slices["H_tilde_base"] == slice(25, 26)  # after H̃, x (5), ẋ (5), v


def test_nullspace_residual_acts_along_the_submanifold_only():
    env = gym.make("lc_envs/FrictionArmResidual-v0", mode="nullspace", scale=3.0)
    obs, _ = env.reset(seed=0)
    inner = env.unwrapped.mode.torque
    plant = env.unwrapped.plant
    u_res = inner(np.array([0.5]), obs)
    q = obs[plant.obs_slices["q"]]
    dec = plant.task.nullspace.evaluate(q, np.zeros(6), gamma=False)
    # in the transformed dynamics the residual is [0; f] with f = scale · a
    np.testing.assert_allclose(dec.J_N_inv.T @ u_res, np.r_[np.zeros(5), 1.5], atol=1e-12)


def test_action_repeat_holds_the_residual_and_sums_rewards():
    kwargs = {"episode_seconds": 1.0, "mode": "torque"}
    repeated = gym.make("lc_envs/FrictionArmResidual-v0", action_repeat=5, **kwargs)
    single = gym.make("lc_envs/FrictionArmResidual-v0", action_repeat=1, **kwargs)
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
    np.testing.assert_array_equal(repeated.unwrapped.plant.data.qpos, single.unwrapped.plant.data.qpos)
    np.testing.assert_allclose(info5["residual_torque"], 0.3 * 2.0, rtol=1e-6)
    assert "base_torque" in info5


def test_task_features_in_the_observation():
    """The features are the base model's task quantities of the measured state: with the exact
    model and no noise they equal the plant's; with masses +20 % or with noise they do not."""
    env = gym.make("lc_envs/FrictionArmResidual-v0", base_state=True)
    obs, info = env.reset(seed=0)
    slices = env.get_wrapper_attr("obs_slices")
    assert obs[slices["H_tilde"]][0] == pytest.approx(info["H_tilde"], abs=1e-12)
    np.testing.assert_allclose(obs[slices["x"]], info["x"], atol=1e-12)
    np.testing.assert_allclose(obs[slices["xdot"]], info["xdot"], atol=1e-12)
    assert obs[slices["v"]][0] == pytest.approx(info["v"], abs=1e-12)
    assert slices["base_state"].stop - slices["base_state"].start == 5 + 5 + 12  # s_d, σ, π̂ of friction-lc
    assert obs.shape == env.observation_space.shape
    assert obs[slices["H_tilde_base"]][0] == pytest.approx(info["H_tilde"], abs=1e-9)
    for kwargs in ({"base_kwargs": {"model_mass_scale": 1.2}}, {"obs_noise": 0.002}):
        other = gym.make("lc_envs/FrictionArmResidual-v0", **kwargs)
        other.reset(seed=1)
        gaps = []
        for _ in range(300):  # 3 s of oscillation
            obs, _, _, _, info = other.step(np.zeros(other.action_space.shape, dtype=np.float32))
            gaps.append(obs[slices["H_tilde"]][0] - info["H_tilde"])
        assert max(np.abs(gaps)) > 1e-4


def test_the_residual_ids_are_sized_for_learning():
    """1000 agent steps of 10 ms from random starts, as spec.max_episode_steps says."""
    for rid in RESIDUAL_IDS:
        env = gym.make(rid)
        assert env.spec.max_episode_steps == 1000 == env.get_wrapper_attr("episode_steps")
        obs, _ = env.reset(seed=0)
        steps, done = 0, False
        while not done:
            _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
            steps, done = steps + 1, terminated or truncated
        assert steps == 1000 and info["time"] == pytest.approx(10.0)
        assert info["truncation_reason"] == "time_limit"


def test_link_residual_passes_through_the_elastic_torque_loop():
    """E(15b) with a constant residual r: added to τ_d, the loop makes the spring torque follow
    τ_des + r (τ̃ → 0, the whole of r arrives); added at the motors, r is a disturbance of
    τ̃̈ + D_τ τ̃̇ + K_τ τ̃ = K B⁻¹ r, and only τ̃ = K r / (B K_τ) of it arrives."""
    r = np.array([0.0, 2.0, 0.0])
    arrived = {}
    for mode in ("link", "torque"):
        env = gym.make("lc_envs/ElasticArmResidual-v0", mode=mode, scale=2.0, action_repeat=1)
        env.reset(seed=0)
        for _ in range(400):  # 0.4 s: the loop's poles (−32 ± 24j 1/s) have settled
            env.step((r / 2.0).astype(np.float32))
        base = env.unwrapped.base
        # τ̃ = τ_s − τ_des of the base's last tick (τ_des with r in link mode, without in torque mode)
        tau_tilde = base.diagnostics()["tau_tilde"]
        arrived[mode] = tau_tilde if mode == "torque" else r + tau_tilde
    plant = env.unwrapped.plant
    gains = base.gains
    np.testing.assert_allclose(arrived["link"], r, atol=0.05 * 2.0)
    np.testing.assert_allclose(arrived["torque"], plant.stiffness * r / (plant.motor_inertia * gains.K_tau), atol=0.05)


@pytest.mark.parametrize("mode", ["push", "nullspace", "torque"])
def test_action_repeat_holds_the_action_and_changes_nothing_else(mode):
    """k ticks of one agent step are k steps at action_repeat=1 with the action held, bit for
    bit (eval.floquet steps residual designs tick by tick this way), an adapting base included."""
    kwargs = {"mode": mode, "base": "friction-lc+adaptation", "base_kwargs": {"model_mass_scale": 1.2}}
    held = gym.make("lc_envs/FrictionArmResidual-v0", action_repeat=1, max_episode_steps=-1, **kwargs)
    repeated = gym.make("lc_envs/FrictionArmResidual-v0", action_repeat=10, **kwargs)
    held.reset(seed=3)
    repeated.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(30):
        a = rng.uniform(-1.0, 1.0, repeated.action_space.shape).astype(np.float32)
        for _ in range(10):
            obs_held, *_ = held.step(a)
        obs_repeated, *_ = repeated.step(a)
        assert np.array_equal(obs_held, obs_repeated)


def test_push_target_is_the_push_and_the_target_shift_together():
    """push_target's torque is push's at a[0]; its base observation is link_target's shift at a[1]."""
    combined = gym.make("lc_envs/FrictionArmResidual-v0", mode="push_target").unwrapped
    push = gym.make("lc_envs/FrictionArmResidual-v0", mode="push").unwrapped
    target = gym.make("lc_envs/FrictionArmResidual-v0", mode="link_target").unwrapped
    obs, _ = combined.reset(seed=2)
    push.reset(seed=2)
    target.reset(seed=2)
    plant_obs = combined._obs.copy()
    plant_obs[combined.plant.obs_slices["H_d"]] = 10.0  # a deficit the gate lets through
    a = np.array([0.7, -0.4])
    np.testing.assert_array_equal(combined.mode.torque(a, plant_obs), push.mode.torque(a[:1], plant_obs))
    assert np.abs(combined.mode.torque(a, plant_obs)).max() > 0.0
    np.testing.assert_array_equal(combined.mode.base_observation(a, plant_obs),
                                  target.mode.base_observation(np.r_[np.zeros(6), a[1]], plant_obs))


def test_push_acts_only_below_the_cycle_as_the_base_measures_it():
    """push: no force while the base's model measures H ≥ 0.9 H_d (the base, bit for bit,
    whatever a), the full scale · a Nᵀ at H ≤ 0.7 H_d, half of it at 0.8 H_d."""
    env = gym.make("lc_envs/FrictionArmResidual-v0", mode="push", action_repeat=1, max_episode_steps=-1)
    base = gym.make("lc_envs/FrictionArmResidual-v0", mode="nullspace", action_repeat=1, max_episode_steps=-1)
    env.reset(seed=1)
    base.reset(seed=1)
    # without a force the two are friction-lc; on seed 1 it keeps H above 0.98 H_d after 3 s
    _states(env, lambda: np.zeros(1, dtype=np.float32), 3000)
    _states(base, lambda: np.zeros(1, dtype=np.float32), 3000)
    rng = np.random.default_rng(0)
    on_cycle = _states(env, lambda: rng.uniform(-1, 1, 1).astype(np.float32), 2000)
    assert np.array_equal(on_cycle, _states(base, lambda: np.zeros(1, dtype=np.float32), 2000))
    residual = env.unwrapped.mode.torque
    ctrl = env.unwrapped.base
    obs = env.unwrapped._obs.copy()  # the plant's last observation
    plant = env.unwrapped.plant
    n_row = plant.task.nullspace.projector(obs[plant.obs_slices["q"]])
    h_base = ctrl.energy_estimate(obs)
    for energy, gate in ((0.95, 0.0), (0.8, 0.5), (0.7, 1.0), (0.0, 1.0)):
        obs[plant.obs_slices["H_d"]] = h_base / energy if energy else 1e6 * h_base
        np.testing.assert_allclose(residual(np.array([-1.0]), obs), -2.0 * gate * n_row, rtol=1e-9, atol=1e-15)


def test_push_restarts_an_arm_that_friction_has_stopped():
    """friction-lc+adaptation with masses +20 % lets friction stop the arm below H_d from start 20000
    (its pumping torque is ∝ v, and at rest the energy balance says nothing). A force sign(v)
    along the nullspace while the base measures a deficit restarts it, and the adaptation then
    learns the masses; without it the arm stays at rest. The policy reads the observation only."""
    results = {}
    for push in (False, True):
        env = gym.make("lc_envs/FrictionArmResidual-v0", mode="push", base="friction-lc+adaptation",
                       base_kwargs={"model_mass_scale": 1.2}, max_episode_steps=-1)
        sl = env.get_wrapper_attr("obs_slices")
        obs, _ = env.reset(seed=20000)
        h = []
        for _ in range(1000):
            v = obs[sl["v"]][0]
            a = (1.0 if v >= 0.0 else -1.0) if push else 0.0
            obs, _, _, _, info = env.step(np.array([a], dtype=np.float32))
            h.append(info["H_tilde"])
        results[push] = float(np.sqrt(np.mean(np.square(h[-200:])))), env.unwrapped.base.adaptation.link_scale
    assert results[False][0] > 0.1
    assert results[True][0] < 0.01
    np.testing.assert_allclose(results[True][1][3:], 1 / 1.2, atol=0.05)  # the links the cycle moves


def test_base_randomization_is_seeded_and_rebuilds_the_base():
    env = gym.make("lc_envs/FrictionArmResidual-v0", base_randomization={"model_mass_scale": [0.9, 1.1]})
    drawn = [env.reset(seed=s)[1]["base_kwargs"]["model_mass_scale"] for s in (3, 4, 3)]
    assert drawn[0] == drawn[2] != drawn[1] and all(0.9 <= s <= 1.1 for s in drawn)
    env.reset(seed=3)
    assert np.all(env.unwrapped.base.gains.model_mass_scale == drawn[0])


def test_plant_randomization_is_seeded_rebuilds_the_plant_and_never_the_bases_model():
    env = gym.make("lc_envs/FrictionArmResidual-v0", base="friction-lc+adaptation", mode="link_target",
                   plant_randomization={"payload_mass": [0.0, 1.0], "payload_offset": [[0, 0, -0.15], [0, 0, -0.05]],
                                        "coulomb_friction": [0.2, 0.3]})
    drawn = [env.reset(seed=s)[1]["plant_kwargs"] for s in (3, 4, 3)]
    assert drawn[0] == drawn[2] != drawn[1]
    residual = env.unwrapped
    mass = drawn[2]["payload"]["mass"]
    assert 0.0 <= mass <= 1.0 and -0.15 <= drawn[2]["payload"]["offset"][2] <= -0.05
    nominal_hand = residual.plant.nominal.dynamics.link_masses[-1]
    assert residual.plant.dynamics.link_masses[-1] == pytest.approx(nominal_hand + mass)
    np.testing.assert_array_equal(residual.plant.coulomb_friction, drawn[2]["coulomb_friction"])
    assert residual.base.model.link_masses[-1] == nominal_hand  # the base knows the description only
    first = [env.reset(seed=9)[0], env.reset()[0]]  # a reset without a seed continues the seeded stream
    again = [env.reset(seed=9)[0], env.reset()[0]]
    np.testing.assert_array_equal(first[1], again[1])


@pytest.mark.parametrize(("spec", "kwargs", "match"), [
    ({"stiffness_scale": [0.9, 1.0]}, {}, "'stiffness_scale' is not a randomizable plant option of FrictionArmEnv"),
    ({"payload_offset": [[0, 0, 0], [0, 0, 0.1]]}, {}, "payload_offset needs payload_mass"),
    ({"payload_mass": [1.0, 0.5]}, {}, "high"),
    ({"payload_mass": 1.0}, {}, r"must be \[low, high\]"),
    ({"payload_mass": [0.0, 1.0]}, {"payload": {"mass": 1.0}}, "which the keywords also fix"),
    ({"mass_scale": [0.9, 1.1]}, {"mass_scale": 1.2}, "which the keywords also fix"),
])
def test_bad_plant_randomization_names_the_fault(spec, kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("lc_envs/FrictionArmResidual-v0", plant_randomization=spec, **kwargs)


def test_no_base_commands_the_torques():
    env = gym.make("lc_envs/FrictionArmResidual-v0", base="none")
    env.reset(seed=0)
    env.step(np.full(6, 0.5, dtype=np.float32))
    np.testing.assert_allclose(env.unwrapped.plant.data.ctrl, 0.5 * 100.0)


@pytest.mark.slow
def test_tiny_training_run_through_the_cli_then_lc_eval(tmp_path):
    run = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "train.cli", "--env", "lc_envs/FrictionArmResidual-v0", "--algo", "sac",
         "--timesteps", "300", "--seed", "0", "--out", str(run), "--env-kwargs", '{"episode_seconds": 0.2}',
         "--hyperparams", str(_write(tmp_path / "hp.json", {"learning_starts": 100, "batch_size": 32, "eval_freq": 100,
                                                            "eval_episodes": 1})), "--quiet"],
        capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    config = json.loads((run / "config.json").read_text())
    assert config["env_id"] == "lc_envs/FrictionArmResidual-v0" and config["base"] == "friction-lc"
    assert config["algo"] == "sac" and config["seed"] == 0 and config["hyperparams"]["batch_size"] == 32
    assert "stable-baselines3" in config["versions"]
    model = SAC.load(run / "model.zip")
    assert model.num_timesteps == 300
    assert (run / "best_model.zip").exists()
    assert not list(run.glob("*.pkl"))  # nothing a later load would have to unpickle
    with np.load(run / "replay_buffer.npz") as buffer:  # the transitions it holds, not its capacity
        assert len(buffer["observations"]) == 300
    evaluations = [json.loads(line) for line in (run / "evaluations.jsonl").read_text().splitlines()]
    assert [e["timesteps"] for e in evaluations] == [100, 200, 300]
    # TensorBoard has the orbit metrics at the steps the evaluations ran
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    (events,) = (run / "tb").rglob("events.out.tfevents.*")
    acc = EventAccumulator(str(events))
    acc.Reload()
    for tag, key in (("eval/energy_rmse", "energy_rmse"), ("eval/orbit_error", "orbit_error")):
        scalars = acc.Scalars(tag)
        assert [s.step for s in scalars] == [100, 200, 300]
        assert [s.value for s in scalars] == pytest.approx([e[key] for e in evaluations], rel=1e-6)
    # and SB3's own curves beside them (15 episodes of 20 agent steps, gradient steps after 100)
    tags = set(acc.Tags()["scalars"])
    assert {"rollout/ep_rew_mean", "train/actor_loss", "train/critic_loss"} <= tags, tags
    out = tmp_path / "eval"
    proc = subprocess.run([sys.executable, "-m", "eval.cli", "--policy", str(run), "--episodes", "1", "--out",
                           str(out), "--no-floquet", "--quiet"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    record = json.loads((out / "episodes.jsonl").read_text().splitlines()[0])
    assert record["controller"] == "sac+friction-lc" and record["env"] == "lc_envs/FrictionArmResidual-v0"
    assert record["metrics"]["energy_rmse"] is not None
    # resuming continues the same run
    proc = subprocess.run(
        [sys.executable, "-m", "train.cli", "--env", "lc_envs/FrictionArmResidual-v0", "--algo", "sac",
         "--timesteps", "400", "--seed", "0", "--out", str(run), "--env-kwargs", '{"episode_seconds": 0.2}',
         "--hyperparams", str(tmp_path / "hp.json"), "--resume", "--quiet"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert SAC.load(run / "model.zip").num_timesteps == 400
    with np.load(run / "replay_buffer.npz") as buffer:  # the stored transitions and the new ones
        assert len(buffer["observations"]) == 400
    # the evaluation schedule goes on where it stopped (not at 301, 302, ...)
    assert [json.loads(line)["timesteps"] for line in (run / "evaluations.jsonl").read_text().splitlines()] == \
        [100, 200, 300, 400]


def _write(path, value):
    path.write_text(json.dumps(value))
    return path


def test_effort_metrics_count_every_tick_the_residual_holds():
    """With a = 0 held for 10 ticks the plant runs exactly as under the base alone; the effort
    metrics must agree with the base's, which a record once per agent step would not (it misses
    the first ticks' peak)."""
    from eval.trajectory import rollout

    class Zero:
        name = "zero"

        def check_env(self, env):
            pass

        def reset(self, obs):
            pass

        def act(self, obs):
            return np.zeros(1, dtype=np.float32)

    residual = rollout(gym.make("lc_envs/FrictionArmResidual-v0", mode="nullspace", episode_seconds=0.5), Zero(), 3)
    plant = gym.make("lc_envs/FrictionArm-v0", initial_state="random", episode_seconds=0.5)
    base = rollout(plant, make_controller("friction-lc", plant), 3)
    for key in ("torque_sq_integral", "motor_work_pos", "peak_torque"):
        assert getattr(residual, key) == pytest.approx(getattr(base, key), rel=1e-12), key
