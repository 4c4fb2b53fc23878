"""Edits of a compiled plant that its description does not state: a tool payload and centres of
mass off where the description puts them.

These are plant options (:attr:`lc_envs.base_env.LimitCycleEnv.plant_options`): they change the
simulated robot, and a controller built from the description does not know them. Unlike a
common scale of a link's density (what ``model_mass_scale`` and the model adaptation's class
cover), each changes a link's mass, centre of mass and rotational inertia out of proportion:

- :func:`add_payload`: a point mass rigidly fixed to a link at an offset from its centre of
  mass: the link's mass grows by m_p, its centre of mass moves by m_p/(m + m_p) of the offset,
  and its inertia about the new centre of mass grows by the parallel-axis terms of both parts;
- :func:`shift_com`: a link's centre of mass displaced, its mass and its inertia about the
  centre of mass kept (the inertia about the joint changes by the parallel-axis term).

Both write MuJoCo's body_mass, body_ipos, body_iquat and body_inertia (principal axes found
anew, since the combined inertia is no longer diagonal in the old ones), which the plant's
own Pinocchio model then copies (:class:`lc_envs.dynamics.RigidBodyModel`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import mujoco
import numpy as np

from lc_envs.validation import as_scalar, as_vector, numeric_array

__all__ = ["Payload", "add_payload", "as_com_offset", "as_payload", "shift_com"]


@dataclasses.dataclass(frozen=True)
class Payload:
    """A point mass at ``offset`` [m] from the last link's centre of mass, in the link's body
    frame: ``mass`` [kg], or ``mass_ratio`` times the last link's mass (a payload that scales
    with the robot, for conditions that apply to any robot). Validated by
    :func:`as_payload`."""

    offset: np.ndarray
    mass: float | None = None
    mass_ratio: float | None = None

    def mass_on(self, link_mass: float) -> float:
        """The payload's mass [kg] on a last link of ``link_mass`` [kg]."""
        return self.mass if self.mass is not None else self.mass_ratio * link_mass


def as_payload(value: Any, name: str = "payload") -> Payload | None:
    """``{"mass": kg >= 0 | "mass_ratio": >= 0, "offset": [x, y, z] m}`` as a :class:`Payload`
    (None stays None; a massless payload changes nothing), or ValueError naming the fault."""
    if value is None or isinstance(value, Payload):
        return value
    if (not isinstance(value, dict) or set(value) - {"mass", "mass_ratio", "offset"}
            or len({"mass", "mass_ratio"} & set(value)) != 1):
        raise ValueError(f"{name} must be a dict {{'mass': kg >= 0 or 'mass_ratio': >= 0 (of the last link's mass), "
                         f"'offset': [x, y, z] m}} (offset from the last link's centre of mass in its body frame, "
                         f"default 0), got {value!r}")
    key = "mass" if "mass" in value else "mass_ratio"
    amount = as_scalar(value[key], f"{name}[{key!r}]" + (" [kg]" if key == "mass" else ""), low=0.0)
    offset = as_vector(value.get("offset", [0.0, 0.0, 0.0]), 3, f"{name}['offset'] [m]", low=-2.0, high=2.0)
    return Payload(offset, **{key: amount})


def as_com_offset(value: Any, n: int, name: str = "com_offset") -> np.ndarray | None:
    """Centre-of-mass displacements [m] as an n × 3 array, one row per link joint in the link's
    body frame; a single [x, y, z] displaces the last link's alone (None stays None). Raises
    ValueError naming the fault."""
    if value is None:
        return None
    arr = numeric_array(value, name, "an n x 3 array of displacements [m]")
    if arr.shape == (3,):
        arr = np.vstack([np.zeros((n - 1, 3)), arr])
    if arr.shape != (n, 3) or not np.all(np.isfinite(arr)) or np.any(np.abs(arr) > 1.0):
        raise ValueError(f"{name} must be [x, y, z] (the last link's) or {n} rows of 3 (one per link joint), finite "
                         f"displacements [m] within ±1 m in the link's body frame, got {np.asarray(value).tolist()}")
    return arr


def _body_inertia(model: mujoco.MjModel, body: int) -> np.ndarray:
    """The body's inertia about its centre of mass in the body frame (3 x 3) [kg m^2]."""
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.body_iquat[body])
    rot = rot.reshape(3, 3)
    return rot @ np.diag(model.body_inertia[body]) @ rot.T


def _set_body_inertia(model: mujoco.MjModel, body: int, inertia: np.ndarray) -> None:
    """Write a 3 x 3 inertia about the centre of mass (body frame) as principal values and axes."""
    values, axes = np.linalg.eigh(0.5 * (inertia + inertia.T))
    if np.linalg.det(axes) < 0.0:  # a rotation, not a reflection
        axes[:, 0] = -axes[:, 0]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, axes.reshape(-1))
    model.body_iquat[body] = quat
    model.body_inertia[body] = values


def _steiner(mass: float, r: np.ndarray) -> np.ndarray:
    """The parallel-axis term of a mass at r from the reference point [kg m^2]."""
    return mass * (float(r.dot(r)) * np.eye(3) - np.outer(r, r))


def add_payload(model: mujoco.MjModel, body: int, payload: Payload) -> None:
    """Fix the point mass of ``payload`` to ``body`` (module docstring)."""
    m, c = float(model.body_mass[body]), np.array(model.body_ipos[body])
    p = c + payload.offset
    m_p = payload.mass_on(m)
    total = m + m_p
    com = (m * c + m_p * p) / total
    inertia = _body_inertia(model, body) + _steiner(m, c - com) + _steiner(m_p, p - com)
    model.body_mass[body] = total
    model.body_ipos[body] = com
    _set_body_inertia(model, body, inertia)


def shift_com(model: mujoco.MjModel, body: int, offset: np.ndarray) -> None:
    """Move ``body``'s centre of mass by ``offset`` [m] (body frame), mass and central inertia kept."""
    model.body_ipos[body] = model.body_ipos[body] + offset
