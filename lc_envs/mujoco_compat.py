"""The few MuJoCo calls whose Python signatures changed between releases, in one place.

MuJoCo 4 renamed ``MjData.qM`` to ``MjData.M`` and moved the data argument of
``mj_fullM`` in front of the destination. Everything else in lc-envs calls these helpers.
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["DIVERGENCE_WARNINGS", "divergence_warning", "full_inertia", "site_jacobian"]

_SPARSE_M_ATTR = "M" if hasattr(mujoco.MjData, "M") else "qM"
_FULLM_TAKES_DATA = "d: mujoco._structs.MjData" in (mujoco.mj_fullM.__doc__ or "")


def full_inertia(model: mujoco.MjModel, data: mujoco.MjData, out: np.ndarray | None = None) -> np.ndarray:
    """Dense joint-space inertia matrix (nv x nv) of the current ``data`` (after mj_forward)."""
    if out is None:
        out = np.zeros((model.nv, model.nv))
    if _FULLM_TAKES_DATA:
        mujoco.mj_fullM(model, data, out)
    else:  # MuJoCo < 4: mj_fullM(m, dst, qM)
        mujoco.mj_fullM(model, out, getattr(data, _SPARSE_M_ATTR))
    return out


def site_jacobian(model: mujoco.MjModel, data: mujoco.MjData, site_id: int) -> tuple[np.ndarray, np.ndarray]:
    """Translational and rotational Jacobians (3 x nv each) of a site, in the world frame."""
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, jacr, site_id)
    return jacp, jacr


#: the warnings with which MuJoCo reports that it reset a numerically diverged state (contiguous)
DIVERGENCE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
)


def divergence_warning(data: mujoco.MjData) -> str | None:
    """Name of the first MuJoCo warning that signals a numerically diverged state, or None.

    MuJoCo resets the state when it meets a NaN or huge qacc and only records a warning;
    the environments read it here to end the episode instead of going on silently.
    """
    for w in DIVERGENCE_WARNINGS:
        if data.warning[int(w)].number > 0:
            return w.name
    return None
