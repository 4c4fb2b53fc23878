"""When a simulation has diverged: the check every step runs, cheap in the common case."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from lc_envs.mujoco_compat import DIVERGENCE_WARNINGS, divergence_warning

__all__ = ["DivergenceCheck", "diverged_info"]


def diverged_info(reason: str, t: float, h_d: float, m: int) -> dict:
    """The keys of every step's ``info`` at time t [s] (the end of the step that diverged:
    MuJoCo's clock may have been reset), NaN where the diverged state gives no value; m
    constraint coordinates."""
    nan = float("nan")
    return {"time": t, "H": nan, "H_d": h_d, "H_tilde": nan, "x": np.full(m, nan), "xdot": np.full(m, nan), "v": nan,
            "motor_power": nan, "torque_sq_integral": nan, "motor_work_pos": nan, "peak_torque": nan,
            "reward_energy": nan, "reward_constraint": nan, "reward_effort": nan, "diverged": True,
            "truncation_reason": reason}


class DivergenceCheck:
    """The reason a step diverged, or None.

    A step has diverged when MuJoCo reset the state (it meets a NaN or a huge position,
    velocity or acceleration by resetting the state, time included, and counting a warning;
    a reset in the first physics step of an episode leaves the clock where it should be, so
    the warning counters are read at every step: reset with the data, any count is a reset),
    when the state is not finite, or when a joint or motor speed exceeds
    ``max_joint_velocity`` [rad/s].
    """

    def __init__(self, data: mujoco.MjData, max_joint_velocity: float):
        self.data = data
        self.max_joint_velocity = max_joint_velocity
        self._vmax2 = max_joint_velocity ** 2
        self._bind_views()

    def _bind_views(self) -> None:
        # views into MuJoCo's state and warning counters: no copies per step
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        first, last = int(DIVERGENCE_WARNINGS[0]), int(DIVERGENCE_WARNINGS[-1])
        self._resets = self.data.warning.number[first:last + 1]
        self._no_resets = bytes(self._resets.nbytes)  # comparing bytes is 5x cheaper than .any() here

    def __getstate__(self) -> dict:
        # a copy checks the copied data: the views are rebound to it
        state = self.__dict__.copy()
        del state["_qpos"], state["_qvel"], state["_resets"], state["_no_resets"]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._bind_views()

    def __call__(self, t_expected: float) -> str | None:
        """Check the state after a step that should have reached ``t_expected`` [s]."""
        d = self.data
        if self._resets.tobytes() != self._no_resets or d.time < t_expected - 1e-9:
            return f"diverged: MuJoCo {divergence_warning(d) or 'reset'} before t={t_expected:.4f} s"
        qvel, qpos = self._qvel, self._qpos
        # ‖q̇‖₂ bounds every |q̇_i|: one dot product decides the common case (NaN fails it too)
        if qvel.dot(qvel) <= self._vmax2 and math.isfinite(qpos.dot(qpos)):
            return None
        if not (np.isfinite(qvel).all() and np.isfinite(qpos).all()):
            return f"diverged: non-finite state at t={t_expected:.4f} s"
        speed = float(np.abs(qvel).max())
        if speed > self.max_joint_velocity:
            return f"diverged: joint speed {speed:.1f} rad/s > max_joint_velocity at t={t_expected:.4f} s"
        return None
