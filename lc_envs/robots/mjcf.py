"""The MuJoCo plant of an :class:`~lc_envs.robots.description.ArmDescription`, generated
with ``mujoco.MjSpec`` from the reduced Pinocchio model.

One body per moving joint, at the joint's placement, with the joint's inertia (mass, centre
of mass and full inertia tensor of the link and the locked links it carries) given
explicitly: no inertia is computed from geometry, so the plant and the controllers'
nominal model agree to rounding. Contacts are disabled (the papers' plants have none); the
joint limits of the URDF are the plant's hard stops.

The joint friction is the URDF's ``<dynamics damping friction>``: MuJoCo's ``damping`` and
``frictionloss``. MuJoCo's dry friction is a soft constraint; at its default time constant
(``solreffriction`` 0.02 s) a light link under strong friction slides against less than f_c
(on hextilt's flying arm, 0.1 N m on 1.7e-3 kg m², 17 % less while it slides), which is not
the Coulomb friction f_c sgn(q̇) the URDF states. The plant's time constant is
:data:`FRICTION_TIMECONST` (there the sliding friction is within 2 % of f_c; docs/robots.md),
and at least two physics steps, the smallest MuJoCo's documentation advises.

Visuals, per body (a moving joint and the links locked to it, or the fixed base): its STL/OBJ
visual meshes where every one of them resolves; else its collision meshes where those all
resolve to STL/OBJ (MuJoCo cannot read Collada: the Panda's visual meshes are .dae, its
collision meshes .stl); else capsules from joint to joint (a missing mesh must not stop a
run). The URDF's boxes, cylinders and spheres are drawn as they are. A mesh MuJoCo refuses to
compile falls back to the capsules too. The floor lies under the base (at the lowest
joint at the framed configuration where the arm reaches below its base); an elastic plant's
rotors, which hang from the world beside the arm (E(3)'s decoupled motors), are in geom group
3, which the default rendering hides.

Two drives:

- ``elastic=None``: a motor on every joint (FrictionArm's plant);
- ``elastic=(K, B)``: Paper E's series-elastic joints, built like ElasticArm's: a rotor of
  inertia B_i on a hinge of its own (hanging from the world, so that motors and links do
  not couple inertially, E(3)), tied to its link joint by a fixed tendon θ_i − q_i of
  stiffness K_i and rest length 0; the motor drives the rotor.
"""

from __future__ import annotations

import warnings

import mujoco
import numpy as np
import pinocchio as pin

from lc_envs.robots.description import ArmDescription, Visual

__all__ = ["FRICTION_TIMECONST", "ROTOR_GROUP", "arm_spec", "compile_arm", "rotor_joint", "spring_tendon"]

LINK_RGBA = (0.55, 0.6, 0.68, 1.0)
#: the geom group of the elastic plants' rotors: MuJoCo's default rendering shows groups 0-2 only
ROTOR_GROUP = 3
ROTOR_RGBA = (0.8, 0.5, 0.2, 1.0)
MESH_EXTENSIONS = (".stl", ".obj")
#: the time constant [s] of the joints' dry-friction constraint (``solreffriction``): two steps
#: of the default physics step; on TIAGo's wrist (4e-6 kg m² under 1 N m s/rad and 1 N m, which
#: needs physics_dt = 1e-4) RK4 diverges at 2e-4 and 5e-4 s and not at 1e-3 s or above
FRICTION_TIMECONST = 2e-3


def rotor_joint(joint: str) -> str:
    """The name of the rotor joint of a link joint on an elastic plant."""
    return f"{joint}_rotor"


def spring_tendon(joint: str) -> str:
    """The name of the spring tendon of a link joint on an elastic plant."""
    return f"{joint}_spring"


