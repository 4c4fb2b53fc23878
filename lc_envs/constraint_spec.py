"""A constraint x(q) declared from a small vocabulary of terms, for any serial arm.

A spec is a list of terms; together they give the n − 1 coordinates of x:

- ``{"joints": {"j4": 1.0, "j1": -5.0}, "value": v}``: a linear joint coupling, one row
  x = Σ c_j q_j − v [rad];
- ``{"coupling": {"free": "j1", "coupled": "j4", "factor": 5.0}}``: Paper F (27), one row
  per joint but the free one, x_i = q_i − q_d,i − c (q_free − q_d,free)·[i = coupled]
  (``coupled`` may be omitted: every other joint is held at q_d);
- ``{"position": frame, "axis": "z", "value": z_d}``: one row, the frame origin's world
  coordinate along the axis, x = a·p(q) − z_d [m];
- ``{"orientation": frame, "axis": "y", "frame_axis": "z", "value": ψ_d}``: one row, the
  angle ψ by which the frame's axis (``frame_axis``) is turned about the world axis, x = ψ − ψ_d
  wrapped to (−π, π] [rad] (Paper E's ψ for axis y, frame axis z).

Axes are ``"x"``, ``"y"``, ``"z"`` or a 3-vector (normalized). A term's ``value`` defaults to
its value at the reference configuration q_d, so that x(q_d) = 0. Frames are the robot's
links and fixed frames (Pinocchio's frames of the URDF).

The angle: with e₂ the unit projection onto the plane ⊥ a of the first world axis among z,
x, y that is not along a, e₁ = a × e₂ and u = R(q) b the frame axis in the world,
ψ = atan2(e₁·u, e₂·u). Its Jacobian is cᵀ J_ω with c = (s₂ (u × e₁) − s₁ (u × e₂)) / r²,
s_i = e_i·u, r² = s₁² + s₂², and J̇ = ċᵀ J_ω + cᵀ J̇_ω with u̇ = ω × u (exact, no finite
differences; checked against them in the tests).

:func:`build_constraint` checks the spec at q_d: n − 1 rows in all, a Jacobian of rank
n − 1, the error naming the first term that adds no rank.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from lc_envs.constraints import Constraint
from lc_envs.dynamics import RigidBodyModel

__all__ = ["SpecConstraint", "build_constraint", "default_spec"]

_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
_KINDS = ("joints", "coupling", "position", "orientation")
#: smallest singular value of J(q_d), relative to the largest, counted as full rank
RANK_TOLERANCE = 1e-8


def default_spec(joints: Sequence[str]) -> list[dict[str, Any]]:
    """The constraint without a spec: Paper F (27) about q_d, the first joint free and the
    second coupled to it with factor 1, every other joint held."""
    return [{"coupling": {"free": joints[0], "coupled": joints[1], "factor": 1.0}}]


class _FrameTerm:
    def __init__(self, index: int, kind: str, frame: int, axis: np.ndarray, frame_axis: np.ndarray):
        self.index, self.kind, self.frame, self.axis, self.frame_axis = index, kind, frame, axis, frame_axis
        if kind == "orientation":
            ref = next(np.array(e) for e in (_AXES["z"], _AXES["x"], _AXES["y"]) if abs(axis.dot(e)) < 0.9)
            e2 = ref - ref.dot(axis) * axis
            self.e2 = e2 / np.linalg.norm(e2)
            self.e1 = np.cross(axis, self.e2)
        self.value = 0.0

    def raw(self, pose: np.ndarray) -> float:
        if self.kind == "position":
            return float(self.axis.dot(pose[:3, 3]))
        u = pose[:3, :3].dot(self.frame_axis)
        return math.atan2(self.e1.dot(u), self.e2.dot(u))

    def x(self, pose: np.ndarray) -> float:
        d = self.raw(pose) - self.value
        return (d + math.pi) % (2.0 * math.pi) - math.pi if self.kind == "orientation" else d

    def rows(self, pose: np.ndarray, jac: np.ndarray, jac_dot: np.ndarray | None, qdot: np.ndarray | None
             ) -> tuple[np.ndarray, np.ndarray | None]:
        if self.kind == "position":
            return self.axis.dot(jac[:3]), None if jac_dot is None else self.axis.dot(jac_dot[:3])
        u = pose[:3, :3].dot(self.frame_axis)
        e1, e2 = self.e1, self.e2
        s1, s2 = e1.dot(u), e2.dot(u)
        r2 = s1 * s1 + s2 * s2
        if r2 < 1e-12:
            raise np.linalg.LinAlgError(f"constraint term {self.index}: the frame axis is along the world axis, "
                                        "where its angle about it is undefined")
        u1, u2 = np.cross(u, e1), np.cross(u, e2)
        c = (s2 * u1 - s1 * u2) / r2
        row = c.dot(jac[3:])
        if jac_dot is None:
            return row, None
        omega = jac[3:].dot(qdot)
        u_dot = np.cross(omega, u)
        s1_dot, s2_dot = omega.dot(u1), omega.dot(u2)
        c_dot = ((s2_dot * u1 + s2 * np.cross(u_dot, e1) - s1_dot * u2 - s1 * np.cross(u_dot, e2)) / r2
                 - c * (2.0 * (s1 * s1_dot + s2 * s2_dot) / r2))
        return row, c_dot.dot(jac[3:]) + c.dot(jac_dot[3:])


class SpecConstraint(Constraint):
    """x(q) of a checked spec (:func:`build_constraint`): linear rows x = A q − b and frame rows.

    Attributes:
        descriptions: one line per row, for messages and tables.
        A: the linear rows' matrix (all rows, when every term is linear: then
            ``constant_jacobian``).
    """

    def __init__(self, linear: np.ndarray, offsets: np.ndarray, frame_terms: list[_FrameTerm], order: list[tuple[str, int]],
                 descriptions: list[str]):
        self.A = linear
        self.b = offsets
        self._terms = frame_terms
        self._order = order  # ("linear", i) or ("frame", k) for each row of x
        self.descriptions = descriptions
        self.dim = len(order)
        self.constant_jacobian = not frame_terms
        self._linear_rows = np.array([i for i, (kind, _) in enumerate(order) if kind == "linear"], dtype=int)
        self._frame_rows = np.array([i for i, (kind, _) in enumerate(order) if kind == "frame"], dtype=int)
        self._zero_dot = np.zeros((self.dim, linear.shape[1]))

    def value(self, model: RigidBodyModel, q: np.ndarray) -> np.ndarray:
        if self.constant_jacobian:
            return self.A.dot(q) - self.b
        return self.value_jacobian(model, q)[0]

    def value_jacobian(self, model, q):
        if self.constant_jacobian:
            return self.A.dot(q) - self.b, self.A
        x, jac, _ = self._stack(model, q, None)
        return x, jac

    def evaluate(self, model, q, qdot):
        if self.constant_jacobian:
            return self.A.dot(q) - self.b, self.A, self._zero_dot
        return self._stack(model, q, qdot)

    def _stack(self, model: RigidBodyModel, q: np.ndarray, qdot: np.ndarray | None):
        n = len(q)
        x = np.empty(self.dim)
        jac = np.empty((self.dim, n))
        jac_dot = None if qdot is None else np.zeros((self.dim, n))
        if len(self._linear_rows):
            x[self._linear_rows] = self.A.dot(q) - self.b
            jac[self._linear_rows] = self.A
        kinematics: dict[int, tuple] = {}
        for row, term in zip(self._frame_rows, self._terms, strict=True):
            if term.frame not in kinematics:
                kinematics[term.frame] = (model.frame_kinematics(q, qdot, term.frame) if qdot is not None
                                          else (*model.frame_jacobian(q, term.frame), None))
            pose, j, j_dot = kinematics[term.frame]
            x[row] = term.x(pose)
            jac[row], d = term.rows(pose, j, j_dot, qdot)
            if jac_dot is not None:
                jac_dot[row] = d
        return x, jac, jac_dot


def build_constraint(spec: Sequence[Mapping[str, Any]] | None, model: RigidBodyModel, q_d: np.ndarray) -> SpecConstraint:
    """The constraint of a spec (None: :func:`default_spec`), checked at q_d.

    Raises:
        ValueError: for a malformed term, an unknown joint or frame, a spec without n − 1
            rows, or one whose Jacobian at q_d has rank below n − 1 (naming the first term
            that adds no rank).
    """
    joints = list(model.joint_names)
    n = len(joints)
    if spec is None:
        spec = default_spec(joints)
    if isinstance(spec, Mapping) or isinstance(spec, str) or not isinstance(spec, Sequence):
        raise ValueError(f"constraint must be a list of terms (dicts with one of the keys {', '.join(_KINDS)}), got {spec!r}")
    linear_rows, offsets, frame_terms, order, descriptions, term_of_row = [], [], [], [], [], []
    for index, term in enumerate(spec):
        name = f"constraint[{index}]"
        if not isinstance(term, Mapping):
            raise ValueError(f"{name} must be a dict with one of the keys {', '.join(_KINDS)}, got {term!r}")
        kinds = [k for k in _KINDS if k in term]
        if len(kinds) != 1:
            raise ValueError(f"{name} must have exactly one of the keys {', '.join(_KINDS)}, got {sorted(term)}")
        kind = kinds[0]
        allowed = {"joints": {"joints", "value"}, "coupling": {"coupling"}, "position": {"position", "axis", "value"},
                   "orientation": {"orientation", "axis", "frame_axis", "value"}}[kind]
        extra = set(term) - allowed
        if extra:
            raise ValueError(f"{name}: unknown key(s) {sorted(extra)} for a {kind!r} term; accepted: {sorted(allowed)}")
        if kind == "coupling":
            rows = _coupling_rows(term["coupling"], joints, q_d, name)
            for a, text in rows:
                linear_rows.append(a)
                offsets.append(float(a.dot(q_d)))
                order.append(("linear", len(linear_rows) - 1))
                descriptions.append(text)
                term_of_row.append(index)
        elif kind == "joints":
            a = _coefficients(term["joints"], joints, name)
            linear_rows.append(a)
            offsets.append(_number(term["value"], f"{name}['value']") if "value" in term else float(a.dot(q_d)))
            order.append(("linear", len(linear_rows) - 1))
            descriptions.append(" + ".join(f"{c:g}·{j}" for j, c in zip(joints, a, strict=True) if c))
            term_of_row.append(index)
        else:
            frame = term[kind]
            if not isinstance(frame, str) or not model.model.existFrame(frame):
                raise ValueError(f"{name}: no frame {frame!r} in the robot; frames: "
                                 f"{', '.join(f.name for f in model.model.frames[1:])}")
            axis = _axis(term.get("axis", "z"), f"{name}['axis']")
            frame_axis = _axis(term.get("frame_axis", "z"), f"{name}['frame_axis']")
            t = _FrameTerm(index, kind, model.frame_id(frame), axis, frame_axis)
            pose, _ = model.frame_jacobian(q_d, t.frame)
            t.value = _number(term["value"], f"{name}['value']") if "value" in term else t.raw(pose)
            frame_terms.append(t)
            order.append(("frame", len(frame_terms) - 1))
            descriptions.append(f"{kind} of {frame} about/along {term.get('axis', 'z')}")
            term_of_row.append(index)
    if len(order) != n - 1:
        raise ValueError(f"constraint: the terms give {len(order)} coordinate(s), the {n} moving joints need n − 1 = "
                         f"{n - 1} (one per term, n − 1 per 'coupling')")
    linear = np.array(linear_rows).reshape(-1, n) if linear_rows else np.zeros((0, n))
    constraint = SpecConstraint(linear, np.array(offsets), frame_terms, order, descriptions)
    _check_rank(constraint, model, q_d, term_of_row, spec)
    return constraint


def _check_rank(constraint: SpecConstraint, model: RigidBodyModel, q_d: np.ndarray, term_of_row: list[int], spec) -> None:
    _, jac = constraint.value_jacobian(model, q_d)
    scale = max(1.0, float(np.abs(jac).max()))
    for k in range(1, len(jac) + 1):
        s = np.linalg.svd(jac[:k], compute_uv=False)
        if s.min() < RANK_TOLERANCE * scale:
            index = term_of_row[k - 1]
            raise ValueError(f"constraint[{index}] ({spec[index]!r}) adds no independent coordinate at q_d: the "
                             f"Jacobian of the terms up to it has rank {k - 1} < {k} (the constraint must have rank "
                             f"n − 1 = {len(jac)} for a 1-D submanifold)")


def _coupling_rows(coupling: Any, joints: list[str], q_d: np.ndarray, name: str) -> list[tuple[np.ndarray, str]]:
    if not isinstance(coupling, Mapping) or "free" not in coupling or set(coupling) - {"free", "coupled", "factor"}:
        raise ValueError(f"{name}['coupling'] must be a dict with 'free' (a joint), optional 'coupled' (a joint) and "
                         f"'factor' [rad/rad], got {coupling!r}")
    free = _joint_index(coupling["free"], joints, f"{name}['coupling']['free']")
    coupled = coupling.get("coupled")
    coupled = None if coupled is None else _joint_index(coupled, joints, f"{name}['coupling']['coupled']")
    if coupled == free:
        raise ValueError(f"{name}['coupling']: the coupled joint must differ from the free one ({joints[free]!r})")
    factor = _number(coupling.get("factor", 1.0), f"{name}['coupling']['factor']")
    rows = []
    for i, joint in enumerate(joints):
        if i == free:
            continue
        a = np.zeros(len(joints))
        a[i] = 1.0
        if i == coupled:
            a[free] = -factor
        rows.append((a, f"{joint} − {factor:g}·{joints[free]}" if i == coupled else f"{joint} held"))
    return rows


def _coefficients(value: Any, joints: list[str], name: str) -> np.ndarray:
    if not isinstance(value, Mapping) or not value:
        raise ValueError(f"{name}['joints'] must map joint names to coefficients, got {value!r}")
    a = np.zeros(len(joints))
    for joint, c in value.items():
        a[_joint_index(joint, joints, f"{name}['joints']")] = _number(c, f"{name}['joints'][{joint!r}]")
    if not a.any():
        raise ValueError(f"{name}['joints'] has only zero coefficients")
    return a


def _joint_index(joint: Any, joints: list[str], name: str) -> int:
    if joint not in joints:
        raise ValueError(f"{name}: {joint!r} is not a moving joint; moving joints: {', '.join(joints)}")
    return joints.index(joint)


def _axis(value: Any, name: str) -> np.ndarray:
    if isinstance(value, str):
        if value not in _AXES:
            raise ValueError(f"{name} must be 'x', 'y', 'z' or a 3-vector, got {value!r}")
        return np.array(_AXES[value])
    try:
        axis = np.array(value, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be 'x', 'y', 'z' or a 3-vector, got {value!r}") from None
    norm = np.linalg.norm(axis)
    if not np.isfinite(norm) or norm < 1e-9:
        raise ValueError(f"{name} must be a finite nonzero 3-vector, got {value!r}")
    return axis / norm


def _number(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)
