"""One simulated episode: run a policy in an environment and record its time series.

The recorder samples every control step (or every k-th step for very short control
periods, at most ``record_hz`` samples per second) and keeps, per sample: time [s], H and
H_d [J], the constraint coordinates x, the link angles q [rad], the applied motor torques u
[N m], the motor power uᵀω [W] and the kinetic-energy split ½ ẋᵀΛxẋ, ½ Λn v² [J] of the
plant's (nominal) model. Effort integrals use every control step, not only the samples.
A controller that finds no constrained minimum q̄_x(η) (a start far from the submanifold)
ends the episode like a divergence, with the reason.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lc_envs.constrained_minimum import ConstrainedMinimumError

__all__ = ["Trajectory", "rollout", "SERIES"]

#: the recorded time series
SERIES = ("t", "H", "H_d", "x", "q", "qdot", "u", "motor_power", "ke_constraint", "ke_nullspace")


@dataclass
class Trajectory:
    """Recorded time series of one episode (arrays over samples) and the run's totals."""

    t: np.ndarray
    H: np.ndarray
    H_d: np.ndarray
    x: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    u: np.ndarray
    motor_power: np.ndarray
    ke_constraint: np.ndarray
    ke_nullspace: np.ndarray
    #: ∫ ‖u‖² dt [N² m² s], ∫ max(0, uᵀω) dt [J] and max |u_i| [N m], over every control step
    torque_sq_integral: float
    motor_work_pos: float
    peak_torque: float
    steps: int
    total_reward: float
    episode_seconds: float
    truncation_reason: str | None
    wall_seconds: float
    schedule: list[list[float]] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        """The time series, for ``np.savez``."""
        return {k: getattr(self, k) for k in SERIES}


def rollout(env, policy, seed: int | None, record_hz: float = 1000.0, progress=None,
            reset_options: dict[str, Any] | None = None) -> Trajectory:
    """Run one episode of ``policy`` (with ``reset(obs)`` and ``act(obs)``) in ``env``.

    Args:
        env: an lc_envs environment (wrapped or not); it is reset with ``seed``.
        policy: a :class:`baselines.protocol.Policy`.
        seed: the episode's seed.
        record_hz: at most this many recorded samples per simulated second.
        progress: optional callable(steps_done) called every 1000 steps (progress bars).
        reset_options: passed to ``env.reset``.
    """
    policy.check_env(env)
    start = time.perf_counter()
    obs, info = env.reset(seed=seed, options=reset_options)
    policy.reset(obs)
    plant = env.unwrapped.plant  # after the reset: a residual environment may draw a new plant there
    every = max(1, int(round(1.0 / (record_hz * plant.control_dt))))
    nullspace = plant.task.nullspace
    rows: dict[str, list] = {k: [] for k in SERIES}
    u_prev = np.zeros(plant.action_space.shape)

    def record(info, u):
        q, qdot = plant.link_state()
        ke_x, ke_n = nullspace.kinetic_energy_split(q, qdot)
        for key, value in (("t", info["time"]), ("H", info["H"]), ("H_d", info["H_d"]), ("x", info["x"]),
                           ("q", q), ("qdot", qdot), ("u", u), ("motor_power", info["motor_power"]), ("ke_constraint", ke_x),
                           ("ke_nullspace", ke_n)):
            rows[key].append(value)

    record(info, u_prev)
    sq, work, peak, total_reward = 0.0, 0.0, 0.0, 0.0
    steps, reason = 0, None
    while True:
        try:
            action = policy.act(obs)
        except ConstrainedMinimumError as err:  # far from the submanifold: q̄_x(η) does not exist
            reason = f"diverged: controller failed at t={info['time']:.4f} s: {err}"
            break
        obs, reward, terminated, truncated, info = env.step(action)
        steps += 1
        total_reward += float(reward)
        if info["diverged"]:  # the step carries no task terms (NaN)
            reason = info.get("truncation_reason")
            break
        u = plant.data.ctrl.copy()  # the applied (clipped) torques
        # the step's effort over every control tick it spans (several with an action repeat)
        sq += info["torque_sq_integral"]
        work += info["motor_work_pos"]
        peak = max(peak, info["peak_torque"])
        if steps % every == 0 or terminated or truncated:
            record(info, u)
        if progress is not None and steps % 1000 == 0:
            progress(1000)
        if terminated or truncated:
            reason = info.get("truncation_reason")
            break
    if progress is not None:
        progress(steps % 1000)
    arrays = {k: np.asarray(v, dtype=float) for k, v in rows.items()}
    return Trajectory(**arrays, torque_sq_integral=sq, motor_work_pos=work, peak_torque=peak, steps=steps,
                      total_reward=total_reward,
                      episode_seconds=plant.config.episode_seconds, truncation_reason=reason,
                      wall_seconds=time.perf_counter() - start, schedule=plant.task.schedule.as_list())
