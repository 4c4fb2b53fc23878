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
@pytest.mark.parametrize("mode", ["torque", "nullspace", "link", "link_target", "model", "model_nullspace",
                                  "model_adaptive", "model_adaptive_nullspace"])
def test_zero_residual_reproduces_the_base_bit_for_bit(rid, mode):
    plant_id = rid.replace("Residual-v0", "-v0")
    residual = gym.make(rid, mode=mode, action_repeat=1)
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
    # the base's own energy error: its model's energy of the state, minus H_d
    base = env.get_wrapper_attr("base")
    plant = env.unwrapped
    q, qdot = obs[slices["q"]], obs[slices["qdot"]]
    h_model = base.task.terms(q, qdot)[0]
    assert obs[slices["H_tilde_base"]][0] == pytest.approx(h_model - plant.task.schedule(0.0))
    # with the exact model the two energy errors agree; with masses +20 % they do not
    assert obs[slices["H_tilde_base"]][0] == pytest.approx(info["H_tilde"], abs=1e-9)
    wrong = gym.make("lc_envs/FrictionArmResidual-v0", base_kwargs={"model_mass_scale": 1.2})
    wrong.reset(seed=1)
    gaps = []
    for _ in range(300):  # 3 s of oscillation: the masses scale its kinetic energy
        obs, _, _, _, info = wrong.step(np.zeros(wrong.action_space.shape, dtype=np.float32))
        gaps.append(obs[slices["H_tilde_base"]][0] - info["H_tilde"])
    assert max(np.abs(gaps)) > 0.02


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
        base = env.get_wrapper_attr("base")
        # τ̃ = τ_s − τ_des of the base's last tick (τ_des with r in link mode, without in torque mode)
        tau_tilde = base.diagnostics()["tau_tilde"]
        arrived[mode] = tau_tilde if mode == "torque" else r + tau_tilde
    plant = env.unwrapped
    gains = base.gains
    np.testing.assert_allclose(arrived["link"], r, atol=0.05 * 2.0)
    np.testing.assert_allclose(arrived["torque"], plant.stiffness * r / (plant.motor_inertia * gains.K_tau), atol=0.05)


def _drive_correction(env, target: float) -> float:
    """The rate that moves the model correction w to ``target`` within one agent step, clipped to [-1, 1]."""
    dw = env.get_wrapper_attr("_dw") * env.get_wrapper_attr("action_repeat")  # per tick, times the ticks
    return float(np.clip((target - env.get_wrapper_attr("model_correction")) / dw, -1.0, 1.0))


def test_model_residual_removes_a_model_error():
    """The exact correction in the residual's own terms: with masses +20 % friction-lc regulates its
    model's energy; w = (1/1.2 - 1)/0.2 puts the base's model at s (1 + 0.2 w) = 1 and restores the
    exact law, w = 0 keeps the error."""
    errors = {}
    for label, target, base_kwargs in (("wrong model", 0.0, {"model_mass_scale": 1.2}),
                                       ("model residual", (1 / 1.2 - 1) / 0.2, {"model_mass_scale": 1.2}),
                                       ("exact model", 0.0, {})):
        env = gym.make("lc_envs/FrictionArmResidual-v0", mode="model", base_kwargs=base_kwargs)
        env.reset(seed=1)
        h = []
        for _ in range(1000):
            obs, _, _, _, info = env.step(np.array([_drive_correction(env, target)], dtype=np.float32))
            h.append(info["H_tilde"])
        assert obs[env.get_wrapper_attr("obs_slices")["model_correction"]][0] == pytest.approx(target)
        errors[label] = float(np.sqrt(np.mean(np.square(h[-200:]))))
    assert errors["wrong model"] > 0.02
    assert errors["model residual"] < errors["wrong model"] / 10
    assert errors["model residual"] == pytest.approx(errors["exact model"], rel=0.2)


