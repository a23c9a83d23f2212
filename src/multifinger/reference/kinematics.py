"""Forward and inverse kinematics of the paper's two planar 3R fingers (Section 2.2).

Hand-base frame: finger 1's MCP joint is at ``(L0/2, h, -b/2)`` and the finger
points along ``+x``; finger 2's MCP joint is at ``(-L0/2, h, -b/2)`` and the finger
is mirrored (points along ``-x``). Both fingers flex towards ``+y`` for positive
joint angles and stay in the plane ``z = -b/2``.

Each finger's *own* frame has its origin at the MCP joint, ``x`` along the
stretched finger and ``y`` the flexion direction; :func:`solve_planar_3r` works in
that frame, :func:`inverse_kinematics` converts hand-base targets to it.

Corrections to the paper (see ``docs/errata.md``):
    * The rotation block of eq. (3) is copied from eq. (2); :func:`fingertip_transform`
      returns finger 2's actual tip orientation.
    * Eqs. (4)–(5) solve a two-link problem for the *wrist* (DIP) point relative
      to the MCP joint, not for the fingertip in hand coordinates, and use
      ``arctan(y/x)`` where ``atan2`` is needed. :func:`paper_ik_printed` keeps the
      printed form only to demonstrate this.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multifinger.exceptions import SpecError, UnreachableTargetError
from multifinger.reference.appendix_a import (
    PAPER_FINGER,
    PAPER_PALM_HEIGHT,
    PAPER_PALM_LENGTH,
    PAPER_PALM_WIDTH,
    PlanarFingerParams,
    _positive_triple,
    _scalar,
    _vector,
)

Elbow = Literal["down", "up"]
"""IK branch: ``"down"`` is ``θ2 ≥ 0`` (normal flexion, eq. (4)), ``"up"`` is ``θ2 ≤ 0``."""

_ELBOWS: tuple[str, ...] = ("down", "up")
_BOUNDARY_RTOL = 1e-12  # tolerance on |cos θ2| ≤ 1 at the edge of the workspace
_PLANE_TOL = 1e-9  # [m] allowed distance of an IK target from the finger plane
_PHI_SCAN_STEPS = 7200  # 0.05° grid for reachable_phi_intervals
_BISECTION_STEPS = 60


def _check_finger(finger: int) -> int:
    """Return ``finger`` if it is 1 or 2, else raise :class:`SpecError`."""
    if isinstance(finger, bool) or finger not in (1, 2):
        raise SpecError("finger", finger, "1 (base at x = +L0/2) or 2 (base at x = -L0/2)")
    return int(finger)


def _check_elbow(elbow: str) -> str:
    """Return ``elbow`` if it is a valid :data:`Elbow`, else raise :class:`SpecError`."""
    if not isinstance(elbow, str) or elbow not in _ELBOWS:
        raise SpecError("elbow", elbow, "one of 'down' (θ2 ≥ 0, normal flexion) or 'up' (θ2 ≤ 0)")
    return elbow


def fingertip_transform(
    q: ArrayLike,
    finger: int,
    params: PlanarFingerParams = PAPER_FINGER,
    palm_length: float = PAPER_PALM_LENGTH,
    palm_height: float = PAPER_PALM_HEIGHT,
    palm_width: float = PAPER_PALM_WIDTH,
) -> NDArray[np.float64]:
    """Return the fingertip pose ``T_tip^hb`` in the hand-base frame, eqs. (2) and (3).

    The position column is exactly eq. (2) (finger 1) or eq. (3) (finger 2).

    Finger 1's rotation block is eq. (2), ``R_z(θ1 + θ2 + θ3)``. Eq. (3) prints
    the same block for finger 2, which is not finger 2's orientation (errata).
    Here finger 2's base frame is finger 1's rotated by π about the ``y`` axis
    (local ``x → −x``, local ``z → −z``, so its joint axes point along ``−z``),
    giving ``R_y(π) R_z(θ123) = [[−c123, s123, 0], [s123, c123, 0], [0, 0, −1]]``:
    the tip's ``x`` axis points along the distal phalanx, as for finger 1.

    Args:
        q: Joint angles ``(θ1, θ2, θ3)`` [rad] of that finger.
        finger: 1 or 2.
        params: Finger parameters (only the lengths are used).
        palm_length: Palm length ``L0`` [m].
        palm_height: Palm height ``h`` [m].
        palm_width: Palm width ``b`` [m].

    Returns:
        The 4×4 homogeneous transform (rotation orthonormal, determinant +1).

    Raises:
        SpecError: If ``finger`` is not 1 or 2, or an input is not finite.
        ShapeError: If ``q`` is not a 3-vector.
    """
    q = _vector("q", q, 3)
    finger = _check_finger(finger)
    L0 = _scalar("palm_length", palm_length)
    h = _scalar("palm_height", palm_height)
    b = _scalar("palm_width", palm_width)
    L1, L2, L3 = params.lengths
    t1, t12, t123 = q[0], q[0] + q[1], q[0] + q[1] + q[2]
    c123, s123 = math.cos(t123), math.sin(t123)
    reach_x = L1 * math.cos(t1) + L2 * math.cos(t12) + L3 * c123
    reach_y = L1 * math.sin(t1) + L2 * math.sin(t12) + L3 * s123

    T = np.eye(4)
    if finger == 1:
        T[:3, :3] = [[c123, -s123, 0.0], [s123, c123, 0.0], [0.0, 0.0, 1.0]]
        T[:3, 3] = [L0 / 2 + reach_x, h + reach_y, -b / 2]
    else:
        T[:3, :3] = [[-c123, s123, 0.0], [s123, c123, 0.0], [0.0, 0.0, -1.0]]
        T[:3, 3] = [-L0 / 2 - reach_x, h + reach_y, -b / 2]
    return T


def fingertip_jacobian(
    q: ArrayLike, finger: int, params: PlanarFingerParams = PAPER_FINGER
) -> NDArray[np.float64]:
    """Return the fingertip linear-velocity Jacobian, eq. (7) (finger 1) or (8) (finger 2).

    ``ṗ_tip = J q̇`` with ``p_tip`` in hand-base axes. The third row is zero (the
    finger is planar), so ``J`` has rank ≤ 2: use only ``Jᵀ`` (forces to torques).
    At ``q = 0`` the finger is stretched and ``J`` has rank 1.

    Args:
        q: Joint angles ``(θ1, θ2, θ3)`` [rad].
        finger: 1 or 2.
        params: Finger parameters (only the lengths are used).

    Returns:
        The 3×3 Jacobian [m/rad].

    Raises:
        SpecError: If ``finger`` is not 1 or 2, or ``q`` is not finite.
        ShapeError: If ``q`` is not a 3-vector.
    """
    q = _vector("q", q, 3)
    finger = _check_finger(finger)
    L1, L2, L3 = params.lengths
    t1, t12, t123 = q[0], q[0] + q[1], q[0] + q[1] + q[2]
    s1, s12, s123 = math.sin(t1), math.sin(t12), math.sin(t123)
    c1, c12, c123 = math.cos(t1), math.cos(t12), math.cos(t123)
    row_s = [L1 * s1 + L2 * s12 + L3 * s123, L2 * s12 + L3 * s123, L3 * s123]
    row_c = [L1 * c1 + L2 * c12 + L3 * c123, L2 * c12 + L3 * c123, L3 * c123]
    sign = -1.0 if finger == 1 else 1.0
    return np.array([[sign * v for v in row_s], row_c, [0.0, 0.0, 0.0]])


def _cos_theta2(
    x: float, y: float, lengths: tuple[float, float, float], phi: ArrayLike
) -> NDArray[np.float64]:
    """Return ``cos θ2`` needed to put the tip at ``(x, y)`` with distal angle ``phi``."""
    L1, L2, L3 = lengths
    wx = x - L3 * np.cos(phi)
    wy = y - L3 * np.sin(phi)
    return (wx * wx + wy * wy - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)


def _is_reachable(cos_theta2: ArrayLike) -> NDArray[np.bool_]:
    """Return whether ``|cos θ2| ≤ 1`` within the boundary tolerance."""
    return np.abs(cos_theta2) <= 1.0 + _BOUNDARY_RTOL


def reachable_phi_intervals(
    x: float, y: float, lengths: tuple[float, float, float]
) -> list[tuple[float, float]]:
    """Return the distal-phalanx angles ``φ`` for which a tip point is reachable.

    The tip ``(x, y)`` is in the finger's own frame (see :func:`solve_planar_3r`).
    For a given ``φ`` the wrist point ``(x, y) − L3 (cos φ, sin φ)`` must lie in the
    annulus ``|L1 − L2| ≤ r ≤ L1 + L2``. The set of such ``φ`` is found by a scan
    on a 0.05° grid over ``[−π, π]`` whose edges are refined by bisection to
    machine precision; the returned end points are themselves reachable. An arc
    that crosses ±180° is returned as two intervals, one ending at ``π`` and one
    starting at ``−π``. An arc narrower than the grid step may be missed.

    Args:
        x: Tip x coordinate in the finger frame [m].
        y: Tip y coordinate in the finger frame [m].
        lengths: Phalanx lengths ``(L1, L2, L3)`` [m].

    Returns:
        Sorted, disjoint intervals ``(φ_min, φ_max)`` [rad]; empty if no ``φ``
        reaches the point.

    Raises:
        SpecError: If an input is not finite or a length is not positive.
    """
    x = _scalar("x", x)
    y = _scalar("y", y)
    lengths = _positive_triple("lengths", lengths, "lengths [m]")

    def ok(phi: float) -> bool:
        return bool(_is_reachable(_cos_theta2(x, y, lengths, phi)))

    def edge(bad: float, good: float) -> float:
        for _ in range(_BISECTION_STEPS):
            mid = 0.5 * (bad + good)
            if ok(mid):
                good = mid
            else:
                bad = mid
        return good

    phis = np.linspace(-math.pi, math.pi, _PHI_SCAN_STEPS + 1)
    mask = _is_reachable(_cos_theta2(x, y, lengths, phis))
    last = len(phis) - 1
    intervals: list[tuple[float, float]] = []
    k = 0
    while k <= last:
        if not mask[k]:
            k += 1
            continue
        start = k
        while k < last and mask[k + 1]:
            k += 1
        lo = -math.pi if start == 0 else edge(float(phis[start - 1]), float(phis[start]))
        hi = math.pi if k == last else edge(float(phis[k + 1]), float(phis[k]))
        intervals.append((lo, hi))
        k += 1
    return intervals


def _format_phi_intervals(intervals: list[tuple[float, float]]) -> str:
    """Return the intervals in degrees, e.g. ``"φ ∈ [2.30°, 65.44°]"``, or ``"no φ"``."""
    if not intervals:
        return "no φ in [−180°, 180°] makes it reachable"
    parts = [f"[{math.degrees(lo):.2f}°, {math.degrees(hi):.2f}°]" for lo, hi in intervals]
    return "it is reachable for φ ∈ " + " ∪ ".join(parts)


def solve_planar_3r(
    x: float,
    y: float,
    lengths: tuple[float, float, float],
    phi: float,
    elbow: Elbow = "down",
) -> NDArray[np.float64]:
    """Solve the planar 3R inverse kinematics for a tip point and distal angle.

    Frame: the MCP joint at the origin, the finger along ``+x`` at ``q = 0``,
    flexion positive towards ``+y``. With ``φ = θ1 + θ2 + θ3`` the absolute angle
    of the distal phalanx, the wrist (DIP) point is ``w = tip − L3 (cos φ, sin φ)``
    and the errata's form of eqs. (4)–(6) gives::

        θ2 = ±acos((r² − L1² − L2²) / (2 L1 L2)),   r = |w|
        θ1 = atan2(wy, wx) − atan2(L2 sin θ2, L1 + L2 cos θ2)
        θ3 = φ − θ1 − θ2

    ``θ1`` is wrapped to ``(−π, π]``; ``θ3`` is not wrapped, so ``θ1 + θ2 + θ3``
    equals ``phi`` as given. Within a relative tolerance of 1e-12 at the workspace
    boundary the acos argument is clipped; the result is never NaN.

    Args:
        x: Tip x coordinate in the finger frame [m].
        y: Tip y coordinate in the finger frame [m].
        lengths: Phalanx lengths ``(L1, L2, L3)`` [m].
        phi: Absolute distal-phalanx angle ``φ`` [rad].
        elbow: ``"down"`` for ``θ2 ∈ [0, π]`` (normal flexion, eq. (4)), ``"up"``
            for ``θ2 ∈ [−π, 0]``.

    Returns:
        Joint angles ``(θ1, θ2, θ3)`` [rad].

    Raises:
        SpecError: If ``elbow`` is invalid, an input is not finite or a length is
            not positive.
        UnreachableTargetError: If the wrist point is outside the annulus
            ``|L1 − L2| ≤ r ≤ L1 + L2``; the message gives the distance, the
            annulus and the interval(s) of ``φ`` that would reach the target.
    """
    elbow = _check_elbow(elbow)
    x = _scalar("x", x)
    y = _scalar("y", y)
    phi = _scalar("phi", phi)
    lengths = _positive_triple("lengths", lengths, "lengths [m]")
    L1, L2, L3 = lengths

    cos_t2 = float(_cos_theta2(x, y, lengths, phi))
    if not _is_reachable(cos_t2):
        wx, wy = x - L3 * math.cos(phi), y - L3 * math.sin(phi)
        r = math.hypot(wx, wy)
        reason = (
            f"with φ = {math.degrees(phi):.2f}° the wrist (DIP) point ({wx:.6g}, {wy:.6g}) m "
            f"is at r = {r:.6g} m from the MCP joint, outside the reachable annulus "
            f"|L1 − L2| ≤ r ≤ L1 + L2 = [{abs(L1 - L2):.6g}, {L1 + L2:.6g}] m; "
            + _format_phi_intervals(reachable_phi_intervals(x, y, lengths))
        )
        raise UnreachableTargetError((x, y), reason)

    theta2 = math.acos(min(1.0, max(-1.0, cos_t2)))
    if elbow == "up":
        theta2 = -theta2
    wx, wy = x - L3 * math.cos(phi), y - L3 * math.sin(phi)
    theta1 = math.atan2(wy, wx) - math.atan2(L2 * math.sin(theta2), L1 + L2 * math.cos(theta2))
    theta1 = math.pi - (math.pi - theta1) % (2.0 * math.pi)  # wrap to (−π, π]
    theta3 = phi - theta1 - theta2
    return np.array([theta1, theta2, theta3])


def inverse_kinematics(
    tip: ArrayLike,
    finger: int,
    phi: float,
    elbow: Elbow = "down",
    params: PlanarFingerParams = PAPER_FINGER,
    palm_length: float = PAPER_PALM_LENGTH,
    palm_height: float = PAPER_PALM_HEIGHT,
    palm_width: float = PAPER_PALM_WIDTH,
) -> NDArray[np.float64]:
    """Return the joint angles that put a fingertip at a hand-base position.

    This is eqs. (4)–(6) used correctly: the MCP position (``(L0/2, h)`` for
    finger 1, ``(−L0/2, h)`` for finger 2) is subtracted, finger 2's ``x`` is
    mirrored, and :func:`solve_planar_3r` solves for the wrist point.

    Args:
        tip: Target fingertip position ``(x, y, z)`` [m] in the hand-base frame.
        finger: 1 or 2.
        phi: Absolute distal-phalanx angle ``φ = θ1 + θ2 + θ3`` [rad] (the paper's
            ``φ_ie``), measured in the finger's own frame.
        elbow: IK branch, see :func:`solve_planar_3r`.
        params: Finger parameters (only the lengths are used).
        palm_length: Palm length ``L0`` [m].
        palm_height: Palm height ``h`` [m].
        palm_width: Palm width ``b`` [m].

    Returns:
        Joint angles ``(θ1, θ2, θ3)`` [rad] of that finger.

    Raises:
        UnreachableTargetError: If ``z`` differs from ``−b/2`` by more than 1e-9 m
            (the finger is planar) or the point is out of reach for this ``φ``.
        SpecError: If ``finger`` or ``elbow`` is invalid or an input is not finite.
        ShapeError: If ``tip`` is not a 3-vector.
    """
    tip_arr = _vector("tip", tip, 3)
    finger = _check_finger(finger)
    elbow = _check_elbow(elbow)
    phi = _scalar("phi", phi)
    L0 = _scalar("palm_length", palm_length)
    h = _scalar("palm_height", palm_height)
    b = _scalar("palm_width", palm_width)
    target = tuple(float(v) for v in tip_arr)

    if abs(tip_arr[2] + b / 2) > _PLANE_TOL:
        raise UnreachableTargetError(
            target,
            f"finger {finger} is planar: its tip stays at z = −b/2 = {-b / 2:.6g} m, "
            f"but z = {tip_arr[2]:.6g} m",
        )
    if finger == 1:
        x_local = tip_arr[0] - L0 / 2
    else:
        x_local = -(tip_arr[0] + L0 / 2)
    y_local = tip_arr[1] - h
    try:
        return solve_planar_3r(x_local, y_local, params.lengths, phi, elbow)
    except UnreachableTargetError as exc:
        raise UnreachableTargetError(
            target,
            f"in finger {finger}'s frame the tip is ({x_local:.6g}, {y_local:.6g}) m; "
            + exc.reason,
        ) from exc


def paper_ik_printed(
    tip_xy: ArrayLike, params: PlanarFingerParams = PAPER_FINGER
) -> NDArray[np.float64]:
    """Evaluate eqs. (4) and (5) literally as printed. Do not use.

    ``θ2 = π − acos((L1² + L2² − x² − y²) / (2 L1 L2))`` and
    ``θ1 = arctan(y/x) − acos((x² + y² + L1² − L2²) / (2 L1 √(x² + y²)))``.
    Applied to a raw fingertip position (as the text suggests) the acos arguments
    leave ``[−1, 1]`` and the result is NaN; ``arctan(y/x)`` is off by π for
    ``x < 0``. Only correct for the wrist point relative to the MCP joint with
    ``x > 0``. Kept so tests can demonstrate the errata; use
    :func:`inverse_kinematics` instead.

    Args:
        tip_xy: The point ``(x, y)`` [m] the printed formulas are applied to.
        params: Finger parameters (only ``L1`` and ``L2`` are used).

    Returns:
        ``(θ1, θ2)`` [rad], possibly NaN.
    """
    x, y = _vector("tip_xy", tip_xy, 2)
    L1, L2, _ = params.lengths
    r2 = x * x + y * y
    with np.errstate(invalid="ignore", divide="ignore"):
        theta2 = np.pi - np.arccos((L1**2 + L2**2 - r2) / (2 * L1 * L2))
        theta1 = np.arctan(np.float64(y) / np.float64(x)) - np.arccos(
            (r2 + L1**2 - L2**2) / (2 * L1 * np.sqrt(r2))
        )
    return np.array([theta1, theta2], dtype=float)


__all__ = [
    "Elbow",
    "fingertip_jacobian",
    "fingertip_transform",
    "inverse_kinematics",
    "paper_ik_printed",
    "reachable_phi_intervals",
    "solve_planar_3r",
]