def arm_spec(arm: ArmDescription, q_view: np.ndarray, timestep: float = 1e-3,
             elastic: tuple[np.ndarray, np.ndarray] | None = None, meshes: bool = True) -> mujoco.MjSpec:
    """The plant's specification.

    Args:
        arm: the robot.
        q_view: the configuration [rad] the cameras frame (the task's equilibrium).
        timestep: MuJoCo's timestep [s] (RK4).
        elastic: (K [N m/rad], B [kg m^2]) per joint for series-elastic joints, None for
            motors on the joints.
        meshes: False draws capsules for every link.
    """
    spec = mujoco.MjSpec()
    spec.modelname = arm.model.name or "arm"
    spec.compiler.degree = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.gravity = np.array(arm.model.gravity.linear)
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    spec.visual.quality.shadowsize = 1024
    spec.visual.quality.offsamples = 0
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]

    model = arm.model
    data = model.createData()
    pin.forwardKinematics(model, data, q_view)
    origins = np.array([data.oMi[j].translation for j in range(model.njoints)])
    reach = max(0.2, float(np.linalg.norm(np.diff(origins, axis=0), axis=1).sum()))
    radius = 0.04 * min(reach, 1.0)  # [m]: thinner links on a small arm

    bodies = [spec.worldbody]
    for j in range(1, model.njoints):
        placement = model.jointPlacements[j]
        inertia = model.inertias[j]
        i = inertia.inertia
        body = bodies[model.parents[j]].add_body(
            name=arm.link_names[j - 1], pos=placement.translation, quat=_quat(placement.rotation),
            mass=inertia.mass, ipos=inertia.lever, explicitinertial=True,
            fullinertia=[i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]],
        )
        limited = np.isfinite(arm.lower[j - 1]) and np.isfinite(arm.upper[j - 1])
        body.add_joint(name=arm.joint_names[j - 1], type=mujoco.mjtJoint.mjJNT_HINGE, axis=arm.axis(j),
                       limited=mujoco.mjtLimited.mjLIMITED_TRUE if limited else mujoco.mjtLimited.mjLIMITED_FALSE,
                       range=[arm.lower[j - 1], arm.upper[j - 1]] if limited else [0.0, 0.0],
                       damping=0.0 if elastic else arm.damping[j - 1], frictionloss=0.0 if elastic else arm.friction[j - 1],
                       solref_friction=[max(FRICTION_TIMECONST, 2.0 * timestep), 1.0])
        bodies.append(body)
    _add_visuals(spec, arm, bodies, radius, meshes)

    if elastic is None:
        for name in arm.joint_names:
            spec.add_actuator(name=f"tau_{name}", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    else:
        stiffness, motor_inertia = elastic
        base = origins[1]
        for k, name in enumerate(arm.joint_names):
            # the rotor's centre of mass on its axis: no gravity torque, as in E(3b)
            pos = base + [-0.4 * reach, 0.3 * reach + 0.06 * reach * k, 0.0]  # behind the arm, as seen from "side"
            rotor = spec.worldbody.add_body(name=rotor_joint(name), pos=pos, mass=1.0, ipos=[0.0, 0.0, 0.0],
                                            inertia=[motor_inertia[k]] * 3, explicitinertial=True)
            rotor.add_joint(name=rotor_joint(name), type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 1.0, 0.0])
            rotor.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.06 * reach, 0.02 * reach, 0.0],
                           quat=_quat(pin.rpy.rpyToMatrix(np.pi / 2, 0.0, 0.0)), rgba=ROTOR_RGBA,
                           contype=0, conaffinity=0, group=ROTOR_GROUP)
            tendon = spec.add_tendon(name=spring_tendon(name), stiffness=[stiffness[k], 0.0, 0.0],
                                     springlength=[0.0, 0.0])
            tendon.wrap_joint(rotor_joint(name), 1.0)
            tendon.wrap_joint(name, -1.0)
            spec.add_actuator(name=f"tau_m_{name}", target=rotor_joint(name), trntype=mujoco.mjtTrn.mjTRN_JOINT)

    centre = 0.5 * (origins[1:].min(axis=0) + origins[1:].max(axis=0))
    lowest = float(origins[1:, 2].min())
    floor = 0.0 if lowest >= 0.0 else lowest - 0.2 * reach  # under the base, or under an arm that reaches below it
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, pos=[centre[0], centre[1], floor],
                            size=[2.0 * reach, 2.0 * reach, 0.05], rgba=[0.92, 0.92, 0.92, 1.0], contype=0, conaffinity=0)
    spec.worldbody.add_light(name="key", pos=centre + [0.5 * reach, -2.0 * reach, 2.0 * reach], dir=[-0.2, 1.0, -1.0],
                             diffuse=[0.8, 0.8, 0.8])
    distance = 2.2 * reach
    spec.worldbody.add_camera(name="side", pos=centre + [0.0, -distance, 0.2 * reach],
                              xyaxes=[1.0, 0.0, 0.0, 0.0, 0.3, 1.0])
    spec.worldbody.add_camera(name="track", mode=mujoco.mjtCamLight.mjCAMLIGHT_TARGETBODY, targetbody=arm.link_names[-1],
                              pos=centre + [0.8 * distance, -0.8 * distance, 0.5 * distance])
    return spec


