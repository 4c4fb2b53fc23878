"""A robot arm from its URDF: the Pinocchio model of the joints that move, checked.

:class:`ArmDescription` reads the URDF once with Pinocchio, locks every joint that does not
take part (``pin.buildReducedModel``: the locked links' inertias are merged into the link
that carries them) and checks that what is left is an arm the controllers apply to: a fixed
base, a serial chain of revolute joints, links with mass and inertia. The MuJoCo plant is
generated from this reduced model (:mod:`lc_envs.robots.mjcf`), so that the plant and the
controllers' nominal model have the same kinematics and inertias to the last digit.

The visual and collision elements of the links are read from the URDF's XML (Pinocchio's
geometry loader would need its collision library and loads meshes MuJoCo cannot show); the
plant draws the collision shapes of a link whose visual meshes it cannot read (Collada).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping, Sequence
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin

from lc_envs.robots.catalogue import collection_root, resolve_robot

__all__ = ["ArmDescription", "Visual"]

#: smallest mass [kg] and principal inertia [kg m^2] of a moving link (MuJoCo's mjMINVAL is 1e-15)
MIN_MASS = 1e-9
MIN_INERTIA = 1e-12
_UNSUPPORTED = {
    "JointModelFreeFlyer": "a floating base", "JointModelPlanar": "a planar (floating) base",
    "JointModelSpherical": "a spherical joint", "JointModelSphericalZYX": "a spherical joint",
}


@dataclasses.dataclass(frozen=True)
class Visual:
    """One visual element of a link, placed in the frame of the joint that moves it.

    Attributes:
        joint: index of that joint in the reduced model (0: the fixed base).
        placement: pose of the element in the joint's frame.
        kind: ``"mesh"``, ``"box"``, ``"cylinder"`` or ``"sphere"``.
        size: the mesh's scale, or the URDF size (box edges, cylinder radius and length,
            sphere radius) [m].
        path: the mesh file, resolved (None where it does not resolve).
        rgba: the URDF material colour, or None.
    """

    joint: int
    placement: pin.SE3
    kind: str
    size: tuple[float, ...]
    path: str | None = None
    rgba: tuple[float, ...] | None = None


class ArmDescription:
    """The moving part of a robot description.

    Args:
        robot: a catalogue name (:mod:`lc_envs.robots.catalogue`) or a URDF path.
        joints: the joints that move, base to tip (None: the catalogue entry's, or every
            revolute joint of the URDF; prismatic and continuous joints are then locked).
        locked: angle [rad] (or position [m]) of locked joints, by name; a locked joint not
            named here sits at the middle of its limits (0 without limits).

    Attributes:
        urdf_path: the URDF file.
        model: the reduced Pinocchio model: one revolute joint per moving joint.
        joint_names: the moving joints, base to tip.
        link_names: the link each moving joint moves.
        lower, upper: their position limits [rad] (±inf without, or with an empty range).
        effort: their URDF torque limits [N m] (inf where the URDF gives none).
        damping, friction: their URDF ``<dynamics>`` values [N m s/rad], [N m].
        visuals: the links' visual elements.
        collisions: the links' collision elements (as :class:`Visual`).
        entry: the catalogue entry, or None for a URDF path.

    Raises:
        ValueError: for a URDF that does not parse, a floating base, a joint name that does
            not exist, moving joints that are not a serial chain, a prismatic or continuous
            moving joint, or a moving link without mass or inertia; the message names it.
    """

    def __init__(self, robot: str, joints: Sequence[str] | None = None, locked: Mapping[str, float] | None = None):
        self.urdf_path, self.entry = resolve_robot(robot)
        self.robot = robot
        try:
            full = pin.buildModelFromUrdf(self.urdf_path)
        except (RuntimeError, ValueError) as exc:
            raise ValueError(f"robot: {self.urdf_path} is not a URDF tree of links and joints that Pinocchio "
                             f"reads (a closed chain, a link with two parents, a syntax error?): {exc}") from None
        names = list(full.names)[1:]
        for j in range(1, full.njoints):
            kind = full.joints[j].shortname()
            if kind in _UNSUPPORTED:
                raise ValueError(f"robot: joint {full.names[j]!r} of {self.urdf_path} is {_UNSUPPORTED[kind]}: "
                                 "only fixed-base arms are supported")
        if joints is None:
            revolute = tuple(n for n in names if _is_revolute(full.joints[full.getJointId(n)].shortname()))
            joints = self.entry.joints if self.entry is not None else revolute
        joints = self._checked_joints(full, joints, names)
        self._check_mimic(joints)
        locked = self._checked_locked(full, locked, joints)
        q_ref = pin.neutral(full)
        lock_ids = []
        for j in range(1, full.njoints):
            name = full.names[j]
            if name in joints:
                continue
            lock_ids.append(j)
            joint = full.joints[j]
            value = locked.get(name, _middle(full, joint))
            q_ref[joint.idx_q:joint.idx_q + joint.nq] = _configuration(joint, value)
        self.model = pin.buildReducedModel(full, lock_ids, q_ref) if lock_ids else full.copy()
        self.joint_names = tuple(self.model.names[1:])
        if self.joint_names != tuple(joints):
            raise ValueError(f"joints must be listed base to tip along the chain: {list(self.joint_names)}, "
                             f"got {list(joints)}")
        self._check_chain()
        self.link_names = tuple(self._link_of(j) for j in range(1, self.model.njoints))
        self._check_inertias()
        n = self.model.nq
        lower, upper = self.model.lowerPositionLimit[:n], self.model.upperPositionLimit[:n]
        # a revolute joint whose <limit> leaves out lower and upper gets [0, 0] from the URDF
        # parser: an empty range means no limits, not a joint that cannot move
        empty = (lower == 0.0) & (upper == 0.0)
        if np.any((lower >= upper) & ~empty):
            i = int(np.flatnonzero((lower >= upper) & ~empty)[0])
            raise ValueError(f"robot: joint {self.joint_names[i]!r} of {self.urdf_path} has the limits lower = "
                             f"{lower[i]:g}, upper = {upper[i]:g} rad: lower must be below upper (a joint that "
                             f"cannot move is locked, not limited)")
        open_range = empty | (lower < -1e10) | (upper > 1e10)
        self.lower = np.where(open_range, -np.inf, lower)
        self.upper = np.where(open_range, np.inf, upper)
        self.effort = np.where(self.model.effortLimit > 0.0, self.model.effortLimit, np.inf)[:n].copy()
        self.damping = np.array(self.model.damping)[:n].copy()
        self.friction = np.array(self.model.friction)[:n].copy()
        urdf = ElementTree.parse(self.urdf_path).getroot()
        self.visuals = tuple(self._read_shapes(urdf, "visual"))
        self.collisions = tuple(self._read_shapes(urdf, "collision"))

    # --- checks ---------------------------------------------------------------------------

    @staticmethod
    def _checked_joints(full: pin.Model, joints: Sequence[str], names: list[str]) -> tuple[str, ...]:
        if isinstance(joints, str) or not all(isinstance(j, str) for j in joints):
            raise ValueError(f"joints must be a list of joint names, got {joints!r}")
        joints = tuple(joints)
        for name in joints:
            if name not in names:
                raise ValueError(f"joints: no joint {name!r} in the URDF; its joints: {', '.join(names)}")
            kind = full.joints[full.getJointId(name)].shortname()
            if kind.startswith("JointModelRUB"):
                raise ValueError(f"joints: {name!r} is a continuous joint, which is unsupported as a moving "
                                 "joint (lock it, or give it limits: a revolute joint)")
            if not _is_revolute(kind):
                raise ValueError(f"joints: {name!r} is a {kind.removeprefix('JointModel')} joint; only revolute "
                                 "joints can move (lock it)")
        if len(set(joints)) != len(joints):
            raise ValueError(f"joints must not repeat a name, got {list(joints)}")
        if len(joints) < 2:
            raise ValueError(f"joints: a limit cycle on a submanifold needs at least 2 moving joints, got {list(joints)}")
        return joints

    @staticmethod
    def _checked_locked(full: pin.Model, locked: Mapping[str, float] | None, joints: tuple[str, ...]) -> dict:
        if locked is None:
            return {}
        if not isinstance(locked, Mapping):
            raise ValueError(f"locked must map joint names to angles [rad], got {locked!r}")
        names = list(full.names)[1:]
        out = {}
        for name, value in locked.items():
            if name not in names:
                raise ValueError(f"locked: no joint {name!r} in the URDF; its joints: {', '.join(names)}")
            if name in joints:
                raise ValueError(f"locked: {name!r} is among the moving joints")
            if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
                raise ValueError(f"locked[{name!r}] must be a finite number, got {value!r}")
            joint = full.joints[full.getJointId(name)]
            lo, hi = full.lowerPositionLimit[joint.idx_q], full.upperPositionLimit[joint.idx_q]
            if joint.nq == 1 and lo < hi and -1e10 < lo and hi < 1e10 and not lo <= value <= hi:
                raise ValueError(f"locked[{name!r}] = {value:g} is outside the joint's limits [{lo:g}, {hi:g}] "
                                 f"(rad or m)")
            out[name] = float(value)
        return out

    def _check_mimic(self, joints: tuple[str, ...]) -> None:
        """A ``<mimic>`` joint follows another joint; it has no motor of its own to move it."""
        for element in ElementTree.parse(self.urdf_path).getroot().iter("joint"):
            mimic = element.find("mimic")
            if mimic is not None and element.get("name") in joints:
                raise ValueError(f"joints: {element.get('name')!r} mimics {mimic.get('joint')!r} in {self.urdf_path} "
                                 "(it moves with that joint, it has no motor of its own): lock it")

    def _check_chain(self) -> None:
        parents = self.model.parents
        for j in range(2, self.model.njoints):
            if parents[j] != j - 1:
                raise ValueError(f"joints: {self.model.names[j]!r} does not move with {self.model.names[j - 1]!r}: "
                                 "the moving joints must form one serial chain from the base")

    def _link_of(self, joint: int) -> str:
        for frame in self.model.frames:
            if frame.type == pin.FrameType.BODY and frame.parentJoint == joint and frame.placement.isIdentity():
                return frame.name
        return self.model.names[joint]

    def _check_inertias(self) -> None:
        for j in range(1, self.model.njoints):
            inertia = self.model.inertias[j]
            link = self.link_names[j - 1]
            if inertia.mass < MIN_MASS:
                raise ValueError(f"robot: link {link!r} (moved by joint {self.model.names[j]!r}) has no mass in the "
                                 f"URDF ({inertia.mass:g} kg with the locked links it carries)")
            if np.linalg.eigvalsh(inertia.inertia).min() < MIN_INERTIA:
                raise ValueError(f"robot: link {link!r} (moved by joint {self.model.names[j]!r}) has a singular "
                                 f"rotational inertia {np.linalg.eigvalsh(inertia.inertia).tolist()} kg m^2, which "
                                 "MuJoCo cannot simulate")

    # --- geometry -------------------------------------------------------------------------

    def axis(self, joint: int) -> np.ndarray:
        """The rotation axis of a moving joint in its own frame (unit)."""
        jm = self.model.joints[joint]
        jd = jm.createData()
        jm.calc(jd, np.zeros(self.model.nq))
        return np.array(jd.S).reshape(6)[3:]

    def _read_shapes(self, root: ElementTree.Element, element: str):
        """The links' ``<visual>`` or ``<collision>`` elements of the URDF's XML ``root``, as :class:`Visual`."""
        colours = {m.get("name"): _rgba(m) for m in root.iter("material") if m.get("name")}
        for link in root.iter("link"):
            name = link.get("name")
            if not self.model.existFrame(name, pin.FrameType.BODY):
                continue
            frame = self.model.frames[self.model.getFrameId(name, pin.FrameType.BODY)]
            for visual in link.iter(element):
                geometry = visual.find("geometry")
                if geometry is None or len(geometry) == 0:
                    continue
                placement = frame.placement * _origin(visual.find("origin"))
                material = visual.find("material")
                rgba = None
                if material is not None:
                    rgba = _rgba(material) or colours.get(material.get("name"))
                shape = geometry[0]
                if shape.tag == "mesh":
                    scale = tuple(float(s) for s in (shape.get("scale") or "1 1 1").split())
                    yield Visual(frame.parentJoint, placement, "mesh", scale, self._mesh_path(shape.get("filename", "")), rgba)
                elif shape.tag == "box":
                    size = tuple(float(s) for s in shape.get("size").split())
                    yield Visual(frame.parentJoint, placement, "box", size, rgba=rgba)
                elif shape.tag == "cylinder":
                    yield Visual(frame.parentJoint, placement, "cylinder",
                                 (float(shape.get("radius")), float(shape.get("length"))), rgba=rgba)
                elif shape.tag == "sphere":
                    yield Visual(frame.parentJoint, placement, "sphere", (float(shape.get("radius")),), rgba=rgba)

    def _mesh_path(self, filename: str) -> str | None:
        """The file a URDF mesh reference names, or None where it does not resolve.

        ``package://<pkg>/<rest>`` resolves against a folder named ``<pkg>`` above the URDF
        (the description's package) or the installed robot collection; ``file://`` and
        relative paths against the URDF's folder.
        """
        here = os.path.dirname(self.urdf_path)
        if filename.startswith("package://"):
            package, _, rest = filename.removeprefix("package://").partition("/")
            roots = []
            folder = here
            while os.path.dirname(folder) != folder:
                if os.path.basename(folder) == package:
                    roots.append(folder)
                roots.append(os.path.join(folder, package))
                folder = os.path.dirname(folder)
            collection = collection_root()
            if collection is not None and package == "example-robot-data":
                roots.append(collection)
            candidates = [os.path.join(r, rest) for r in roots]
        else:
            path = filename.removeprefix("file://")
            candidates = [path if os.path.isabs(path) else os.path.join(here, path)]
        return next((c for c in candidates if os.path.isfile(c)), None)


def _is_revolute(kind: str) -> bool:
    # RX, RY, RZ and RevoluteUnaligned; RUB* (continuous) is checked before
    return kind.startswith("JointModelR") and not kind.startswith("JointModelRUB")


def _middle(model: pin.Model, joint) -> float:
    lo = model.lowerPositionLimit[joint.idx_q]
    hi = model.upperPositionLimit[joint.idx_q]
    if joint.nq != 1 or not (np.isfinite(lo) and np.isfinite(hi)) or hi - lo > 1e10:
        return 0.0
    return 0.5 * (lo + hi)


def _configuration(joint, value: float) -> np.ndarray:
    # a continuous joint's configuration is (cos, sin) of its angle
    return np.array([np.cos(value), np.sin(value)]) if joint.nq == 2 else np.array([value])


def _origin(element) -> pin.SE3:
    if element is None:
        return pin.SE3.Identity()
    xyz = np.array([float(s) for s in (element.get("xyz") or "0 0 0").split()])
    rpy = np.array([float(s) for s in (element.get("rpy") or "0 0 0").split()])
    return pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)


def _rgba(material) -> tuple[float, ...] | None:
    colour = material.find("color")
    if colour is None or not colour.get("rgba"):
        return None
    return tuple(float(s) for s in colour.get("rgba").split())