@pytest.mark.parametrize("mode", ["model", "model_adaptive_nullspace", "nullspace"])
def test_action_repeat_holds_the_action_and_changes_nothing_else(mode):
    """k ticks of one agent step are k steps at action_repeat=1 with the action held, bit for
    bit (eval.floquet steps residual designs tick by tick this way)."""
    held = gym.make("lc_envs/FrictionArmResidual-v0", mode=mode, action_repeat=1,
                    base_kwargs={"model_mass_scale": 1.2}, max_episode_steps=-1)
    repeated = gym.make("lc_envs/FrictionArmResidual-v0", mode=mode, action_repeat=10,
                        base_kwargs={"model_mass_scale": 1.2})
    held.reset(seed=3)
    repeated.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(30):
        a = rng.uniform(-1.0, 1.0, repeated.action_space.shape).astype(np.float32)
        for _ in range(10):
            obs_held, *_ = held.step(a)
        obs_repeated, *_ = repeated.step(a)
        assert np.array_equal(obs_held, obs_repeated)
        assert held.get_wrapper_attr("model_correction") == repeated.get_wrapper_attr("model_correction")


def test_model_correction_integrates_the_rate_and_travels_with_the_base_state():
    env = gym.make("lc_envs/ElasticArmResidual-v0", mode="model", model_rate=0.5)
    env.reset(seed=0)
    for _ in range(30):
        env.step(np.array([1.0], dtype=np.float32))
    # 30 agent steps of 10 ticks of 1 ms at 0.5 /s
    assert env.get_wrapper_attr("model_correction") == pytest.approx(30 * 10 * 1e-3 * 0.5)
    for _ in range(400):
        env.step(np.array([1.0], dtype=np.float32))
    assert env.get_wrapper_attr("model_correction") == 1.0  # clipped to [-1, 1]
    state = env.get_wrapper_attr("base_state_dict")()
    env.reset(seed=0)
    assert env.get_wrapper_attr("model_correction") == 0.0
    env.reset(seed=0, options={"base_state": state})
    assert env.get_wrapper_attr("model_correction") == 1.0


def _adapt(env, seed: int, gain: float, pump: bool, steps: int = 1000) -> tuple[float, float]:
    """Run an adaptation law made of the observation alone: ẇ ∝ −gain · (H_w − H) ∂H_w/∂w, and with
    ``pump`` a nullspace force sign(v) while H is more than 10 % below H_d. (final w, energy_rmse)."""
    sl = env.get_wrapper_attr("obs_slices")
    obs, _ = env.reset(seed=seed)
    h = []
    for _ in range(steps):
        a = [-gain * obs[sl["H_model_gradient"]][0]]
        if pump:
            low = obs[sl["H_tilde"]][0] < -0.1 * obs[sl["H_d"]][0]
            a.append(float(np.sign(obs[sl["v"]][0])) if low else 0.0)
        obs, _, _, _, info = env.step(np.clip(a, -1.0, 1.0).astype(np.float32))
        h.append(info["H_tilde"])
    return float(obs[sl["model_correction"]][0]), float(np.sqrt(np.mean(np.square(h[-200:]))))


@pytest.mark.parametrize("seed", [1, 3])
def test_model_gradient_feature_points_to_the_exact_correction(seed):
    """(H_w − H) ∂H_w/∂w is the gradient of ½ (H_w − H)² in w: descending it drives w to the exact
    correction (1/1.2 − 1)/0.2 of a +20 % mass model; ascending it (the wrong sign) drives w away."""
    w_exact = (1 / 1.2 - 1) / 0.2
    results = {}
    for label, gain in (("descent", 1000.0), ("ascent", -1000.0)):
        env = gym.make("lc_envs/FrictionArmResidual-v0", mode="model", base_kwargs={"model_mass_scale": 1.2})
        results[label] = _adapt(env, seed, gain, pump=False)
    w, energy = results["descent"]
    assert w == pytest.approx(w_exact, abs=0.01) and energy < 0.005
    w, energy = results["ascent"]
    assert w > 0.2 and energy > 0.05


