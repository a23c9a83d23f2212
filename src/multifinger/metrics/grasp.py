"""Fingertip approach and contact metrics (the paper's Test 2).

In Test 2 a fingertip moves from a start point to a target near an object and
touches it through a spring contact. The paper gives no metric definitions;
this module fixes them.

Conventions:
    * Positions are in metres, velocities in m/s, forces in newtons, times in
      seconds. Trajectories are arrays of shape ``(K, 3)`` (one row per sample;
      any point dimension ``d ≥ 1`` works the same way) sampled at strictly
      increasing times ``t`` of shape ``(K,)``.
    * The object's surface is modelled locally as a plane: the plane through the
      surface point ``obj`` whose normal ``n = (target − obj) / ‖target − obj‖``
      points towards the target. The fingertip is in contact when it is on the
      target's side, ``(x − obj) · n ≥ 0``.
    * Signals are piecewise linear between samples: crossing instants and values
      at them are interpolated linearly.
    * A quantity that does not exist (no contact) is ``math.inf``; no function
      returns NaN. Bad arguments raise :class:`~multifinger.exceptions.ArgumentError`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multifinger.exceptions import ArgumentError
from multifinger.metrics.step_response import (
    DEFAULT_STEADY_STATE_WINDOW,
    _as_array,
    _check_finite,
    _first_crossing,
    _scalar,
    _tail,
    _times,
    _window,
)

MIN_DISTANCE: float = 1e-12
"""Distance below which two points count as equal [m] (e.g. ``target`` and ``start``)."""

FORCE_ATOL: float = 1e-9
"""Default force magnitude below which a force counts as zero [N]."""


def _trajectory(
    name: str, value: ArrayLike, count: int | None = None, dim: int | None = None
) -> NDArray[np.float64]:
    """Return ``value`` as a finite ``(K, d)`` array (``K = count``, ``d = dim`` if given)."""
    arr = _as_array(name, value)
    rows = "K ≥ 1" if count is None else f"K = {count} (one row per sample of t)"
    cols = "3" if dim is None else str(dim)
    if (
        arr.ndim != 2
        or arr.shape[0] == 0
        or arr.shape[1] == 0
        or (count is not None and arr.shape[0] != count)
        or (dim is not None and arr.shape[1] != dim)
    ):
        raise ArgumentError(
            name, f"shape {arr.shape}", f"an array of shape (K, {cols}) with {rows}"
        )
    return _check_finite(name, arr)


def _point(name: str, value: ArrayLike, dim: int) -> NDArray[np.float64]:
    """Return ``value`` as a finite point of shape ``(dim,)``."""
    arr = _as_array(name, value)
    if arr.shape != (dim,):
        raise ArgumentError(
            name, f"shape {arr.shape}", f"a point of shape ({dim},) like the trajectory rows"
        )
    return _check_finite(name, arr)


def _surface(
    x: NDArray[np.float64], obj: ArrayLike, target: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return the surface point and unit normal of the contact plane."""
    p = _point("obj", obj, x.shape[1])
    q = _point("target", target, x.shape[1])
    distance = float(np.linalg.norm(q - p))
    if distance <= MIN_DISTANCE:
        raise ArgumentError(
            "target", q.tolist(), "a point away from obj (obj → target sets the surface normal)"
        )
    return p, (q - p) / distance


def _contact(
    t: ArrayLike, x: ArrayLike, obj: ArrayLike, target: ArrayLike
) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """Return ``(t_c, t, x)``, validated; see :func:`contact_time` for ``t_c``."""
    tt = _times(t)
    xx = _trajectory("x", x, tt.size)
    p, n = _surface(xx, obj, target)
    return _first_crossing(tt, (xx - p) @ n, 0.0), tt, xx


def position_error_pct(x: ArrayLike, target: ArrayLike, start: ArrayLike | None = None) -> float:
    """Return the final fingertip position error relative to the travel distance [%].

    Definition: ``100 · ‖x[-1] − target‖ / ‖target − start‖``.

    Args:
        x: Fingertip positions, shape ``(K, 3)`` [m].
        target: Commanded final position, shape ``(3,)`` [m].
        start: Start position, shape ``(3,)`` [m]; defaults to ``x[0]``.

    Returns:
        The final position error [%] (≥ 0).

    Raises:
        ArgumentError: On bad shapes or non-finite values, or if ``target`` and
            ``start`` coincide (closer than :data:`MIN_DISTANCE`).
    """
    xx = _trajectory("x", x)
    goal = _point("target", target, xx.shape[1])
    origin = xx[0] if start is None else _point("start", start, xx.shape[1])
    travel = float(np.linalg.norm(goal - origin))
    if travel <= MIN_DISTANCE:
        raise ArgumentError(
            "target",
            goal.tolist(),
            f"a point away from start = {origin.tolist()} (the travel distance normalises "
            "the error)",
        )
    return 100.0 * float(np.linalg.norm(xx[-1] - goal)) / travel


