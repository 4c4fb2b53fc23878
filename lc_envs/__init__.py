"""lc-envs: energy-based limit-cycle control of robot arms, as Gymnasium environments.

Importing the package registers

- ``lc_envs/ElasticArm-v0``: Paper E's 3-link elastic-joint arm (:mod:`lc_envs.elastic_arm`);
- ``lc_envs/FrictionArm-v0``: Paper F's 6-DoF arm with joint friction (:mod:`lc_envs.friction_arm`);
- ``lc_envs/ElasticArmResidual-v0``, ``lc_envs/FrictionArmResidual-v0``: the same plants with
  a residual action on top of their analytic controller and task features in the
  observation (:mod:`lc_envs.wrappers`).
"""

import os
import sys

# Headless machines have no GLFW window for offscreen rendering: default MuJoCo to EGL there.
# This must happen before mujoco is first imported; set MUJOCO_GL yourself to choose.
HAS_DISPLAY = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or sys.platform in ("darwin", "win32")
if not HAS_DISPLAY:
    os.environ.setdefault("MUJOCO_GL", "egl")

from gymnasium.envs.registration import register, registry  # noqa: E402

__version__ = "0.1.0"

__all__ = ["HAS_DISPLAY", "__version__"]

_ENVS = {
    "lc_envs/ElasticArm-v0": "lc_envs.elastic_arm:ElasticArmEnv",
    "lc_envs/FrictionArm-v0": "lc_envs.friction_arm:FrictionArmEnv",
}

for _env_id, _entry_point in _ENVS.items():
    if _env_id not in registry:
        # the environments end their episodes themselves (keyword episode_seconds)
        register(id=_env_id, entry_point=_entry_point)

# residual-RL versions: each plant with its analytic base controller (lc_envs.wrappers)
for _plant_id in list(_ENVS):
    _residual_id = _plant_id.replace("-v0", "Residual-v0")
    if _residual_id not in registry:
        register(id=_residual_id, entry_point="lc_envs.wrappers:make_residual_env", kwargs={"plant_id": _plant_id})
