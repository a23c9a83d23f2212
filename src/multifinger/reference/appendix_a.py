"""Closed-form dynamics of one planar 3R finger (the paper's Section 2.4 and Appendix A).

This is the *reference model*: plain numpy, written from the Lagrangian of the
planar finger, used by the tests and the docs to check the Pinocchio-based model.

Conventions:
    * ``q = (θ1, θ2, θ3)`` are the relative joint angles [rad] of the MCP, PIP and
      DIP joints, all about the finger's joint axis ``z``.
    * The finger's own plane axes are ``x`` along the stretched finger (``q = 0``)
      and ``y`` the flexion direction (positive joint angles rotate ``x`` towards
      ``y``), with the origin at the MCP joint.
    * Shorthands: ``c2 = cos θ2``, ``s23 = sin(θ2 + θ3)``, ... and the coupling
      constants ``a = m2 L1 d2 + m3 L1 L2``, ``b = m3 L1 d3``, ``c = m3 L2 d3``.

Corrections to the printed Appendix A (see ``docs/errata.md``):
    * ``m12 = m21`` contain ``m3 L2²``, not ``2 m3 L2²``.
    * ``m33 = m3 d3² + I3`` (constant); the printed one is a copy of ``m32``.
    * The printed ``d_ij`` block is garbled; :func:`coriolis_vector` gives the
      unique vector ``h = D(q, q̇) q̇`` and :func:`coriolis_matrix` the Christoffel
      form of ``D``.
    * The sign lost before ``m3 g d3 cos(θ1 + θ2 + θ3)`` in eq. (26) is a minus, and
      ``G(q) = -Q`` (``Q`` is the generalised gravity force, not an energy).

The printed mass matrix is kept as :func:`printed_mass_matrix` only so that a test
can show it is wrong (it is not positive definite at ``q = 0``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multifinger import validation as v
from multifinger.exceptions import SpecError
from multifinger.model.orientation import STANDARD_GRAVITY

PAPER_PALM_LENGTH: float = 0.070
"""Palm length ``L0`` of Table 1 [m]; the MCP joints sit at ``x = ±L0/2``."""

PAPER_PALM_WIDTH: float = 0.050
"""Palm width ``b`` of Table 1 [m]; the fingers move in the plane ``z = -b/2``."""

PAPER_PALM_HEIGHT: float = 0.100
"""Palm height ``h`` of Table 1 [m]; the MCP joints sit at ``y = h``."""

DEFAULT_GRAVITY: tuple[float, float] = (0.0, -STANDARD_GRAVITY)
"""The paper's gravity in the finger plane, along ``-y`` [m/s²]."""


def _vector(name: str, value: ArrayLike, size: int) -> NDArray[np.float64]:
    """Return ``value`` as a finite float vector of length ``size``.

    Raises:
        ShapeError: If the array does not have shape ``(size,)``.
        SpecError: If it is not numeric or holds a NaN or an infinity.
    """
    return v.finite_vector(value, name, size)


def _scalar(name: str, value: Any, valid: str | None = None) -> float:
    """Return ``value`` as a finite float, or raise :class:`SpecError`."""
    return v.number(value, name, valid=valid)


def _positive_triple(name: str, value: Any, what: str) -> tuple[float, float, float]:
    """Return ``value`` as a 3-tuple of positive finite floats, or raise SpecError."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise SpecError(name, value, f"a sequence of 3 positive finite {what}")
    items = v.vector(value, name, 3, valid=f"a sequence of 3 positive finite {what}")
    valid = f"a positive finite {what}"
    x, y, z = (v.positive(item, f"{name}[{i}]", valid=valid) for i, item in enumerate(items))
    return (x, y, z)


@dataclass(frozen=True)
class PlanarFingerParams:
    """Geometry and inertia of a planar three-phalanx finger (SI units).

    Index 0, 1, 2 is the proximal, intermediate and distal phalanx.

    Attributes:
        lengths: Phalanx lengths ``L1, L2, L3`` [m] (joint to joint, the last one
            DIP joint to fingertip).
        com_distances: Distances ``d1, d2, d3`` [m] from each phalanx's proximal
            joint to its centre of mass, measured along the phalanx.
        masses: Phalanx masses ``m1, m2, m3`` [kg].
        inertias: Moments of inertia ``I1, I2, I3`` [kg·m²] of each phalanx about
            its centre of mass, around the joint axis ``z``.

    Raises:
        SpecError: If a field is not a sequence of three positive finite numbers.
    """

    lengths: tuple[float, float, float]
    com_distances: tuple[float, float, float]
    masses: tuple[float, float, float]
    inertias: tuple[float, float, float]

    def __post_init__(self) -> None:
        for name, what in (
            ("lengths", "lengths [m]"),
            ("com_distances", "distances [m]"),
            ("masses", "masses [kg]"),
            ("inertias", "moments of inertia [kg·m²]"),
        ):
            object.__setattr__(self, name, _positive_triple(name, getattr(self, name), what))


PAPER_FINGER = PlanarFingerParams(
    lengths=(0.050, 0.030, 0.020),
    com_distances=(0.025, 0.015, 0.010),
    masses=(0.034, 0.015, 0.012),
    inertias=(7.083e-6, 1.125e-6, 4.0e-7),
)
"""Table 1 of the paper in SI units (mm → m, g → kg, g·mm² → 1e-9 kg·m²).