def contact_time(t: ArrayLike, x: ArrayLike, obj: ArrayLike, target: ArrayLike) -> float:
    """Return the first time the fingertip reaches the object's surface plane [s].

    Definition: the first ``t`` with ``(x(t) − obj) · n ≥ 0``, where
    ``n = (target − obj) / ‖target − obj‖``, interpolated linearly between the
    last sample in front of the plane and the first one on or past it. It is an
    absolute time on the ``t`` axis (``t[0]`` if the first sample is already in
    contact), not a duration from ``t[0]``.

    Args:
        t: Sample times, shape ``(K,)``, strictly increasing [s].
        x: Fingertip positions, shape ``(K, 3)`` [m].
        obj: A point of the object's surface, shape ``(3,)`` [m].
        target: Commanded fingertip position, shape ``(3,)`` [m], on the far side
            of the surface (it sets the normal); must differ from ``obj``.

    Returns:
        The contact time [s], or ``math.inf`` if the fingertip never reaches the plane.

    Raises:
        ArgumentError: On bad shapes, non-finite values, non-increasing ``t`` or
            ``target == obj``.
    """
    return _contact(t, x, obj, target)[0]


def contact_speed(
    t: ArrayLike, x: ArrayLike, xdot: ArrayLike, obj: ArrayLike, target: ArrayLike
) -> float:
    """Return the fingertip speed at the contact time [m/s].

    Definition: ``‖ẋ(t_c)‖`` with ``t_c`` = :func:`contact_time`; each component
    of ``ẋ`` is interpolated linearly at ``t_c``.

    Args:
        t: Sample times, shape ``(K,)``, strictly increasing [s].
        x: Fingertip positions, shape ``(K, 3)`` [m].
        xdot: Fingertip velocities, shape ``(K, 3)`` [m/s].
        obj: A point of the object's surface, shape ``(3,)`` [m].
        target: Commanded fingertip position, shape ``(3,)`` [m]; must differ from ``obj``.

    Returns:
        The impact speed [m/s], or ``math.inf`` if there is no contact (the
        quantity does not exist).

    Raises:
        ArgumentError: As :func:`contact_time`, or if ``xdot`` has another shape than ``x``.
    """
    return _contact_speed(t, x, xdot, obj, target)[0]


def _contact_speed(
    t: ArrayLike, x: ArrayLike, xdot: ArrayLike, obj: ArrayLike, target: ArrayLike
) -> tuple[float, NDArray[np.float64]]:
    """Return ``(‖ẋ(t_c)‖, ẋ)``, validated; see :func:`contact_speed`."""
    t_c, tt, xx = _contact(t, x, obj, target)
    vel = _trajectory("xdot", xdot, tt.size, xx.shape[1])
    if math.isinf(t_c):
        return math.inf, vel
    v_c = [np.interp(t_c, tt, vel[:, i]) for i in range(vel.shape[1])]
    return float(np.linalg.norm(v_c)), vel


def velocity_error_pct(
    t: ArrayLike, x: ArrayLike, xdot: ArrayLike, obj: ArrayLike, target: ArrayLike
) -> float:
    """Return the impact speed relative to the peak speed of the approach [%].

    Definition: ``100 · ‖ẋ(t_c)‖ / max_k ‖ẋ[k]‖`` with ``t_c`` =
    :func:`contact_time` and ``ẋ(t_c)`` interpolated linearly (so the result is
    in ``[0, 100]``). 0 is a soft landing, 100 an impact at full speed.

    No contact: returns ``math.inf``. A run that never reaches the surface has
    failed the approach, and its impact speed does not exist; returning 0 would
    rank it as a perfect soft landing (an optimiser minimising this metric would
    learn to stop short of the object). ``inf`` marks it as a failure, consistent
    with :func:`contact_time`. If there is contact and the peak speed is 0 (the
    fingertip never moved and started in contact), the result is 0.0.

    Args:
        t: Sample times, shape ``(K,)``, strictly increasing [s].
        x: Fingertip positions, shape ``(K, 3)`` [m].
        xdot: Fingertip velocities, shape ``(K, 3)`` [m/s].
        obj: A point of the object's surface, shape ``(3,)`` [m].
        target: Commanded fingertip position, shape ``(3,)`` [m]; must differ from ``obj``.

    Returns:
        The velocity error [%] in ``[0, 100]``, or ``math.inf`` if there is no contact.

    Raises:
        ArgumentError: As :func:`contact_speed`.
    """
    speed, vel = _contact_speed(t, x, xdot, obj, target)
    if math.isinf(speed):
        return math.inf
    peak = float(np.max(np.linalg.norm(vel, axis=1)))
    if peak == 0.0:
        return 0.0
    return 100.0 * speed / peak