def test_model_nullspace_residual_restarts_an_arm_at_rest():
    """On seed 0 friction-lc with masses +20 % lets friction stop the arm below H_d before the model
    correction has learned anything (no motion: no gradient, and the base's pumping torque is ∝ v).
    The nullspace force of mode model_nullspace pumps energy in with sign(v) and the correction then
    converges; the model correction alone (mode model, same law) stays stuck."""
    w_exact = (1 / 1.2 - 1) / 0.2
    results = {}
    for mode in ("model", "model_nullspace"):
        env = gym.make("lc_envs/FrictionArmResidual-v0", mode=mode, base_kwargs={"model_mass_scale": 1.2})
        results[mode] = _adapt(env, 0, 1000.0, pump=mode == "model_nullspace")
    w, energy = results["model"]
    assert abs(w - w_exact) > 0.3 and energy > 0.1
    w, energy = results["model_nullspace"]
    assert w == pytest.approx(w_exact, abs=0.01) and energy < 0.03


def test_model_adaptive_residual_is_the_base_whatever_it_does_where_the_model_is_right():
    """With the exact model H_w = H at w = 0: the adaptation law never moves w, and any action
    (here random gains) leaves the base's motion bit for bit."""
    adaptive = gym.make("lc_envs/ElasticArmResidual-v0", mode="model_adaptive", action_repeat=1, max_episode_steps=-1)
    base = gym.make("lc_envs/ElasticArmResidual-v0", mode="model", action_repeat=1, max_episode_steps=-1)
    adaptive.reset(seed=2)
    base.reset(seed=2)
    rng = np.random.default_rng(0)
    moved = _states(adaptive, lambda: rng.uniform(-1.0, 1.0, 1).astype(np.float32), 300)
    assert np.array_equal(moved, _states(base, lambda: np.zeros(1, dtype=np.float32), 300))
    assert adaptive.get_wrapper_attr("model_correction") == 0.0


def test_adaptive_nullspace_force_acts_only_below_the_cycle():
    """model_adaptive_nullspace: no force at all while H ≥ 0.9 H_d (the base, bit for bit,
    where its model is right, whatever a[1]), the full scale · a[1] Nᵀ at H ≤ 0.7 H_d, half of
    it at 0.8 H_d."""
    env = gym.make("lc_envs/FrictionArmResidual-v0", mode="model_adaptive_nullspace", action_repeat=1,
                   max_episode_steps=-1)
    base = gym.make("lc_envs/FrictionArmResidual-v0", mode="model", action_repeat=1, max_episode_steps=-1)
    env.reset(seed=1)
    base.reset(seed=1)
    # without a force the two are friction-lc; on seed 1 it keeps H above 0.98 H_d after 3 s
    _states(env, lambda: np.zeros(2, dtype=np.float32), 3000)
    _states(base, lambda: np.zeros(1, dtype=np.float32), 3000)
    rng = np.random.default_rng(0)
    on_cycle = _states(env, lambda: rng.uniform(-1, 1, 2).astype(np.float32), 2000)
    assert np.array_equal(on_cycle, _states(base, lambda: np.zeros(1, dtype=np.float32), 2000))
    residual = env.get_wrapper_attr("residual_torque")
    obs = env.get_wrapper_attr("_obs")
    h_d = obs[env.unwrapped.obs_slices["H_d"]][0]
    n_row = env.unwrapped.task.nullspace.projector(obs[env.unwrapped.obs_slices["q"]])
    for energy, gate in ((0.95, 0.0), (0.8, 0.5), (0.7, 1.0), (0.0, 1.0)):
        env.set_wrapper_attr("_h", energy * h_d)
        np.testing.assert_allclose(residual(np.array([0.0, -1.0]), obs), -2.0 * gate * n_row, rtol=1e-12, atol=0)


