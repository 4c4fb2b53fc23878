"""Robot arms from their URDF: the catalogue, the checked description, the generated plant."""

from lc_envs.robots.catalogue import CATALOGUE, CatalogueEntry, collection_root, resolve_robot
from lc_envs.robots.description import ArmDescription, Visual
from lc_envs.robots.mjcf import arm_spec, compile_arm, rotor_joint, spring_tendon

__all__ = ["CATALOGUE", "ArmDescription", "CatalogueEntry", "Visual", "arm_spec", "collection_root", "compile_arm",
           "resolve_robot", "rotor_joint", "spring_tendon"]
