"""Residual modes: how the agent's action a ∈ [−1, 1]ᵏ corrects the base controller.

A mode is a :class:`ResidualMode`: it declares the size of its action, the features it adds to
the observation (none for the shipped ones) and how an action becomes a torque, and whether
that torque is added to the motor torques or to the link torque the base's law asks for
(``AnalyticController.act(obs, link_torque=...)``). :class:`~baselines.residual.ResidualEnv`
is generic over them; a new mode is a subclass, passed as ``mode=`` (an instance) or
registered by name with :func:`register_mode`.

The shipped modes, for the ways a base can fall short:

- ``"torque"``: u = u_base + scale · a, one entry per motor;
- ``"nullspace"``: u = u_base + scale · a Nᵀ, one entry: a generalized force along the
  dynamically consistent nullspace direction; in the transformed dynamics
  J_N⁻ᵀ Nᵀ = [0; 1] (J^{+M}ᵀ Nᵀ = 0), so it moves the arm along the submanifold only and
  cannot fight the constraint controller (nor remove a constraint offset);
- ``"link"``: scale · a (one entry per link joint) is added to the link torque the base's
  law asks for: the desired link torque τ_d of an elastic-joint design, which its torque
  loop then realizes, the motor torque of a rigid one. On an elastic arm a torque added at
  the motors is partly rejected by the base's torque loop, which sees it as a disturbance;
  added to τ_d it passes through;
- ``"link_target"``: ``"link"`` plus one entry that moves the energy the base regulates,
  H_d → H_d (1 + target_scale · a[-1]). A base with a wrong model regulates its model's
  energy, not the plant's; no torque removes that offset without fighting the base's
  energy loop, while a shifted target removes it through that loop;
- ``"push"``: one entry, a generalized force along the nullspace direction as in
  ``"nullspace"``, scale · g a Nᵀ, gated by the energy deficit the base's model measures:
  g = 0 while H_base ≥ 0.9 H_d, 1 at H_base ≤ 0.7 H_d, linear in between
  (:data:`PUSH_GATE`), with H_base the energy the base's own model assigns to the measured
  state. The force is there to restart and recover an arm that friction has slowed or
  stopped (a base whose energy loop works through the motion, its pumping torque ∝ v,
  exerts nothing on an arm at rest); on the cycle it is gated off, and the base acts alone;
- ``"push_target"``: ``"push"`` plus the target entry of ``"link_target"``: a restart where
  friction stops the arm and a shift of the energy the base regulates where its model's
  energy is not the plant's (a payload it does not know), which no push removes;
- ``"push_torque_target"``: ``"push_target"`` with ``"torque"``'s motor torques between its
  two entries, a = [push, torque (one per motor), target]: what a push and a target cannot
  give, a torque off the submanifold's direction (a payload's gravity, which the base's
  constraint loop meets as a disturbance), on a rigid-joint arm.

Every mode sees what the residual environment's observation holds (the measured state, H_d)
and what the base computes from it: never the plant's ``info`` (the observation contract of
:mod:`baselines.residual`).
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from baselines.energy_gate import PUSH_GATE, deficit_gate
from lc_envs.validation import as_scalar

if TYPE_CHECKING:
    from baselines.residual import ResidualEnv

__all__ = ["MODES", "PUSH_GATE", "Link", "LinkTarget", "Nullspace", "Push", "PushTarget", "PushTorqueTarget",
           "ResidualMode", "Torque", "make_mode", "register_mode"]



def shifted_target(obs: np.ndarray, h_d_index: int, shift: float) -> np.ndarray:
    """A copy of the observation with H_d → H_d (1 + shift): the target the base then regulates."""
    obs = obs.copy()
    obs[h_d_index] *= 1.0 + shift
    return obs


class ResidualMode(ABC):
    """One way of turning the agent's action into a correction of the base (module docstring).

    A mode is bound to its environment once (:meth:`bind`), then asked at every control tick
    for the torque of the held action at the measured observation.
    """

    #: registry name
    name: ClassVar[str] = ""
    #: where the torque goes: ``"motor"`` (added to the motor torques after the base) or
    #: ``"link"`` (added to the base's link torque, through its law)
    acts_on: ClassVar[str] = "motor"
    #: True if the mode needs a base controller (no learning from scratch)
    needs_base: ClassVar[bool] = False

    def bind(self, env: ResidualEnv, scale: float) -> None:
        """Attach the mode to its residual environment, with the residual scale [N m]."""
        self.env = env
        self.scale = scale
        plant = env.plant
        self._n = plant.action_space.shape[0]
        self._q_slice = plant.obs_slices["q"]
        self._h_d_index = plant.obs_slices["H_d"].start

    @abstractmethod
    def action_size(self) -> int:
        """Entries of the agent's action."""

    @abstractmethod
    def torque(self, action: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """The residual torque [N m] (one per motor or link joint) of the clipped action at the
        measured observation ``obs`` of the plant."""

    def base_observation(self, action: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """The observation the base acts on (``obs`` itself, unless the mode changes it)."""
        return obs

    def feature_sizes(self) -> list[tuple[str, int]]:
        """Names and sizes of the features the mode appends to the observation."""
        return []

    def features(self, obs: np.ndarray) -> list[np.ndarray]:
        """The mode's features at the measured observation (in :meth:`feature_sizes` order)."""
        return []


class Torque(ResidualMode):
    """``"torque"``: u = u_base + scale · a."""

    name = "torque"

    def action_size(self) -> int:
        return self._n

    def torque(self, action: np.ndarray, obs: np.ndarray) -> np.ndarray:
        return self.scale * action[:self._n]


class Nullspace(ResidualMode):
    """``"nullspace"``: u = u_base + scale · a Nᵀ, along the submanifold only."""

    name = "nullspace"

    def action_size(self) -> int:
        return 1

    def gate(self, obs: np.ndarray) -> float:
        """The factor on the action (1: always on)."""
        return 1.0

    def torque(self, action: np.ndarray, obs: np.ndarray) -> np.ndarray:
        push = float(action[-1]) * self.gate(obs)
        # the direction of the plant's description (its model, not the plant's exact one)
        n_row = self.env.plant.nominal.task.nullspace.projector(obs[self._q_slice])
        return (self.scale * push) * n_row


class Push(Nullspace):
    """``"push"``: the nullspace force, gated by the energy deficit the base's model measures."""

    name = "push"
    needs_base = True

    def gate(self, obs: np.ndarray) -> float:
        """g (module docstring) at the energy the base's model assigns to ``obs``; 0 for
        H_d ≤ 0 (no cycle to restart)."""
        h_d = float(obs[self._h_d_index])
        return deficit_gate(self.env.base.energy_estimate(obs), h_d) if h_d > 0.0 else 0.0


class Link(ResidualMode):
    """``"link"``: scale · a added to the base's link torque."""

    name = "link"
    acts_on = "link"
    needs_base = True

    def action_size(self) -> int:
        return self._n

    def torque(self, action: np.ndarray, obs: np.ndarray) -> np.ndarray:
        return self.scale * action[:self._n]


class LinkTarget(Link):
    """``"link_target"``: ``"link"`` plus a relative shift of the base's energy target.

    Args:
        target_scale: the shift of H_d at |a[-1]| = 1, relative (in (0, 1]).
    """

    name = "link_target"

    def __init__(self, target_scale: float = 0.3):
        self.target_scale = as_scalar(target_scale, "target_scale", low=0.0, high=1.0, low_inclusive=False)

    def action_size(self) -> int:
        return self._n + 1

    def base_observation(self, action: np.ndarray, obs: np.ndarray) -> np.ndarray:
        return shifted_target(obs, self._h_d_index, self.target_scale * float(action[-1]))


class PushTarget(Push):
    """``"push_target"``: the gated push (a[0]) and a relative shift of the base's energy
    target (a[1]), as ``"link_target"``'s.

    Args:
        target_scale: the shift of H_d at |a[1]| = 1, relative (in (0, 1]).
    """

    name = "push_target"

    def __init__(self, target_scale: float = 0.3):
        self.target_scale = as_scalar(target_scale, "target_scale", low=0.0, high=1.0, low_inclusive=False)

    def action_size(self) -> int:
        return 2

    def torque(self, action: np.ndarray, obs: np.ndarray) -> np.ndarray:
        return super().torque(action[:1], obs)

    def base_observation(self, action: np.ndarray, obs: np.ndarray) -> np.ndarray:
        return shifted_target(obs, self._h_d_index, self.target_scale * float(action[-1]))


class PushTorqueTarget(PushTarget):
    """``"push_torque_target"``: the gated push (a[0]), a motor torque scale · a[1:n+1] and the
    target shift (a[-1])."""

    name = "push_torque_target"

    def action_size(self) -> int:
        return self._n + 2

    def torque(self, action: np.ndarray, obs: np.ndarray) -> np.ndarray:
        return super().torque(action, obs) + self.scale * action[1:self._n + 1]


#: mode name -> class
MODES: dict[str, type[ResidualMode]] = {}


def register_mode(cls: type[ResidualMode]) -> type[ResidualMode]:
    """Make a mode class available by its name (usable as a decorator)."""
    if not (isinstance(cls, type) and issubclass(cls, ResidualMode)) or not cls.name:
        raise TypeError(f"register_mode takes a named ResidualMode subclass, got {cls!r}")
    MODES[cls.name] = cls
    return cls


for _mode in (Torque, Nullspace, Link, LinkTarget, Push, PushTarget, PushTorqueTarget):
    register_mode(_mode)


def make_mode(mode: str | ResidualMode, **kwargs: Any) -> ResidualMode:
    """A mode from its name (with its keyword options), or a copy of a mode instance.

    Raises:
        ValueError: for an unknown name, or options given with an instance.
    """
    if isinstance(mode, ResidualMode):
        if kwargs:
            raise ValueError("mode_kwargs apply only when mode is a name")
        return copy.deepcopy(mode)  # each environment binds a mode of its own
    if not isinstance(mode, str) or mode not in MODES:
        raise ValueError(f"mode must be one of {tuple(MODES)} or a ResidualMode, got {mode!r}")
    try:
        return MODES[mode](**kwargs)
    except TypeError as err:
        raise ValueError(f"mode_kwargs for mode {mode!r}: {err}") from None
