"""Check contact forces against the wrench, the Coulomb cone and the normal-force bounds."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multifinger.exceptions import ArgumentError
from multifinger.grasp import _validation as check
from multifinger.grasp.grasp_matrix import grasp_matrix_of

#: Default tolerance of the checks [N] (and [N m] for torques).
DEFAULT_TOLERANCE = 1e-6


@dataclass(frozen=True, eq=False)
class ForceCheck:
    """Result of :func:`check_forces`.

    Attributes:
        wrench_residual: (6,) ``G f - wrench`` [N, N m].
        normal_force: (N,) normal components ``f_i . n_i`` [N].
        friction_margin: (N,) ``mu f_n - |f_t|`` against the true Coulomb
            cone [N]; negative means the force would slip. For soft fingers
            the normal force to spare in the linear soft-finger cone,
            ``f_n - |f_t| / mu - |m| / mu_t`` [N] (x / 0 is 0 for x = 0, else inf).
        active: (N,) contacts allowed to carry force.
        min_normal_force: Lower bound on active normal forces [N], one for
            all contacts or (N,) per contact.
        max_normal_force: Upper bound on normal forces [N], a scalar or (N,).
        tolerance: Slack allowed on every check [N]; the wrench residual may
            be ``tolerance * (1 + max|wrench|)``.
        wrench_scale: ``1 + max|wrench|``.
        inactive_force: (N,) norm of the force on inactive contacts [N].
    """

    wrench_residual: NDArray = field(repr=False)
    normal_force: NDArray
    friction_margin: NDArray
    active: NDArray = field(repr=False)
    min_normal_force: float | NDArray
    max_normal_force: float | NDArray
    tolerance: float
    wrench_scale: float
    inactive_force: NDArray = field(repr=False)

    @property
    def violations(self) -> tuple[str, ...]:
        """Human-readable list of the violated conditions (empty if all hold)."""
        tol = self.tolerance
        out = []
        n = self.normal_force.size
        lows = np.broadcast_to(self.min_normal_force, (n,))
        highs = np.broadcast_to(self.max_normal_force, (n,))
        res = float(np.abs(self.wrench_residual).max())
        if res > tol * self.wrench_scale:
            out.append(f"wrench residual {res:.3g} > {tol * self.wrench_scale:.3g}")
        for i in range(self.normal_force.size):
            if not self.active[i]:
                if self.inactive_force[i] > 0.0:
                    out.append(
                        f"contact {i} is inactive but carries {self.inactive_force[i]:.3g} N"
                    )
                continue
            if self.friction_margin[i] < -tol:
                out.append(
                    f"contact {i} outside the friction cone by {-self.friction_margin[i]:.3g} N"
                )
            if self.normal_force[i] < lows[i] - tol:
                out.append(
                    f"contact {i} normal force {self.normal_force[i]:.6g} N < "
                    f"min_normal_force {lows[i]:g} N"
                )
            if self.normal_force[i] > highs[i] + tol:
                out.append(
                    f"contact {i} normal force {self.normal_force[i]:.6g} N > "
                    f"max_normal_force {highs[i]:g} N"
                )
        return tuple(out)

    @property
    def ok(self) -> bool:
        """True if every condition holds within the tolerance."""
        return not self.violations


def check_forces(
    points: ArrayLike,
    normals: ArrayLike,
    forces: ArrayLike,
    wrench: ArrayLike,
    *,
    friction: ArrayLike,
    min_normal_force: ArrayLike = 0.0,
    max_normal_force: ArrayLike = math.inf,
    center: ArrayLike | None = None,
    active: ArrayLike | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    moments: ArrayLike | None = None,
    torsional_friction: ArrayLike | None = None,
) -> ForceCheck:
    """Check forces against ``G f = wrench``, the true cone and the bounds.

    Args:
        points: (N, 3) contact points [m].
        normals: (N, 3) normals pointing into the object.
        forces: (N, 3) forces the fingertips exert on the object [N].
        wrench: (6,) wrench the forces should produce [N, N m] about ``center``.
        friction: Coefficient of friction, scalar or (N,).
        min_normal_force: Smallest normal force on an active contact [N]: a
            scalar, or (N,) one per contact.
        max_normal_force: Largest normal force [N]: a scalar or (N,).
        center: Torque reference point [m]; None is the origin.
        active: (N,) bool, contacts allowed to carry force; None is all.
        tolerance: Slack of every check [N].
        moments: (N,) moments about the inward normals [N m] of soft fingers
            (with ``torsional_friction``); they add ``m_i n_i`` to the torque.
        torsional_friction: Torsional coefficient mu_t [m], scalar or (N,):
            check the soft-finger cone instead of the Coulomb cone.

    Returns:
        A :class:`ForceCheck`; ``.ok`` and ``.violations`` summarise it.
    """
    p = check.vectors(points, "points", unit=" [m]")
    n_contacts = p.shape[0]
    n = check.unit_normals(normals, n_contacts)
    f = check.vectors(forces, "forces", n_contacts, " [N]")
    w = check.wrench(wrench)
    mu = check.friction(friction, n_contacts)
    lo: float | NDArray
    hi: float | NDArray
    if np.ndim(min_normal_force) == 0 and np.ndim(max_normal_force) == 0:
        lo, hi = check.normal_bounds(min_normal_force, max_normal_force)
    else:
        lo, hi = check.normal_bound_arrays(
            min_normal_force, max_normal_force, n_contacts, ("min_normal_force", "max_normal_force")
        )
    c = check.point(center)
    mask = check.active_mask(active, n_contacts)
    mask = np.ones(n_contacts, dtype=bool) if mask is None else mask
    tol = check.positive(tolerance, "tolerance", "[N]")
    fn = np.einsum("ij,ij->i", f, n)
    ft = np.sqrt(np.maximum(np.einsum("ij,ij->i", f, f) - fn * fn, 0.0))
    residual = grasp_matrix_of(p, c) @ f.ravel() - w
    margin = mu * fn - ft
    if torsional_friction is not None:
        mu_t = check.friction(torsional_friction, n_contacts, "torsional_friction")
        m = np.zeros(n_contacts) if moments is None else np.asarray(moments, dtype=float)
        if m.shape != (n_contacts,) or not np.isfinite(m).all():
            raise ArgumentError(
                "moments", check._short(m), f"{n_contacts} finite moments about the normals [N m]"
            )
        residual[3:] += (m[:, None] * n).sum(axis=0)
        margin = fn - _ratio(ft, mu) - _ratio(np.abs(m), mu_t)
    return ForceCheck(
        wrench_residual=residual,
        normal_force=fn,
        friction_margin=margin,
        active=mask,
        min_normal_force=lo,
        max_normal_force=hi,
        tolerance=tol,
        wrench_scale=1.0 + float(np.abs(w).max()),
        inactive_force=np.where(mask, 0.0, np.linalg.norm(f, axis=1)),
    )


def _ratio(x: NDArray, limit: NDArray) -> NDArray:
    """``x / limit`` with ``0 / 0 = 0`` and ``x / 0 = inf`` for x > 0."""
    safe = np.where(limit > 0.0, limit, 1.0)
    return np.where(limit > 0.0, x / safe, np.where(x > 0.0, np.inf, 0.0))


__all__ = ["DEFAULT_TOLERANCE", "ForceCheck", "check_forces"]
