"""Gains and options of the analytic controllers: frozen, validated dataclasses.

Each controller takes one :class:`Gains` subclass. Values are checked when the instance is
made (an error names the gain and its accepted range) and again against the task's
dimensions when a controller is built (:meth:`Gains.shaped`: a scalar becomes a diagonal,
``n`` is the number of joints, ``m = n − 1`` the number of constraint coordinates).
Keyword overrides make a new instance (:meth:`Gains.replace`), unknown names raise ``TypeError`` listing the
accepted ones.

The default gains of each controller on each plant are part of the plant's declaration
(:mod:`lc_envs.plants`, with the papers' tables they come from; :func:`default_gains`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from lc_envs.registration import Plant
from lc_envs.validation import as_matrix_spd, as_scalar, as_vector, check_keys, numeric_array

__all__ = ["CascadedGains", "DriveGains", "ElasticGains", "FrictionGains", "Gains", "RigidGains", "default_gains"]


# --- what a gain may be ----------------------------------------------------------------------

@dataclass(frozen=True)
class _Scalar:
    low: float | None = 0.0
    strict: bool = False

    def check(self, value: Any, name: str) -> float:
        return as_scalar(value, name, low=self.low, low_inclusive=not self.strict)

    def shape(self, value: float, dims: dict[str, int], name: str) -> float:
        return value


@dataclass(frozen=True)
class _Array:
    """A per-coordinate gain: ``diagonal`` (positive vector), ``spd`` (positive scalar, positive
    diagonal or symmetric positive definite matrix) or ``vector`` (any finite values)."""

    kind: str
    dim: str  # "n", "m" or "2n"
    optional: bool = False

    def check(self, value: Any, name: str) -> np.ndarray | None:
        if value is None and self.optional:
            return None
        arr = numeric_array(value, name, "a number, a sequence of numbers or a matrix").copy()
        if arr.ndim > (2 if self.kind == "spd" else 1) or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite and " + ("a number, a vector or a square matrix"
                                                              if self.kind == "spd" else "a number or a vector"))
        if self.kind != "vector" and arr.ndim <= 1 and np.any(arr <= 0.0):
            raise ValueError(f"{name} must be > 0, got {arr.tolist()}")
        arr.setflags(write=False)
        return arr

    def shape(self, value: np.ndarray | None, dims: dict[str, int], name: str) -> np.ndarray | None:
        if value is None:
            return None
        size = dims[self.dim]
        out = as_matrix_spd(value, size, name) if self.kind == "spd" else as_vector(value, size, name)
        out.setflags(write=False)
        return out


@dataclass(frozen=True)
class _Choice:
    choices: tuple[str, ...]

    def check(self, value: Any, name: str) -> str:
        if value not in self.choices:
            raise ValueError(f"{name} must be one of {', '.join(map(repr, self.choices))}, got {value!r}")
        return value

    def shape(self, value: str, dims: dict[str, int], name: str) -> str:
        return value


@dataclass(frozen=True)
class _Flag:
    optional: bool = False

    def check(self, value: Any, name: str) -> bool | None:
        if value is None and self.optional:
            return None
        if not isinstance(value, (bool, np.bool_)):
            raise ValueError(f"{name} must be true or false{' (or None)' if self.optional else ''}, got {value!r}")
        return bool(value)

    def shape(self, value: bool | None, dims: dict[str, int], name: str) -> bool | None:
        return value


def _gain(spec, default: Any = dataclasses.MISSING, unit: str = "", doc: str = ""):
    return field(default=default, metadata={"spec": spec, "unit": unit, "doc": doc})


def scalar(default=dataclasses.MISSING, *, unit: str = "", strict: bool = False, low: float | None = 0.0, doc=""):
    """A scalar gain ≥ low (> low with ``strict``)."""
    return _gain(_Scalar(low, strict), default, unit, doc)


def diagonal(dim: str, default=dataclasses.MISSING, *, unit: str = "", doc: str = ""):
    """Positive per-coordinate gains: one number (all equal) or one per coordinate."""
    return _gain(_Array("diagonal", dim), default, unit, doc)


def spd(dim: str, default=dataclasses.MISSING, *, unit: str = "", doc: str = ""):
    """A symmetric positive definite matrix gain: a number, a diagonal or the matrix."""
    return _gain(_Array("spd", dim), default, unit, doc)


def vector(dim: str, default=None, *, unit: str = "", doc: str = ""):
    """Finite per-coordinate values (initial states, set points); None: the controller's default."""
    return _gain(_Array("vector", dim, optional=default is None), default, unit, doc)


