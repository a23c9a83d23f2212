r"""The grasp matrix: contact forces to the wrench they exert on the object.

For contact points :math:`p_i` and a reference point :math:`c`,

.. math::

    G = \begin{pmatrix} I_3 & \cdots & I_3 \\
        [p_1 - c]_\times & \cdots & [p_N - c]_\times \end{pmatrix}
    \in \mathbb{R}^{6 \times 3N}, \qquad
    G f = \begin{pmatrix} \sum_i f_i \\ \sum_i (p_i - c) \times f_i \end{pmatrix},

the total force [N] and the torque about :math:`c` [N m] that the fingertip
forces :math:`f_i` (hard-finger contacts: forces only) exert on the object.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multifinger.exceptions import ArgumentError
from multifinger.grasp import _validation as check
from multifinger.grasp.contact_frame import POLE_S


def grasp_matrix_of(points: NDArray, center: NDArray) -> NDArray:
    """:func:`grasp_matrix` for checked (N, 3) points and a 3-vector center."""
    r = points - center
    n = r.shape[0]
    g = np.zeros((6, 3 * n))
    for axis in range(3):
        g[axis, axis::3] = 1.0
    # [r]x columns: e_x -> (0, rz, -ry), e_y -> (-rz, 0, rx), e_z -> (ry, -rx, 0)
    g[4, 0::3] = r[:, 2]
    g[5, 0::3] = -r[:, 1]
    g[3, 1::3] = -r[:, 2]
    g[5, 1::3] = r[:, 0]
    g[3, 2::3] = r[:, 1]
    g[4, 2::3] = -r[:, 0]
    return g


def grasp_matrix(points: ArrayLike, center: ArrayLike | None = None) -> NDArray:
    """Grasp matrix G with ``G @ f.ravel()`` = wrench on the object.

    Args:
        points: (N, 3) contact points in the hand base frame [m].
        center: Point the torque is taken about [m]; None is the origin.

    Returns:
        (6, 3N) matrix: rows force (3) [N] and torque about ``center`` (3)
        [N m]; columns the x, y, z force components of contact 0, 1, ...

    Raises:
        ArgumentError: Wrong shapes or non-finite values.
    """
    return grasp_matrix_of(check.vectors(points, "points", unit=" [m]"), check.point(center))


__all__ = ["grasp_matrix"]


def grasp_matrix_in_frames(
    points: list[list[float]],
    normals: list[list[float]],
    center: tuple[float, float, float],
    torsion: bool = False,
) -> tuple[NDArray, float]:
    """``G @ blockdiag(R_i)``: the grasp matrix acting on forces in contact frames.

    A plain-Python kernel (for N <= ~10 it is several times faster than the
    equivalent dozen numpy calls): it normalises the normals, builds the frames
    of :mod:`multifinger.grasp.contact_frame` and the columns of ``G R``.
    Column ``3 i + b`` maps component ``b`` (t1, t2, n) of contact ``i``'s force
    to the wrench; rows 0-2 of columns ``3 i .. 3 i + 2`` are ``R_i`` itself.
    With ``torsion`` (soft-finger contacts) each contact has a fourth column,
    ``4 i + 3``: the moment about its normal, ``(0, n_i)``, and the others are
    ``4 i + b``.

    Args:
        points: N contact points as lists [m] (``ndarray.tolist()``).
        normals: N normals as lists, any nonzero length.
        center: Torque reference point [m].
        torsion: Add each contact's moment column (soft fingers).

    Returns:
        The (6, 3N) matrix ((6, 4N) with ``torsion``) and the sum of every
        input value (the caller tests it for NaN/inf once instead of testing
        each array).

    Raises:
        ArgumentError: A normal is shorter than the minimum length.
    """
    cx, cy, cz = center
    columns: list[float] = []  # E column by column: (force (3), torque (3)) per component
    total = cx + cy + cz
    for i, ((px, py, pz), (x, y, z)) in enumerate(zip(points, normals)):
        length = math.sqrt(x * x + y * y + z * z)
        total += px + py + pz + length
        if length < check.MIN_NORMAL_LENGTH:  # False for NaN: the caller reports it
            raise ArgumentError(
                f"normals[{i}]",
                [x, y, z],
                f"a nonzero vector (length >= {check.MIN_NORMAL_LENGTH:g}) "
                "pointing into the object",
            )
        x, y, z = x / length, y / length, z / length
        s = x * x + y * y
        if z >= 0.0 or s >= POLE_S:
            a = 1.0 / (1.0 + z) if z >= 0.0 else (1.0 - z) / s
            axy = -a * x * y
            ux, uy, uz = 1.0 - a * x * x, axy, -x
            vx, vy, vz = axy, 1.0 - a * y * y, -y
        else:  # n = -e_z (or within POLE_S of it): the limit along +-y (see contact_frame)
            ux, uy, uz, vx, vy, vz = 1.0, 0.0, 0.0, 0.0, -1.0, 0.0
        rx, ry, rz = px - cx, py - cy, pz - cz
        columns += (
            ux, uy, uz, ry * uz - rz * uy, rz * ux - rx * uz, rx * uy - ry * ux,
            vx, vy, vz, ry * vz - rz * vy, rz * vx - rx * vz, rx * vy - ry * vx,
            x, y, z, ry * z - rz * y, rz * x - rx * z, rx * y - ry * x,
        )  # fmt: skip
        if torsion:
            columns += (0.0, 0.0, 0.0, x, y, z)
    return np.array(columns).reshape(-1, 6).T, total
