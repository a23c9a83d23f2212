r"""The inscribed friction pyramid, in a contact frame (t1, t2, n).

The Coulomb cone is :math:`\|f_t\| \le \mu f_n`. Its inscribed pyramid with
:math:`k` facets has its :math:`k` edges on the cone,

.. math::

    e_j = (\mu \cos\theta_j,\ \mu \sin\theta_j,\ 1), \qquad
    \theta_j = 2\pi j / k, \quad j = 0, \dots, k - 1,

and facet :math:`j` (between edges :math:`j` and :math:`j + 1`) is the
half-space

.. math::

    \cos\varphi_j f_{t1} + \sin\varphi_j f_{t2} \le \mu \cos(\pi / k)\, f_n,
    \qquad \varphi_j = \theta_j + \pi / k.

Every force inside the pyramid is inside the cone (the pyramid is the convex
hull of rays on the cone), so forces that satisfy it never slip: the pyramid is
conservative. It contains the cone of the smaller coefficient
:math:`\mu \cos(\pi / k)` (the distance from the axis to a facet), so it loses
at most a factor :math:`\cos(\pi/k)` of friction: 29 % for 4 facets, 7.6 % for
8, 1.9 % for 16.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def pyramid_facets(friction: float, facets: int) -> NDArray:
    """Facet rows ``A`` of the inscribed pyramid: ``A @ (f_t1, f_t2, f_n) <= 0``.

    Args:
        friction: Coefficient of friction mu (≥ 0).
        facets: Number k of facets (≥ 3).

    Returns:
        (k, 3) rows ``(cos phi_j, sin phi_j, -mu cos(pi/k))``.
    """
    phi = 2.0 * np.pi * np.arange(facets) / facets + np.pi / facets
    rows = np.empty((facets, 3))
    rows[:, 0] = np.cos(phi)
    rows[:, 1] = np.sin(phi)
    rows[:, 2] = -friction * np.cos(np.pi / facets)
    return rows


def pyramid_edges(friction: float, facets: int) -> NDArray:
    """Edges of the inscribed pyramid, scaled to unit normal component.

    Args:
        friction: Coefficient of friction mu (≥ 0).
        facets: Number k of edges (≥ 3).

    Returns:
        (k, 3) edges ``(mu cos theta_j, mu sin theta_j, 1)`` in the contact
        frame (t1, t2, n).
    """
    theta = 2.0 * np.pi * np.arange(facets) / facets
    edges = np.ones((facets, 3))
    edges[:, 0] = friction * np.cos(theta)
    edges[:, 1] = friction * np.sin(theta)
    return edges


__all__ = ["pyramid_edges", "pyramid_facets"]
