"""lc-envs: energy-based limit-cycle control of robot arms, as Gymnasium environments.

Importing the package registers

- ``lc_envs/ElasticArm-v0``: Paper E's 3-link elastic-joint arm (:mod:`lc_envs.elastic_arm`);
- ``lc_envs/FrictionArm-v0``: Paper F's 6-DoF arm with joint friction (:mod:`lc_envs.friction_arm`).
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
        register(id=_env_id, entry_point=_entry_point, disable_env_checker=False)