@pytest.mark.parametrize("gain", [5.0, -5.0])
def test_model_adaptive_law_shrinks_the_model_error_at_every_tick(gain):
    """On FrictionArm the model's energy is linear in its masses (T is, Paper F's potential holds
    none), so H_w − H = S (w − w*) and the law's Euler step is w − w* ← (1 − λ dt)(w − w*) with
    0 ≤ λ ≤ 2γ: |w − w*| never grows, and converges on the cycle. The same law with the gain's
    sign reversed, the wrong one, must fail both."""
    w_exact = (1 / 1.2 - 1) / 0.2
    env = gym.make("lc_envs/FrictionArmResidual-v0", mode="model_adaptive", action_repeat=1,
                   base_kwargs={"model_mass_scale": 1.2}, max_episode_steps=-1)
    env.set_wrapper_attr("model_gain", gain)  # bypasses the check that rejects the wrong sign
    env.reset(seed=1)
    error = [abs(env.get_wrapper_attr("model_correction") - w_exact)]
    for _ in range(10_000):
        env.step(np.zeros(1, dtype=np.float32))
        error.append(abs(env.get_wrapper_attr("model_correction") - w_exact))
    grows = np.diff(error) > 1e-12
    if gain > 0:
        assert not grows.any() and error[-1] < 1e-4
    else:
        assert grows.any() and error[-1] > 0.1


@pytest.mark.parametrize("scale", [0.9, 1.1])
def test_model_adaptive_law_removes_elastic_lcs_mass_error(scale):
    """elastic-lc with masses scaled by 0.9 or 1.1: the law at a = 0 drives w to the correction
    (1/scale − 1)/0.15 (within 0.01: U(q̄) moves with the masses, so H_w is linear in w only
    nearly) and cuts the energy and constraint errors of the last second by more than 10x."""
    errors = {}
    for mode in ("model", "model_adaptive"):
        env = gym.make("lc_envs/ElasticArmResidual-v0", mode=mode, model_scale=0.15, episode_seconds=4.0,
                       base_kwargs={"model_mass_scale": scale}, max_episode_steps=-1)
        env.reset(seed=4)
        h, x = [], []
        for _ in range(400):
            _, _, _, _, info = env.step(np.zeros(1, dtype=np.float32))
            h.append(info["H_tilde"])
            x.append(np.linalg.norm(info["x"]))
        errors[mode] = (float(np.sqrt(np.mean(np.square(h[-100:])))), float(np.sqrt(np.mean(np.square(x[-100:])))))
        if mode == "model_adaptive":
            assert env.get_wrapper_attr("model_correction") == pytest.approx((1 / scale - 1) / 0.15, abs=0.01)
    assert errors["model_adaptive"][0] < errors["model"][0] / 10
    assert errors["model_adaptive"][1] < errors["model"][1] / 10


def test_base_randomization_is_seeded_and_rebuilds_the_base():
    env = gym.make("lc_envs/FrictionArmResidual-v0", base_randomization={"model_mass_scale": [0.9, 1.1]})
    drawn = [env.reset(seed=s)[1]["base_kwargs"]["model_mass_scale"] for s in (3, 4, 3)]
    assert drawn[0] == drawn[2] != drawn[1] and all(0.9 <= s <= 1.1 for s in drawn)
    env.reset(seed=3)
    assert np.all(env.get_wrapper_attr("base").gains.model_mass_scale == drawn[0])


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


def test_effort_metrics_count_every_tick_the_residual_holds():
    """With a = 0 held for 10 ticks the plant runs exactly as under the base alone; the effort
    metrics must agree with the base's, which a record once per agent step would not (it misses
    the first ticks' peak)."""
    from eval.trajectory import rollout

    class Zero:
        def reset(self, obs):
            pass

        def act(self, obs):
            return np.zeros(1, dtype=np.float32)

    residual = rollout(gym.make("lc_envs/FrictionArmResidual-v0", mode="nullspace", episode_seconds=0.5), Zero(), 3)
    plant = gym.make("lc_envs/FrictionArm-v0", initial_state="random", episode_seconds=0.5)
    base = rollout(plant, make_controller("friction-lc", plant), 3)
    for key in ("torque_sq_integral", "motor_work_pos", "peak_torque"):
        assert getattr(residual, key) == pytest.approx(getattr(base, key), rel=1e-12), key
