"""Hand-written residual rules: the non-learned policy of a residual mode, the baseline a learned
residual in the same mode has to beat.

Each rule acts in a residual environment (:class:`~baselines.residual.ResidualEnv`) of its
mode, on the environment's observation only (the measured state and what the base computes
from it with its own model: the observation contract), and has the interface of every policy
(:class:`~baselines.protocol.Policy`).

- ``push-sign-v`` (mode ``push``, and ``push_target`` with the target unshifted): a = sign(v),
  +1 at v = 0. The mode's gate turns the
  force on only while the base's model measures an energy deficit of more than 10 %
  (:data:`~baselines.residual_modes.PUSH_GATE`); there the force along the nullspace
  direction pushes with the motion, which raises the energy at the rate |v| · scale. At rest
  (an arm friction has stopped) v = 0 and the push is +1: it breaks the stiction that a
  pumping torque ∝ v cannot. Nothing is learned; the direction is the only choice.
- ``link_target-integral`` (mode ``link_target``): the link torques a[:n] = 0 and the
  target entry the integral of the base's own energy deficit, ȧ = (H_d − H_base) / (H_d ·
  target_scale · T_i) with T_i = :data:`INTEGRAL_TIME`, clipped to [−1, 1] (no windup
  beyond). The base regulates the energy its model assigns, H_base, towards the shifted
  target H_d (1 + target_scale · a); where a proportional energy loop leaves a steady
  deficit (friction it does not model, a torque loop that lags), the integral raises the
  target until H_base = H_d. What it cannot see is an error of the model itself: H_base is
  the model's energy, the plant's true energy is not measured.
- ``push_target-sign-v-integral`` (modes ``push_target`` and ``push_torque_target``, whose
  torque entries it leaves at 0): both of the above, the push a[0] = sign(v) and the target
  a[-1] the integral of the base's deficit. The gated push is a
  proportional law with a dead band: where the push is what makes up for a loss the base
  leaves (friction it has not learned), it acts only through a deficit, and the motion
  settles with one (the base's model 7 % below H_d under twice the friction, friction-lc
  without its adaptation: tests/test_rules.py). The integral raises the target until the
  base's model measures H_d on the mean, and the gate opens where the motion needs it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import gymnasium as gym
import numpy as np

__all__ = ["INTEGRAL_TIME", "RULES", "EnergyIntegral", "ResidualRule", "SignPush", "SignPushIntegral"]

#: the integral time T_i [s] of ``link_target-integral``: a 10 % deficit moves the target 10 %
#: in one second (the base's energy loop settles in about that time on ElasticArm)
INTEGRAL_TIME = 1.0


class ResidualRule(ABC):
    """A hand-written residual policy for one mode (module docstring)."""

    #: the name records and tables use
    name: ClassVar[str] = ""
    #: the residual modes it acts in
    modes: ClassVar[tuple[str, ...]] = ()

    def __init__(self, env: gym.Env):
        self.check_env(env)
        residual = env.unwrapped
        self._slices = residual.obs_slices
        self._size = residual.action_space.shape[0]
        #: the agent's period [s]: the residual is held for action_repeat control ticks
        self.period = residual.action_repeat * residual.plant.control_dt
        self._mode = residual.mode

    def check_env(self, env: gym.Env) -> None:
        """Raise ValueError unless ``env`` is a residual environment of the rule's mode."""
        from baselines.protocol import check_unwrapped_spaces
        from baselines.residual import ResidualEnv

        residual = env.unwrapped
        if not isinstance(residual, ResidualEnv):
            raise ValueError(f"{self.name} acts in a residual environment (a ResidualEnv), not in {env}")
        check_unwrapped_spaces(env, self.name)
        if residual.mode.name not in self.modes:
            raise ValueError(f"{self.name} acts in mode {' or '.join(map(repr, self.modes))}, the residual environment's "
                             f"is {residual.mode.name!r} (pass mode={self.modes[0]!r})")

    def reset(self, obs: np.ndarray) -> None:  # noqa: B027 (a rule without a state resets nothing)
        """Start an episode (the rules without a state have nothing to reset)."""

    @abstractmethod
    def act(self, obs: np.ndarray) -> np.ndarray:
        """The residual action in [−1, 1] for one agent step."""

    def state_dict(self) -> dict[str, np.ndarray]:
        """A copy of the internal state (none for a rule without one)."""
        return {}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:  # noqa: B027 (nothing to restore)
        """Restore an internal state from :meth:`state_dict`."""


class SignPush(ResidualRule):
    """``push-sign-v``: a = sign(v), +1 at rest (module docstring)."""

    name = "push-sign-v"
    modes = ("push", "push_target")

    def act(self, obs: np.ndarray) -> np.ndarray:
        action = np.zeros(self._size, dtype=np.float32)  # push_target: the target unshifted
        action[0] = -1.0 if obs[self._slices["v"].start] < 0.0 else 1.0
        return action


class EnergyIntegral(ResidualRule):
    """``link_target-integral``: the target shift integrates the base's own energy deficit
    (module docstring)."""

    name = "link_target-integral"
    modes = ("link_target",)

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self._gain = self.period / (self._mode.target_scale * INTEGRAL_TIME)
        self._h_tilde_base = self._slices["H_tilde_base"].start
        self._h_d = self._slices["H_d"].start
        self.shift = 0.0

    def reset(self, obs: np.ndarray) -> None:
        self.shift = 0.0

    def act(self, obs: np.ndarray) -> np.ndarray:
        h_d = float(obs[self._h_d])
        if h_d > 0.0:  # no target, no deficit
            deficit = -float(obs[self._h_tilde_base]) / h_d
            self.shift = min(max(self.shift + self._gain * deficit, -1.0), 1.0)
        action = np.zeros(self._size, dtype=np.float32)
        action[-1] = self.shift
        return action

    def state_dict(self) -> dict[str, np.ndarray]:
        return {"shift": np.array(self.shift)}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        self.shift = float(state["shift"])


class SignPushIntegral(EnergyIntegral):
    """``push_target-sign-v-integral``: the push of ``push-sign-v`` and the target of
    ``link_target-integral`` (module docstring)."""

    name = "push_target-sign-v-integral"
    modes = ("push_target", "push_torque_target")

    def act(self, obs: np.ndarray) -> np.ndarray:
        action = super().act(obs)
        action[0] = -1.0 if obs[self._slices["v"].start] < 0.0 else 1.0
        return action


#: rule name -> class
RULES: dict[str, type[ResidualRule]] = {cls.name: cls for cls in (SignPush, EnergyIntegral, SignPushIntegral)}
