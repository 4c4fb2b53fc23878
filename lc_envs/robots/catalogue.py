"""Robots by name: URDF files of ``example-robot-data``, Pinocchio's robot collection.

The collection is an optional extra (``pip install "lc-envs[robots]"``): it is an installed
package, nothing is downloaded at run time. Each entry names the URDF file in the
collection, the joints that move by default, and a desired configuration q_d clear of the
joint limits (the robot's usual "ready" pose where it has one). Any other URDF path works
without the collection (:func:`resolve_robot`).
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.metadata
import os

__all__ = ["CATALOGUE", "CatalogueEntry", "collection_root", "resolve_robot"]

#: the distribution of the collection and its data folder inside the installed package
COLLECTION = "example-robot-data"
_SHARE = "cmeel.prefix/share/example-robot-data"


@dataclasses.dataclass(frozen=True)
class CatalogueEntry:
    """A robot of the collection.

    Attributes:
        urdf: path of the URDF file inside the collection's ``robots`` folder.
        joints: the joints that move by default, base to tip.
        q_d: the desired configuration of those joints [rad].
        description: one line for tables.
    """

    urdf: str
    joints: tuple[str, ...]
    q_d: tuple[float, ...]
    description: str


CATALOGUE: dict[str, CatalogueEntry] = {
    "panda": CatalogueEntry(
        "panda_description/urdf/panda.urdf",
        tuple(f"panda_joint{i}" for i in range(1, 8)),
        (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785),
        "Franka Emika Panda, 7 joints (fingers locked)",
    ),
    "ur5": CatalogueEntry(
        "ur_description/urdf/ur5_robot.urdf",
        ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"),
        (0.0, -1.571, 1.571, -1.571, -1.571, 0.0),
        "Universal Robots UR5, 6 joints",
    ),
    "talos_left_arm": CatalogueEntry(
        "talos_data/robots/talos_left_arm.urdf",
        tuple(f"arm_left_{i}_joint" for i in range(2, 8)),
        (0.4, 0.2, -1.0, 0.0, 0.0, 0.0),
        "PAL TALOS humanoid, left arm, 6 joints (gripper locked)",
    ),
    "so101": CatalogueEntry(
        "so_arm_description/urdf/so101.urdf",
        ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll"),
        (0.0, -0.5, 0.5, 0.5, 0.0),
        "SO-101 low-cost arm, 5 joints (gripper locked)",
    ),
}


@functools.cache
def collection_root() -> str | None:
    """The installed collection's data folder (holding ``robots/``), or None without it."""
    try:
        root = importlib.metadata.distribution(COLLECTION).locate_file(_SHARE)
    except importlib.metadata.PackageNotFoundError:
        return None
    return str(root) if os.path.isdir(str(root)) else None


def resolve_robot(robot: str) -> tuple[str, CatalogueEntry | None]:
    """(URDF path, catalogue entry or None) of a catalogue name or a URDF path.

    Raises:
        ValueError: for a name that is neither, or a catalogue name without the collection.
    """
    if not isinstance(robot, str) or not robot:
        raise ValueError(f"robot must be a catalogue name ({', '.join(CATALOGUE)}) or a URDF path, got {robot!r}")
    if robot in CATALOGUE:
        root = collection_root()
        if root is None:
            raise ValueError(f"robot {robot!r} comes from the {COLLECTION} package, which is not installed: "
                             f'pip install "lc-envs[robots]" (or pass a URDF path)')
        return os.path.join(root, "robots", CATALOGUE[robot].urdf), CATALOGUE[robot]
    if os.path.isfile(robot):
        return os.path.abspath(robot), None
    raise ValueError(f"robot must be a catalogue name ({', '.join(CATALOGUE)}) or the path of a URDF file, "
                     f"got {robot!r}")