def choice(*choices: str, default: str, doc: str = ""):
    return _gain(_Choice(choices), default, "", doc)


def flag(default: bool | None = False, doc: str = ""):
    """True or false; a default of None (resolved by the controller) makes None a value too."""
    return _gain(_Flag(optional=default is None), default, "", doc)


# --- the base class -------------------------------------------------------------------------

@dataclass(frozen=True, kw_only=True, eq=False)
class Gains:
    """Gains and options of one controller; see the subclasses.

    Attributes:
        model: where the controller's model comes from: ``"nominal"``, the plant's description
            (the environment's keywords less its plant options,
            :attr:`lc_envs.base_env.LimitCycleEnv.nominal`), or ``"plant"``, the plant exactly as
            simulated, plant options included (ideal-model runs).
        model_mass_scale: factor on the link masses and inertias of the controller's model
            (one or per link, > 0); 1 is the model as it comes.
        adaptation: correct the model online from the measured energy balance
            (:mod:`baselines.adaptation`; the design ``<controller>+adaptation``).
        adaptation_window: spacing of the energy balance's windows [s].
        adaptation_blend: length of the block over which one window hands over to the next [s].
        adaptation_prior: prior standard deviation of each link's scale (relative).
        adaptation_noise: floor of the standard deviation of one window's energy balance [J].
        adaptation_threshold: posterior standard deviation below which a combination of link
            scales moves the model (FrictionArm's defaults: 0.03, baselines.adaptation).
        adaptation_payload: prior standard deviation of a payload's mass on the last link,
            relative to that link's mass (0: the class holds link scales only).
        adaptation_payload_reach: length [m] that scales the payload's prior first moment
            (σ_m ℓ) and inertia (σ_m ℓ²).
    """

    #: registry name of the controller these gains are for (for error messages)
    controller: ClassVar[str] = ""

    model: str = choice("nominal", "plant", default="nominal",
                        doc="the controller's model: the plant's description, or the plant as simulated")
    model_mass_scale: Any = _gain(_Array("diagonal", "n"), 1.0, "–")
    adaptation: bool = flag(False, doc="adapt the model's link scales from the measured energy balance")
    adaptation_window: float = scalar(0.1, unit="s", strict=True, doc="spacing of the energy balance's windows")
    adaptation_blend: float = scalar(0.02, unit="s", strict=True, doc="boundary block between two windows")
    adaptation_prior: float = scalar(0.3, strict=True, doc="prior standard deviation of a link scale")
    adaptation_noise: float = scalar(1e-5, unit="J", strict=True, doc="floor of a window's balance noise")
    adaptation_threshold: float = scalar(0.002, strict=True,
                                         doc="posterior std below which a link-scale combination moves the model")
    adaptation_payload: float = scalar(1.0, doc="prior std of a payload's mass on the last link, relative to "
                                                "that link's mass (0: no payload in the model class)")
    adaptation_payload_reach: float = scalar(0.15, unit="m", strict=True,
                                             doc="length scaling a payload's prior first moment and inertia")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, f.metadata["spec"].check(getattr(self, f.name), f.name))

    @classmethod
    def names(cls) -> list[str]:
        """The accepted keyword names."""
        return [f.name for f in dataclasses.fields(cls)]

    def replace(self, **overrides: Any) -> Gains:
        """A copy with some values replaced; unknown names raise ``TypeError``."""
        check_keys(overrides, self.names(), f"option(s) for controller {self.controller!r}")
        return dataclasses.replace(self, **overrides)

    def shaped(self, n: int) -> Gains:
        """A copy with every per-coordinate gain checked against n joints and n − 1
        constraint coordinates (scalars broadcast, diagonals as vectors or matrices)."""
        dims = {"n": n, "m": n - 1, "2n": 2 * n}
        values = {f.name: f.metadata["spec"].shape(getattr(self, f.name), dims, f.name)
                  for f in dataclasses.fields(self)}
        return dataclasses.replace(self, **values)

    def as_dict(self) -> dict[str, Any]:
        """Every value, JSON-ready (arrays as lists)."""
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}

    @property
    def nominal_model(self) -> bool:
        """True if the controller uses its model as it comes (every mass scale is 1)."""
        return bool(np.all(np.asarray(self.model_mass_scale) == 1.0))


