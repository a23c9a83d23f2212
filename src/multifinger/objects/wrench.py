"""Wrench of point forces about a centre of mass."""

from __future__ import annotations

import numpy as np


def point_wrench(
    point: np.ndarray, force: np.ndarray, com: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    r"""Resultant force and torque about ``com`` of forces applied at points.

    :math:`F = \sum_i f_i`, :math:`\tau = \sum_i (x_i - c) \times f_i`.

    Args:
        point: Application points, (3,) or (M, 3) [m].
        force: Forces, same shape [N].
        com: Centre of mass, (3,) [m].

    Returns:
        ``(force (3,) [N], torque (3,) [N m])``, world axes, ready for
        :meth:`~multifinger.objects.ObjectScene.step`.
    """
    f = np.atleast_2d(np.asarray(force, dtype=float))
    lever = np.atleast_2d(np.asarray(point, dtype=float)) - np.asarray(com, dtype=float)
    return f.sum(axis=0), np.cross(lever, f).sum(axis=0)


__all__ = ["point_wrench"]