def force_overshoot_pct(
    t: ArrayLike,
    f: ArrayLike,
    final: float | None = None,
    *,
    window: float = DEFAULT_STEADY_STATE_WINDOW,
    atol: float = FORCE_ATOL,
) -> float:
    """Return the overshoot of the contact-force magnitude over its final value [%].

    Definition: ``100 · max(0, max_k ‖f[k]‖ − f_final) / f_final``, where
    ``f_final`` is ``final`` if given, else the mean of ``‖f[k]‖`` over the last
    ``window`` fraction of the time span (as :func:`steady_state_error`; with
    uniform sampling, the last 5 % of the samples).

    Zero final force (``f_final ≤ atol``): 0.0 if the peak is also ``≤ atol``
    (no force at all), else ``math.inf`` (any bump over a zero final force).

    Args:
        t: Sample times, shape ``(K,)``, strictly increasing [s].
        f: Contact forces, shape ``(K, 3)`` [N] (or ``(K,)`` for a scalar force,
            whose magnitude is ``|f|``).
        final: Final force magnitude [N], ≥ 0; defaults to the tail mean.
        window: Fraction of the time span averaged for ``f_final``, in ``(0, 1]``.
        atol: Magnitude below which a force counts as zero [N], ≥ 0.

    Returns:
        The force overshoot [%] (≥ 0), or ``math.inf`` as described above.

    Raises:
        ArgumentError: On bad shapes, non-finite values, non-increasing ``t``, a
            negative ``final`` or ``atol``, or ``window`` outside ``(0, 1]``.
    """
    tt = _times(t)
    ff = _as_array("f", f)
    if ff.ndim not in (1, 2) or ff.shape[0] != tt.size or (ff.ndim == 2 and ff.shape[1] == 0):
        raise ArgumentError(
            "f", f"shape {ff.shape}", f"an array of shape ({tt.size}, 3) or ({tt.size},)"
        )
    _check_finite("f", ff)
    magnitude = np.abs(ff) if ff.ndim == 1 else np.linalg.norm(ff, axis=1)
    tail = _tail(tt, _window(window))
    zero = _scalar("atol", atol)
    if zero < 0.0:
        raise ArgumentError("atol", atol, "a non-negative force [N]")
    if final is None:
        level = float(np.mean(magnitude[tail]))
    else:
        level = _scalar("final", final)
        if level < 0.0:
            raise ArgumentError("final", final, "a non-negative force magnitude [N]")
    peak = float(np.max(magnitude))
    if level <= zero:
        return 0.0 if peak <= zero else math.inf
    return 100.0 * max(0.0, peak - level) / level


def _pair(
    names: tuple[str, str], a: ArrayLike, b: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return two finite, non-empty arrays of the same shape."""
    aa = _as_array(names[0], a)
    bb = _as_array(names[1], b)
    if aa.size == 0:
        raise ArgumentError(names[0], f"shape {aa.shape}", "a non-empty array")
    if bb.shape != aa.shape:
        raise ArgumentError(names[1], f"shape {bb.shape}", f"the shape of {names[0]}, {aa.shape}")
    return _check_finite(names[0], aa), _check_finite(names[1], bb)


def max_deviation(x: ArrayLike, x_ref: ArrayLike) -> float:
    """Return the largest distance between a trajectory and its reference [m].

    Definition: ``max_k ‖x[k] − x_ref[k]‖`` over the samples (Euclidean norm of
    each row), e.g. for robustness tests against a nominal run.

    Args:
        x: Positions, shape ``(K, 3)`` [m] (``(K,)`` for scalar samples).
        x_ref: Reference positions, same shape as ``x`` [m].

    Returns:
        The maximum deviation [m] (≥ 0).

    Raises:
        ArgumentError: If the arrays are empty, not finite, of different shapes or
            not 1-D or 2-D.
    """
    xx, rr = _pair(("x", "x_ref"), x, x_ref)
    if xx.ndim not in (1, 2):
        raise ArgumentError("x", f"shape {xx.shape}", "an array of shape (K, 3) or (K,)")
    diff = xx - rr
    dist = np.abs(diff) if diff.ndim == 1 else np.linalg.norm(diff, axis=1)
    return float(np.max(dist))


def max_abs_error(y: ArrayLike, y_ref: ArrayLike) -> float:
    """Return the largest absolute element-wise error ``max |y − y_ref|``.

    Args:
        y: Values, any shape with at least one element [any unit].
        y_ref: Reference values, same shape as ``y`` [unit of ``y``].

    Returns:
        The maximum absolute error [unit of ``y``] (≥ 0).

    Raises:
        ArgumentError: If the arrays are empty, not finite or of different shapes.
    """
    yy, rr = _pair(("y", "y_ref"), y, y_ref)
    return float(np.max(np.abs(yy - rr)))


__all__ = [
    "FORCE_ATOL",
    "MIN_DISTANCE",
    "contact_speed",
    "contact_time",
    "force_overshoot_pct",
    "max_abs_error",
    "max_deviation",
    "position_error_pct",
    "velocity_error_pct",
]
