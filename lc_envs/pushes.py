"""External pushes: a schedule of joint-space or Cartesian impulses applied to the links.

Each push is a dict (JSON-friendly, so it passes through ``--env-kwargs``):

- ``{"time": 5.0, "joint_impulse": [0.5, 0, 0, 0, 0, 0]}``: a generalized impulse p on
  the link joints [N m s];
- ``{"time": 5.0, "site": "palm", "impulse": [0, 2.0, 0]}``: a linear impulse [N s] in the
  world frame at an MJCF site (``"body": name`` pushes at a body's origin instead).

An impulse is instantaneous: at the first physics step at or after ``time`` the velocity
jumps by Δq̇ = M(q)⁻¹ p (p = Jᵀ f for a Cartesian impulse f), the exact response of a rigid
multibody to an impact. Only the links are pushed; the rotors of an elastic arm are
decoupled from them in the inertia matrix, so their velocity does not jump.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from lc_envs.validation import as_scalar, as_vector, check_keys

__all__ = ["Push", "PushSchedule"]


@dataclass(frozen=True, slots=True)
class Push:
    time: float
    generalized: np.ndarray | None = None  # joint impulse on the link dofs
    point: tuple[int, int] | None = None  # (mjtObj, id) of a site or body
    impulse: np.ndarray | None = None  # Cartesian impulse in the world frame


class PushSchedule:
    """Validated, time-ordered pushes for one MuJoCo model.

    Args:
        spec: sequence of push dicts (see the module docstring), or None.
        model: the plant model (names of sites and bodies are checked against it).
        link_dofs: indices of the link joints in qvel.
    """

    def __init__(self, spec: Sequence[Mapping[str, Any]] | None, model: mujoco.MjModel, link_dofs: np.ndarray):
        self.link_dofs = np.asarray(link_dofs)
        pushes = [self._parse(p, i, model) for i, p in enumerate(spec or ())]
        self.pushes = sorted(pushes, key=lambda p: p.time)
        self._next = 0
        self._force = np.zeros(model.nv)
        self._dqvel = np.zeros(model.nv)
        self._jacp = np.zeros((3, model.nv))

    def _parse(self, push: Mapping[str, Any], i: int, model: mujoco.MjModel) -> Push:
        name = f"pushes[{i}]"
        if not isinstance(push, Mapping):
            raise ValueError(f"{name} must be a dict with 'time' and 'joint_impulse' or 'site'/'body' + 'impulse'")
        check_keys(push, ("time", "joint_impulse", "site", "body", "impulse"), f"keys in {name}")
        if "time" not in push:
            raise ValueError(f"{name} needs a 'time' [s]")
        time = as_scalar(push["time"], f"{name}['time']", low=0.0)
        if "joint_impulse" in push:
            if any(k in push for k in ("site", "body", "impulse")):
                raise ValueError(f"{name}: give either 'joint_impulse' or 'site'/'body' with 'impulse', not both")
            return Push(time, generalized=as_vector(push["joint_impulse"], len(self.link_dofs), f"{name}['joint_impulse']"))
        if ("site" in push) == ("body" in push) or "impulse" not in push:
            raise ValueError(f"{name} needs 'joint_impulse', or exactly one of 'site'/'body' and an 'impulse'")
        kind, key = (mujoco.mjtObj.mjOBJ_SITE, "site") if "site" in push else (mujoco.mjtObj.mjOBJ_BODY, "body")
        idx = mujoco.mj_name2id(model, kind, str(push[key]))
        if idx < 0:
            raise ValueError(f"{name}: unknown {key} {push[key]!r}")
        return Push(time, point=(kind, idx), impulse=as_vector(push["impulse"], 3, f"{name}['impulse']"))

    def reset(self) -> None:
        self._next = 0

    def due_before(self, t: float) -> bool:
        """True if a push not yet applied falls before time t [s]."""
        return self._next < len(self.pushes) and self.pushes[self._next].time < t

    def apply_due(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        """Apply every push whose time has come; True if any was applied."""
        applied = False
        while self._next < len(self.pushes) and self.pushes[self._next].time <= data.time + 1e-12:
            self._apply(self.pushes[self._next], model, data)
            self._next += 1
            applied = True
        return applied

    def _apply(self, push: Push, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        mujoco.mj_forward(model, data)  # the inertia factorization of the current state
        self._force[:] = 0.0
        if push.generalized is not None:
            self._force[self.link_dofs] = push.generalized
        else:
            kind, idx = push.point
            if kind == mujoco.mjtObj.mjOBJ_SITE:
                point, body = data.site_xpos[idx], model.site_bodyid[idx]
            else:
                point, body = data.xpos[idx], idx
            mujoco.mj_jac(model, data, self._jacp, None, point, body)
            self._force[self.link_dofs] = (self._jacp.T @ push.impulse)[self.link_dofs]
        mujoco.mj_solveM(model, data, self._dqvel.reshape(1, -1), self._force.reshape(1, -1))
        data.qvel[:] += self._dqvel
