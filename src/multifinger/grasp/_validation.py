"""Argument checks shared by the grasp functions (private).

Every check raises :class:`~multifinger.exceptions.ArgumentError` naming the
argument, the value and the valid range. They are written to be cheap enough
for a 1 kHz loop: a conversion, a shape test and one finiteness test each.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multifinger.exceptions import ArgumentError

#: Normals shorter than this [unitless, as given] count as zero-length.
MIN_NORMAL_LENGTH = 1e-12


def _short(value: Any) -> Any:
    """A compact form of ``value`` for an error message."""
    if isinstance(value, np.ndarray):
        return value.tolist() if value.size <= 12 else f"array of shape {value.shape}"
    return value


def _as_float_array(value: ArrayLike, name: str) -> NDArray[np.float64]:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentError(name, value, "an array of real numbers") from None


def vectors(value: ArrayLike, name: str, n: int | None = None, unit: str = "") -> NDArray:
    """An (N, 3) array of finite vectors, N = ``n`` if given (N ≥ 1)."""
    a = _as_float_array(value, name)
    rows = "N" if n is None else str(n)
    if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] < 1 or (n is not None and a.shape[0] != n):
        raise ArgumentError(
            name, f"array of shape {a.shape}", f"an ({rows}, 3) array{unit} with N >= 1"
        )
    if not np.isfinite(a).all():
        raise ArgumentError(name, _short(a), f"finite numbers{unit} (no NaN or inf)")
    return a


def unit_normals(value: ArrayLike, n: int | None = None, name: str = "normals") -> NDArray:
    """(N, 3) normals scaled to unit length; zero-length rows are rejected."""
    a = vectors(value, name, n)
    lengths = np.sqrt(np.einsum("ij,ij->i", a, a))
    if lengths.min() < MIN_NORMAL_LENGTH:
        i = int(np.argmin(lengths))
        raise ArgumentError(
            f"{name}[{i}]",
            a[i].tolist(),
            f"a nonzero vector (length >= {MIN_NORMAL_LENGTH:g}) pointing into the object",
        )
    return a / lengths[:, None]


def inward_normals(points: NDArray, normals: NDArray, center: NDArray | None) -> None:
    """Refuse a normal that points out of a convex object (it would ask for a pull).

    A unit normal ``n_i`` at ``p_i`` into a convex object has
    ``n_i . (x - p_i) >= 0`` for every point ``x`` of the object: for the
    centroid of the contact points (on or inside the object), and for
    ``center`` when given (the object's centre of mass), strictly.

    Args:
        points: (N, 3) contact points [m].
        normals: (N, 3) unit normals.
        center: The object's centre [m], or None (only the centroid test).

    Raises:
        ArgumentError: Naming ``normals[i]`` and the test it fails.
    """
    fix = (
        "normals must point into the object (from each contact point towards its inside); "
        "flip it, or pass allow_outward_normals=True for a non-convex object or a "
        "torque reference point outside it"
    )
    if center is not None:
        towards = np.einsum("ij,ij->i", normals, center - points)
        if towards.min() <= 0.0:
            i = int(np.argmin(towards))
            raise ArgumentError(
                f"normals[{i}]",
                normals[i].tolist(),
                f"{fix}: it points away from center = {center.tolist()} "
                f"(n . (center - point) = {towards[i]:.3g} m <= 0)",
            )
    if len(points) > 1:
        centroid = points.mean(axis=0)
        towards = np.einsum("ij,ij->i", normals, centroid - points)
        spread = float(np.abs(points - centroid).max())
        if towards.min() < -1e-9 * max(spread, 1e-12):
            i = int(np.argmin(towards))
            raise ArgumentError(
                f"normals[{i}]",
                normals[i].tolist(),
                f"{fix}: it points away from the other contacts (n . (centroid - point) = "
                f"{towards[i]:.3g} m < 0, impossible on a convex object)",
            )


def point(value: ArrayLike | None, name: str = "center") -> NDArray:
    """A finite 3-vector [m]; None is the origin."""
    if value is None:
        return np.zeros(3)
    a = _as_float_array(value, name)
    if a.shape != (3,) or not np.isfinite(a).all():
        raise ArgumentError(name, _short(a), "a finite 3-vector [m] or None (the origin)")
    return a


def wrench(value: ArrayLike, name: str = "wrench") -> NDArray:
    """A finite 6-vector [force (N); torque (N m)]."""
    a = _as_float_array(value, name)
    if a.shape != (6,) or not np.isfinite(a).all():
        raise ArgumentError(
            name, _short(a), "a finite 6-vector [force (3) [N]; torque about center (3) [N m]]"
        )
    return a


def friction(value: ArrayLike, n: int, name: str = "friction") -> NDArray:
    """Friction coefficients, a scalar or one per contact, as an (n,) array, each ≥ 0."""
    a = _as_float_array(value, name)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ArgumentError(name, _short(a), f"a scalar or an array of {n} coefficients")
    if not np.isfinite(a).all() or a.min() < 0.0:
        raise ArgumentError(name, _short(a), "finite friction coefficients mu >= 0")
    return a


def facets(value: Any, name: str = "facets") -> int:
    """Number of friction-pyramid facets, an integer ≥ 3."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 3:
        raise ArgumentError(name, value, "an integer >= 3 (edges of the friction pyramid)")
    return int(value)


def normal_bounds(min_normal_force: Any, max_normal_force: Any) -> tuple[float, float]:
    """Check 0 ≤ min ≤ max (max may be inf) [N]."""
    try:
        lo = float(min_normal_force)
    except (TypeError, ValueError):
        raise ArgumentError("min_normal_force", min_normal_force, "a number >= 0 [N]") from None
    try:
        hi = float(max_normal_force)
    except (TypeError, ValueError):
        raise ArgumentError(
            "max_normal_force", max_normal_force, "a number >= 0 [N] or inf"
        ) from None
    if not math.isfinite(lo) or lo < 0.0:
        raise ArgumentError("min_normal_force", min_normal_force, "a finite number >= 0 [N]")
    if math.isnan(hi) or hi < 0.0:
        raise ArgumentError("max_normal_force", max_normal_force, "a number >= 0 [N] or inf")
    if lo > hi:
        raise ArgumentError(
            "min_normal_force",
            min_normal_force,
            f"at most max_normal_force = {hi:g} N",
        )
    return lo, hi


def normal_bound_arrays(
    lower: ArrayLike, upper: ArrayLike, n: int, names: tuple[str, str] = ("lower", "upper")
) -> tuple[NDArray, NDArray]:
    """Per-contact normal-force bounds: (n,) finite ``lower >= 0``, ``upper >= lower`` (inf ok) [N].

    A scalar is broadcast to all ``n`` contacts.
    """
    lo_name, hi_name = names
    lo = _as_float_array(lower, lo_name)
    hi = _as_float_array(upper, hi_name)
    if lo.ndim == 0:
        lo = np.full(n, float(lo))
    if hi.ndim == 0:
        hi = np.full(n, float(hi))
    if lo.shape != (n,):
        raise ArgumentError(lo_name, _short(lo), f"{n} lower bounds [N], one a contact")
    if hi.shape != (n,):
        raise ArgumentError(hi_name, _short(hi), f"{n} upper bounds [N], one a contact")
    for i in range(n):
        if not math.isfinite(lo[i]) or lo[i] < 0.0:
            raise ArgumentError(f"{lo_name}[{i}]", float(lo[i]), "a finite number >= 0 [N]")
        if math.isnan(hi[i]) or hi[i] < lo[i]:
            valid = f"a number >= {lo_name}[{i}] = {lo[i]:g} [N], or inf"
            raise ArgumentError(f"{hi_name}[{i}]", float(hi[i]), valid)
    return lo.copy(), hi.copy()


def active_mask(value: ArrayLike | None, n: int, name: str = "active") -> NDArray[np.bool_] | None:
    """An (n,) boolean mask, or None for all contacts active."""
    if value is None:
        return None
    a = np.asarray(value)
    if a.shape != (n,) or a.dtype != np.bool_:
        raise ArgumentError(name, _short(a), f"None or a boolean array of shape ({n},)")
    return a


def count(value: Any, name: str) -> int:
    """A positive integer."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ArgumentError(name, value, "an integer >= 1")
    return int(value)


def positive(value: Any, name: str, unit: str) -> float:
    """A finite number > 0."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ArgumentError(name, value, f"a finite number > 0 {unit}") from None
    if not math.isfinite(x) or x <= 0.0:
        raise ArgumentError(name, value, f"a finite number > 0 {unit}")
    return x
