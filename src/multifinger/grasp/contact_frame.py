r"""Contact frames: a rotation per contact with columns (t1, t2, n).

The frame of a contact with unit normal :math:`n = (x, y, z)` is the rotation
of smallest angle that takes the hand frame's :math:`e_z` onto :math:`n`
(Rodrigues' formula about :math:`e_z \times n`):

.. math::

    R = \begin{pmatrix}
        1 - a x^2 & -a x y    & x \\
        -a x y    & 1 - a y^2 & y \\
        -x        & -y        & z
    \end{pmatrix}, \qquad a = \frac{1}{1 + z} = \frac{1 - z}{x^2 + y^2}.

It is a smooth function of :math:`n` everywhere except at :math:`n = -e_z`
(no tangent field on the sphere is smooth everywhere), so a normal that moves
slowly gives tangents that move slowly: the friction pyramid does not jump from
one control step to the next. The two expressions of :math:`a` are equal on the
unit sphere; the first is used for :math:`z \ge 0` and the second, which does
not lose digits near the pole, for :math:`z < 0`. At the pole itself the frame
is the limit reached along the :math:`\pm y` axis,
:math:`(t_1, t_2, n) = (e_x, -e_y, -e_z)`; so is it within :data:`POLE_S` of
the pole (:math:`x^2 + y^2 <` ``POLE_S``, :math:`z < 0`), where :math:`a`
would overflow (:math:`x^2 + y^2 = 2.4 \cdot 10^{-310}` gives
:math:`a = \infty` and NaN tangents).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multifinger.grasp import _validation as check

#: Normals with :math:`z < 0` and :math:`x^2 + y^2` below this take the pole's
#: frame: :math:`a = (1 - z)/(x^2 + y^2)` stays below 2e290, far from overflow.
POLE_S = 1e-290


def frames_of_unit_normals(n: NDArray) -> NDArray:
    """:func:`contact_frames` for normals already of unit length (no checks)."""
    x, y, z = n[:, 0], n[:, 1], n[:, 2]
    s = x * x + y * y
    north = z >= 0.0
    denominator = np.where(north, 1.0 + z, s)
    numerator = np.where(north, 1.0, 1.0 - z)
    pole = denominator < POLE_S  # only at and next to n = -e_z (1 + z >= 1 in the north)
    a = numerator / np.where(pole, 1.0, denominator)
    a[pole] = 0.0
    frames = np.empty((n.shape[0], 3, 3))
    axy = -a * x * y
    frames[:, 0, 0] = 1.0 - a * x * x
    frames[:, 1, 0] = axy
    frames[:, 2, 0] = -x
    frames[:, 0, 1] = axy
    frames[:, 1, 1] = 1.0 - a * y * y
    frames[:, 2, 1] = -y
    frames[:, :, 2] = n
    if pole.any():  # the tangents of the pole's frame; the normal stays the given one
        frames[pole, :, 0] = (1.0, 0.0, 0.0)
        frames[pole, :, 1] = (0.0, -1.0, 0.0)
    return frames


def contact_frames(normals: ArrayLike) -> NDArray:
    """Rotation of each contact frame, columns (t1, t2, n), in the hand base frame.

    Args:
        normals: (N, 3) contact normals pointing into the object; any nonzero
            length (they are normalised here).

    Returns:
        (N, 3, 3) rotations ``R`` with ``R[i] @ (f_t1, f_t2, f_n)`` the force of
        contact ``i`` in the hand base frame: columns tangent 1, tangent 2 and
        the unit normal. Deterministic and smooth in the normal except at
        ``n = (0, 0, -1)``; see the module docstring for the formula.

    Raises:
        ArgumentError: ``normals`` has the wrong shape, holds NaN/inf or a
            zero-length row.
    """
    return frames_of_unit_normals(check.unit_normals(normals))


__all__ = ["contact_frames"]