The inertias are the Table values (7083, 1125, 400 g·mm²), which round
``m L² / 12``; they are used as printed.
"""


def _coupling(params: PlanarFingerParams) -> tuple[float, float, float]:
    """Return the coupling constants ``(a, b, c)`` [kg·m²] of the errata."""
    L1, L2, _ = params.lengths
    _, d2, d3 = params.com_distances
    _, m2, m3 = params.masses
    return (m2 * L1 * d2 + m3 * L1 * L2, m3 * L1 * d3, m3 * L2 * d3)


def mass_matrix(params: PlanarFingerParams, q: ArrayLike) -> NDArray[np.float64]:
    """Return the corrected joint-space mass matrix ``M(q)`` of Appendix A.

    Args:
        params: Finger parameters.
        q: Joint angles ``(θ1, θ2, θ3)`` [rad].

    Returns:
        The symmetric positive definite 3×3 matrix ``M`` [kg·m²].

    Raises:
        ShapeError: If ``q`` is not a 3-vector.
        SpecError: If ``q`` is not finite.
    """
    q = _vector("q", q, 3)
    L1, L2, _ = params.lengths
    d1, d2, d3 = params.com_distances
    m1, m2, m3 = params.masses
    I1, I2, I3 = params.inertias
    c2, c3, c23 = math.cos(q[1]), math.cos(q[2]), math.cos(q[1] + q[2])

    # fmt: off
    m11 = (
        I1 + I2 + I3
        + m1 * d1**2
        + m2 * (L1**2 + d2**2 + 2 * L1 * d2 * c2)
        + m3 * (L1**2 + L2**2 + d3**2 + 2 * L1 * L2 * c2 + 2 * L1 * d3 * c23 + 2 * L2 * d3 * c3)
    )
    m12 = (
        I2 + I3
        + m2 * (d2**2 + L1 * d2 * c2)
        + m3 * (L2**2 + d3**2 + L1 * L2 * c2 + L1 * d3 * c23 + 2 * L2 * d3 * c3)
    )
    m13 = I3 + m3 * (d3**2 + L1 * d3 * c23 + L2 * d3 * c3)
    m22 = I2 + I3 + m2 * d2**2 + m3 * (L2**2 + d3**2 + 2 * L2 * d3 * c3)
    m23 = I3 + m3 * (d3**2 + L2 * d3 * c3)
    m33 = I3 + m3 * d3**2
    # fmt: on
    return np.array([[m11, m12, m13], [m12, m22, m23], [m13, m23, m33]])


def printed_mass_matrix(params: PlanarFingerParams, q: ArrayLike) -> NDArray[np.float64]:
    """Return the mass matrix exactly as printed in Appendix A. Do not use.

    It differs from :func:`mass_matrix` in two misprints: ``m12`` and ``m21``
    contain ``2 m3 L2²`` instead of ``m3 L2²``, and ``m33`` is a copy of ``m32``
    (``m3 L2 d3 c3 + m3 d3² + I3``). The result is symmetric but not positive
    definite (already at ``q = 0``). Kept only so tests can demonstrate the errata.

    Args:
        params: Finger parameters.
        q: Joint angles ``(θ1, θ2, θ3)`` [rad].

    Returns:
        The 3×3 printed matrix [kg·m²].
    """
    q = _vector("q", q, 3)
    L1, L2, _ = params.lengths
    d1, d2, d3 = params.com_distances
    m1, m2, m3 = params.masses
    I1, I2, I3 = params.inertias
    c2, c3, c23 = math.cos(q[1]), math.cos(q[2]), math.cos(q[1] + q[2])

    # Term order and grouping as printed in Appendix A.
    # fmt: off
    m11 = (
        m1 * d1**2 + I1 + m2 * L1**2 + m2 * d2**2 + 2 * m2 * L1 * d2 * c2 + I2
        + m3 * L1**2 + m3 * L2**2 + 2 * m3 * L1 * L2 * c2 + 2 * m3 * L1 * d3 * c23
        + 2 * m3 * L2 * d3 * c3 + m3 * d3**2 + I3
    )
    m12 = (
        m2 * d2**2 + m2 * L1 * d2 * c2 + I2 + m3 * L1 * L2 * c2 + m3 * L1 * d3 * c23
        + 2 * m3 * L2**2 + 2 * m3 * L2 * d3 * c3 + m3 * d3**2 + I3
    )
    m13 = m3 * L1 * d3 * c23 + m3 * L2 * d3 * c3 + m3 * d3**2 + I3
    m21 = (
        m2 * d2**2 + m2 * L1 * d2 * c2 + I2 + m3 * L1 * L2 * c2 + m3 * L1 * d3 * c23
        + 2 * m3 * L2 * d3 * c3 + 2 * m3 * L2**2 + m3 * d3**2 + I3
    )
    m22 = m2 * d2**2 + I2 + m3 * L2**2 + 2 * m3 * L2 * d3 * c3 + m3 * d3**2 + I3
    m23 = m3 * L2 * d3 * c3 + m3 * d3**2 + I3
    m31 = m3 * L1 * d3 * c23 + m3 * L2 * d3 * c3 + m3 * d3**2 + I3
    m32 = m3 * L2 * d3 * c3 + m3 * d3**2 + I3
    m33 = m3 * L2 * d3 * c3 + m3 * d3**2 + I3
    # fmt: on
    return np.array([[m11, m12, m13], [m21, m22, m23], [m31, m32, m33]])


def coriolis_vector(params: PlanarFingerParams, q: ArrayLike, qd: ArrayLike) -> NDArray[np.float64]:
    """Return the Coriolis and centrifugal vector ``h = D(q, q̇) q̇`` (errata form).

    With ``a = m2 L1 d2 + m3 L1 L2``, ``b = m3 L1 d3``, ``c = m3 L2 d3``::

        h1 = -a s2 (2 θ̇1 θ̇2 + θ̇2²) - b s23 (θ̇2 + θ̇3)(2 θ̇1 + θ̇2 + θ̇3)
             - c s3 θ̇3 (2 θ̇1 + 2 θ̇2 + θ̇3)
        h2 = (a s2 + b s23) θ̇1² - c s3 θ̇3 (2 θ̇1 + 2 θ̇2 + θ̇3)
        h3 = b s23 θ̇1² + c s3 (θ̇1 + θ̇2)²

    Args:
        params: Finger parameters.
        q: Joint angles [rad].
        qd: Joint velocities [rad/s].

    Returns:
        The 3-vector ``h`` [N·m].
    """
    q = _vector("q", q, 3)
    w1, w2, w3 = _vector("qd", qd, 3)
    a, b, c = _coupling(params)
    s2, s3, s23 = math.sin(q[1]), math.sin(q[2]), math.sin(q[1] + q[2])
    h1 = (
        -a * s2 * (2 * w1 * w2 + w2**2)
        - b * s23 * (w2 + w3) * (2 * w1 + w2 + w3)
        - c * s3 * w3 * (2 * w1 + 2 * w2 + w3)
    )
    h2 = (a * s2 + b * s23) * w1**2 - c * s3 * w3 * (2 * w1 + 2 * w2 + w3)
    h3 = b * s23 * w1**2 + c * s3 * (w1 + w2) ** 2
    return np.array([h1, h2, h3])


def _mass_matrix_partials(params: PlanarFingerParams, q: NDArray[np.float64]) -> NDArray:
    """Return ``dM`` with ``dM[i] = ∂M/∂q_i`` (analytic, shape (3, 3, 3)) [kg·m²/rad]."""
    a, b, c = _coupling(params)
    s2, s3, s23 = math.sin(q[1]), math.sin(q[2]), math.sin(q[1] + q[2])
    dm_dq1 = np.zeros((3, 3))  # M does not depend on θ1
    x11, x12, x13 = -2 * a * s2 - 2 * b * s23, -a * s2 - b * s23, -b * s23
    dm_dq2 = np.array([[x11, x12, x13], [x12, 0.0, 0.0], [x13, 0.0, 0.0]])
    y11, y12, y13 = -2 * b * s23 - 2 * c * s3, -b * s23 - 2 * c * s3, -b * s23 - c * s3
    y22, y23 = -2 * c * s3, -c * s3
    dm_dq3 = np.array([[y11, y12, y13], [y12, y22, y23], [y13, y23, 0.0]])
    return np.stack([dm_dq1, dm_dq2, dm_dq3])


def coriolis_matrix(params: PlanarFingerParams, q: ArrayLike, qd: ArrayLike) -> NDArray[np.float64]:
    """Return the Christoffel-symbol Coriolis matrix ``C(q, q̇)``.

    ``C_kj = Σ_i ½ (∂M_kj/∂q_i + ∂M_ki/∂q_j − ∂M_ij/∂q_k) q̇_i`` with the
    analytic partial derivatives of the corrected :func:`mass_matrix`. Then
    ``C q̇ = h`` (:func:`coriolis_vector`) and ``Ṁ − 2C`` is skew-symmetric. This
    is the form Pinocchio's ``computeCoriolisMatrix`` returns; the paper's printed
    ``D`` matrix is garbled and is not reproduced.

    Args:
        params: Finger parameters.
        q: Joint angles [rad].
        qd: Joint velocities [rad/s].

    Returns:
        The 3×3 matrix ``C`` [kg·m²/s].
    """
    q = _vector("q", q, 3)
    qd = _vector("qd", qd, 3)
    dm = _mass_matrix_partials(params, q)  # dm[i, k, j] = ∂M_kj / ∂q_i
    return 0.5 * (
        np.einsum("ikj,i->kj", dm, qd)
        + np.einsum("jki,i->kj", dm, qd)
        - np.einsum("kij,i->kj", dm, qd)
    )


def _com_jacobians(params: PlanarFingerParams, q: NDArray[np.float64]) -> NDArray:
    """Return the COM position Jacobians ``J[i] = ∂(x̄_i, ȳ_i)/∂q`` (shape (3, 2, 3)) [m]."""
    L1, L2, _ = params.lengths
    d1, d2, d3 = params.com_distances
    t1, t12, t123 = q[0], q[0] + q[1], q[0] + q[1] + q[2]
    s1, s12, s123 = math.sin(t1), math.sin(t12), math.sin(t123)
    c1, c12, c123 = math.cos(t1), math.cos(t12), math.cos(t123)
    j1 = np.array([[-d1 * s1, 0.0, 0.0], [d1 * c1, 0.0, 0.0]])
    j2 = np.array([[-L1 * s1 - d2 * s12, -d2 * s12, 0.0], [L1 * c1 + d2 * c12, d2 * c12, 0.0]])
    j3 = np.array(
        [
            [-L1 * s1 - L2 * s12 - d3 * s123, -L2 * s12 - d3 * s123, -d3 * s123],
            [L1 * c1 + L2 * c12 + d3 * c123, L2 * c12 + d3 * c123, d3 * c123],
        ]
    )
    return np.stack([j1, j2, j3])


def gravity_vector(
    params: PlanarFingerParams,
    q: ArrayLike,
    gravity: ArrayLike = DEFAULT_GRAVITY,
) -> NDArray[np.float64]:
    """Return the gravity torque vector ``G(q) = -Q`` (eqs. (25)–(27), sign restored).

    ``G = −Σ_i m_i J_ciᵀ g`` with ``J_ci`` the Jacobian of the centre of mass
    ``(x̄_i, ȳ_i)`` of phalanx ``i`` (Section 2.4), i.e. the gradient of the
    potential energy ``V = −Σ_i m_i g·(x̄_i, ȳ_i)``. With the default gravity
    ``(0, −g)`` this is eqs. (25)–(27) negated, e.g.
    ``G3 = m3 g d3 cos(θ1 + θ2 + θ3)``.

    Args:
        params: Finger parameters.
        q: Joint angles [rad].
        gravity: Gravitational acceleration ``(gx, gy)`` [m/s²] in the finger's
            own plane axes (``x`` along the stretched finger, ``y`` the flexion
            direction). Its component along the joint axes produces no torque
            and is not an input.

    Returns:
        The 3-vector ``G`` [N·m] (the torque that holds the finger still).
    """
    q = _vector("q", q, 3)
    g = _vector("gravity", gravity, 2)
    jac = _com_jacobians(params, q)
    masses = np.asarray(params.masses)
    return -np.einsum("i,iaj,a->j", masses, jac, g)


def inverse_dynamics(
    params: PlanarFingerParams,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    gravity: ArrayLike = DEFAULT_GRAVITY,
) -> NDArray[np.float64]:
    """Return the joint torques ``τ = M(q) q̈ + h(q, q̇) + G(q)`` of a free finger.

    Args:
        params: Finger parameters.
        q: Joint angles [rad].
        qd: Joint velocities [rad/s].
        qdd: Joint accelerations [rad/s²].
        gravity: In-plane gravity ``(gx, gy)`` [m/s²], see :func:`gravity_vector`.

    Returns:
        The 3-vector of joint torques [N·m].
    """
    qdd = _vector("qdd", qdd, 3)
    return (
        mass_matrix(params, q) @ qdd
        + coriolis_vector(params, q, qd)
        + gravity_vector(params, q, gravity)
    )


__all__ = [
    "DEFAULT_GRAVITY",
    "PAPER_FINGER",
    "PAPER_PALM_HEIGHT",
    "PAPER_PALM_LENGTH",
    "PAPER_PALM_WIDTH",
    "STANDARD_GRAVITY",
    "PlanarFingerParams",
    "coriolis_matrix",
    "coriolis_vector",
    "gravity_vector",
    "inverse_dynamics",
    "mass_matrix",
    "printed_mass_matrix",
]