def _plain(value: Any) -> Any:
    return value.tolist() if isinstance(value, np.ndarray) else value


# --- the controllers' gains -----------------------------------------------------------------

@dataclass(frozen=True, kw_only=True, eq=False)
class RigidGains(Gains):
    """``rigid-lc`` (Paper F ref. [5]): energy gain and the PD on the constraint coordinates."""

    controller: ClassVar[str] = "rigid-lc"

    K_H: float = scalar(unit="s/rad²", doc="energy regulation gain")
    K_x: Any = spd("m", unit="N m/rad (FrictionArm), N/m and N m/rad (ElasticArm)", doc="stiffness on x")
    D_x: Any = spd("m", unit="N m s/rad", doc="damping on ẋ")


@dataclass(frozen=True, kw_only=True, eq=False)
class FrictionGains(Gains):
    """``friction-lc`` (Paper F (15)-(20)): sliding PID, energy gain, adaptation."""

    controller: ClassVar[str] = "friction-lc"

    K_H: float = scalar(unit="s/rad²", doc="energy regulation gain")
    kappa: float = scalar(unit="1/s", strict=True, doc="decay rate of s_d, F(9)")
    Q_s: Any = diagonal("m", unit="1/s", doc="gain of the sign term, F(16)")
    D_s: Any = diagonal("m", unit="1/s", doc="sliding surface s = ẋ + D_s x")
    K_s: Any = diagonal("m", unit="N m s/rad", doc="feedback on s_r")
    P: Any = diagonal("2n", unit="–", doc="adaptation gain (viscous entries first)")
    pi_hat0: Any = vector("2n", unit="N m s/rad, N m",
                          doc="initial friction estimate π̂(0) (None: from friction_prior)")
    friction_prior: str = choice("description", "zero", default="description",
                                 doc="π̂(0) where pi_hat0 is None: the description's −[f_v; f_c], or 0 (Paper F)")
    compensation: str = choice("nullspace", "constraint", default="nullspace",
                               doc="where π̂ compensates: the nullspace (Paper F), and also the constraint space")
    K_b: float = scalar(0.0, unit="–", doc="breakaway force in an energy deficit, in units of the estimated "
                                          "Coulomb friction along the nullspace (0: Paper F)")
    projection: bool = flag(False, doc="project π̂ onto π ≤ 0 after each update")


@dataclass(frozen=True, kw_only=True, eq=False)
class DriveGains(Gains):
    """The options of the elastic-joint controllers' drive identification
    (:mod:`baselines.drive_identification`): K and B from the motors' momentum balance.

    Attributes:
        identify_drive: identify the springs' K and the motors' B online (None: with the
            model adaptation, :attr:`drive_identified`).
        drive_window: length of one window of the momentum balance [s].
        drive_blend: length of its rising and falling blocks [s].
        drive_prior: prior standard deviation of K and B, relative to the description's.
        drive_noise: floor of the standard deviation of one window's balance [N m s].
        drive_threshold: posterior relative standard deviation below which an estimate is used.
    """

    identify_drive: bool | None = flag(None, doc="identify K and B from the motors' momentum balance "
                                                 "(None: with the model adaptation)")
    drive_window: float = scalar(0.1, unit="s", strict=True, doc="length of a window of the momentum balance")
    drive_blend: float = scalar(0.02, unit="s", strict=True, doc="rising and falling block of a window")
    drive_prior: float = scalar(0.3, strict=True, doc="prior relative standard deviation of K and B")
    drive_noise: float = scalar(1e-6, unit="N m s", strict=True, doc="floor of a window's balance noise")
    drive_threshold: float = scalar(0.002, strict=True,
                                    doc="posterior relative std below which an estimate of K or B is used")

    @property
    def drive_identified(self) -> bool:
        """Whether K and B are identified: ``identify_drive``, or by default with the model
        adaptation. The link-side balance measures the links in units of the spring stiffness
        (φ/K) and does not see B, so an adaptation of the links alone reads softer springs as
        heavier links and regulates an energy that is the plant's × K_true/K_model; the motors'
        balance measures K and B (docs/designs.md: never worse than the links alone)."""
        return self.adaptation if self.identify_drive is None else self.identify_drive


