"""lc-envs: energy-based limit-cycle control of robot arms, as Gymnasium environments.

Importing the package registers the plants declared in :mod:`lc_envs.plants`:

- ``lc_envs/ElasticArm-v0``: Paper E's 3-link elastic-joint arm (:mod:`lc_envs.elastic_arm`);
- ``lc_envs/FrictionArm-v0``: Paper F's 6-DoF arm with joint friction (:mod:`lc_envs.friction_arm`);
- ``lc_envs/Arm-v0``: Paper F's task on any fixed-base arm from its URDF (:mod:`lc_envs.robot_arm`);
- ``lc_envs/ElasticJointArm-v0``: Paper E's task on the same with series-elastic joints
  (:mod:`lc_envs.elastic_robot_arm`);
- ``<Plant>Residual-v0`` for each: the same plants with a residual action on top of their
  analytic controller and task features in the observation (:mod:`baselines.residual`,
  reached through a string entry point).

A new plant is a :class:`~lc_envs.registration.Plant` passed to
:func:`~lc_envs.registration.register_plant`.
"""

import os
import sys
from importlib import metadata

# Headless machines have no GLFW window for offscreen rendering: default MuJoCo to EGL there.
# This must happen before mujoco is first imported; set MUJOCO_GL yourself to choose.
HAS_DISPLAY = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or sys.platform in ("darwin", "win32")
if not HAS_DISPLAY:
    os.environ.setdefault("MUJOCO_GL", "egl")

from lc_envs.plants import ELASTIC_ARM, FRICTION_ARM, PLANT_IDS, SHIPPED_PLANTS  # noqa: E402
from lc_envs.registration import PLANTS, Plant, plant_id, plant_of, register_plant, residual_id  # noqa: E402

try:
    __version__ = metadata.version("lc-envs")
except metadata.PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

__all__ = ["ELASTIC_ARM", "FRICTION_ARM", "HAS_DISPLAY", "PLANTS", "PLANT_IDS", "Plant", "__version__", "plant_id",
           "plant_of", "register_plant", "residual_id"]

for _plant in SHIPPED_PLANTS:
    register_plant(_plant)