def compile_arm(arm: ArmDescription, q_view: np.ndarray, timestep: float = 1e-3,
                elastic: tuple[np.ndarray, np.ndarray] | None = None) -> mujoco.MjModel:
    """The compiled plant (:func:`arm_spec`); meshes MuJoCo refuses are replaced by capsules
    with a warning."""
    try:
        return arm_spec(arm, q_view, timestep, elastic).compile()
    except ValueError as exc:
        warnings.warn(f"robot {arm.robot!r}: MuJoCo could not compile its meshes ({exc}); drawing capsules",
                      stacklevel=2)
        return arm_spec(arm, q_view, timestep, elastic, meshes=False).compile()


def _quat(rotation: np.ndarray) -> list[float]:
    q = pin.Quaternion(rotation)
    return [q.w, q.x, q.y, q.z]


def _readable(shapes: list[Visual]) -> bool:
    """Whether every mesh among ``shapes`` resolves to a file MuJoCo reads (and there is one)."""
    meshes = [v for v in shapes if v.kind == "mesh"]
    return bool(meshes) and all(v.path is not None and v.path.lower().endswith(MESH_EXTENSIONS) for v in meshes)


def _by_joint(shapes: tuple[Visual, ...]) -> dict[int, list[Visual]]:
    """The shapes grouped by the joint whose body carries them."""
    out: dict[int, list[Visual]] = {}
    for shape in shapes:
        out.setdefault(shape.joint, []).append(shape)
    return out


def _add_visuals(spec: mujoco.MjSpec, arm: ArmDescription, bodies: list, radius: float, meshes: bool) -> None:
    model = arm.model
    by_joint, collisions = _by_joint(arm.visuals), _by_joint(arm.collisions)
    for j, body in enumerate(bodies):
        visuals = by_joint.get(j, [])
        mesh_visuals = [v for v in visuals if v.kind == "mesh"]
        if meshes and mesh_visuals and not _readable(visuals) and _readable(collisions.get(j, [])):
            visuals = collisions[j]  # the collision meshes where the visual ones cannot be read
            mesh_visuals = [v for v in visuals if v.kind == "mesh"]
        use_meshes = meshes and _readable(visuals)
        for k, visual in enumerate(visuals):
            rgba = list(visual.rgba or LINK_RGBA)
            common = {"pos": visual.placement.translation, "quat": _quat(visual.placement.rotation), "rgba": rgba,
                      "contype": 0, "conaffinity": 0, "group": 1}
            if visual.kind == "mesh":
                if use_meshes:
                    mesh = spec.add_mesh(name=f"{body.name or 'base'}_mesh{k}", file=visual.path, scale=list(visual.size))
                    body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh.name, **common)
            elif visual.kind == "box":
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.5 * s for s in visual.size], **common)
            elif visual.kind == "cylinder":
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[visual.size[0], 0.5 * visual.size[1], 0.0], **common)
            else:
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[visual.size[0], 0.0, 0.0], **common)
        if j == 0 or (mesh_visuals and use_meshes) or (visuals and not mesh_visuals):
            continue
        # capsules: from the joint to each child joint, or to twice the centre of mass at the tip
        children = [c for c in range(j + 1, model.njoints) if model.parents[c] == j]
        ends = [model.jointPlacements[c].translation for c in children] or [2.0 * model.inertias[j].lever]
        for end in ends:
            if np.linalg.norm(end) < 1e-6:
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0.0, 0.0], rgba=list(LINK_RGBA),
                              contype=0, conaffinity=0, group=1)
            else:
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0.0, 0.0, 0.0, *end], size=[radius, 0.0, 0.0],
                              rgba=list(LINK_RGBA), contype=0, conaffinity=0, group=1)