@dataclass(frozen=True, kw_only=True, eq=False)
class ElasticGains(DriveGains):
    """``elastic-lc`` (Paper E (12)-(14))."""

    controller: ClassVar[str] = "elastic-lc"

    K_x: Any = spd("m", unit="N/m, N m/rad", doc="stiffness on x, E(13)")
    D_x: Any = spd("m", unit="N s/m, N m s/rad", doc="damping on ẋ, E(13)")
    K_tau: Any = diagonal("n", unit="1/s²", doc="torque-loop stiffness, E(12b)")
    D_tau: Any = diagonal("n", unit="1/s", doc="torque-loop damping, E(12b)")
    K_eta: Any = spd("n", unit="N m/rad", doc="virtual-motor stiffness, E(12a)")
    D_eta: Any = spd("n", unit="N m s/rad", doc="virtual-motor damping, E(12a)")
    K_H: float = scalar(unit="1/J", doc="energy regulation gain, E(12a)")
    alpha: float = scalar(0.0, unit="N m s/rad³", doc="energy transfer from the constraint space, E(13)")
    eta_d: Any = vector("n", unit="rad", doc="set point η_d (None: the environment's)")
    fd_step: float = scalar(1e-4, unit="s", strict=True, doc="step of the Taylor-curve differences")
    discretization: str = choice("exact", "zoh", default="exact",
                                 doc="sampled realization of the torque loop E(12b) (baselines.torque_loop)")
    z_normalization: str = choice("unit", "cross", default="unit",
                                  doc="nullspace base the α terms are scaled with (baselines.elastic)")


@dataclass(frozen=True, kw_only=True, eq=False)
class CascadedGains(DriveGains):
    """``cascaded`` (Paper E Sec. V): the rigid design tracked through the springs."""

    controller: ClassVar[str] = "cascaded"

    K_x: Any = spd("m", unit="N/m, N m/rad", doc="stiffness on x of the rigid design")
    D_x: Any = spd("m", unit="N s/m, N m s/rad", doc="damping on ẋ of the rigid design")
    K_H: float = scalar(unit="s/rad²", doc="energy gain of the rigid design")
    K_tau: Any = diagonal("n", unit="1/s²", doc="torque-loop stiffness")
    D_tau: Any = diagonal("n", unit="1/s", doc="torque-loop damping")
    feedforward: str = choice("none", "first", "full", default="none",
                              doc="derivatives of τ_des fed forward (baselines.cascaded)")
    fd_step: float = scalar(1e-4, unit="s", strict=True, doc="step of the Taylor-curve differences")
    discretization: str = choice("exact", "zoh", default="exact",
                                 doc="sampled realization of the torque loop (baselines.torque_loop)")


def default_gains(gains_class: type[Gains], plant: Plant, env=None, model_mass_scale: Any = 1.0) -> Gains:
    """The default gains of ``gains_class``'s controller on a plant, from its declaration.

    A declared function of the robot is called with ``env`` (the plant the controller's model
    comes from: the unwrapped plant's description, :attr:`~lc_envs.base_env.LimitCycleEnv.nominal`,
    or the plant itself with ``model="plant"``) and the controller's own model: that plant's
    with ``model_mass_scale`` applied, so that gains designed from inertias use the inertias
    the controller believes in, not the plant's.

    Raises:
        ValueError: if the plant declares no gains for that controller.
    """
    if gains_class.controller not in plant.controllers:
        raise ValueError(f"controller {gains_class.controller!r} does not apply to {plant.id}; "
                         f"available there: {', '.join(sorted(plant.controllers))}")
    gains = plant.controllers[gains_class.controller]
    if callable(gains):
        if env is None:
            raise ValueError(f"the default gains of {gains_class.controller!r} on {plant.id} follow from the robot: "
                             "pass the environment")
        scale = as_vector(model_mass_scale, env.dynamics.nq, "model_mass_scale", low=0.0, low_inclusive=False)
        gains = gains(env, env.dynamics if np.all(scale == 1.0) else env.dynamics.perturbed(scale))
    return gains_class(**gains)
