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

**Soft-finger contacts** (a contact patch that also resists a moment
:math:`m` about the normal) use the linear soft-finger cone of the grasp
literature (Kao, Lynch and Burdick, *Contact modeling and manipulation*, the
Springer Handbook of Robotics),

.. math::

    \frac{\|f_t\|}{\mu} + \frac{|m|}{\mu_t} \le f_n,

with :math:`\mu_t` [m] the torsional friction coefficient (the largest moment
per newton of normal force). It lies inside the elliptic cone
:math:`\|f_t\|^2/\mu^2 + m^2/\mu_t^2 \le f_n^2` (the ellipsoidal limit surface
the plant uses), so forces inside it never slip. It is linearised as the point
pyramid is: the inscribed bipyramid over the k-gon, edges
:math:`(\mu\cos\theta_j, \mu\sin\theta_j, 1, 0)` and :math:`(0, 0, 1, \pm\mu_t)`,
with the :math:`2k` facets

.. math::

    \frac{\cos\varphi_j f_{t1} + \sin\varphi_j f_{t2}}{\mu\cos(\pi/k)}
    \pm \frac{m}{\mu_t} \le f_n .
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


def soft_finger_facets(friction: float, torsion: float, facets: int) -> NDArray:
    r"""Facet rows ``A`` of the linearised soft-finger cone: ``A @ (f_t1, f_t2, f_n, m) <= 0``.

    Args:
        friction: Coefficient of friction mu (≥ 0).
        torsion: Torsional friction coefficient mu_t [m] (≥ 0): the largest
            moment about the normal per newton of normal force.
        facets: Number k of facets of the tangential k-gon (≥ 3).

    Returns:
        For mu > 0 and mu_t > 0, (2k, 4) rows
        :math:`(\mu_t\cos\varphi_j, \mu_t\sin\varphi_j, -\mu\mu_t\cos(\pi/k),
        \pm\mu\cos(\pi/k))` (the facets of the module docstring times
        :math:`\mu\mu_t\cos(\pi/k)`). When one coefficient is 0 the cone is
        the product of the point pyramid and :math:`|m| \le \mu_t f_n`
        (k + 2 rows): no tangential force, or no moment.
    """
    c = np.cos(np.pi / facets)
    point = pyramid_facets(friction, facets)
    if friction > 0.0 and torsion > 0.0:
        rows = np.empty((2 * facets, 4))
        for half, sign in ((slice(0, facets), 1.0), (slice(facets, 2 * facets), -1.0)):
            rows[half, :2] = torsion * point[:, :2]
            rows[half, 2] = -friction * torsion * c
            rows[half, 3] = sign * friction * c
        return rows
    rows = np.zeros((facets + 2, 4))
    rows[:facets, :3] = point
    rows[facets:, 2] = -torsion
    rows[facets, 3], rows[facets + 1, 3] = 1.0, -1.0
    return rows


def moment_scale(friction: float, torsion: float) -> float:
    """The allocator's unit of a soft finger's moment: mu_t / mu [m] (1 if either is 0).

    The allocator solves for ``m / moment_scale`` [N], in which the linear
    soft-finger cone reads ``|f_t| + |m / scale| <= mu f_n``: tangential and
    torsional friction weigh alike in the minimum-norm cost, and the facet
    rows are well scaled whatever the patch size.
    """
    return torsion / friction if friction > 0.0 and torsion > 0.0 else 1.0


def cone_facets(friction: float, torsion: float | None, facets: int) -> NDArray:
    """Rows of one contact's linearised cone in the allocator's unknowns.

    The point pyramid (torsion None), or the soft-finger cone for
    ``(f_t1, f_t2, f_n, m / moment_scale)``, each row of unit length.
    """
    if torsion is None:
        return pyramid_facets(friction, facets)
    rows = soft_finger_facets(friction, torsion, facets)
    rows[:, 3] *= moment_scale(friction, torsion)
    return rows / np.linalg.norm(rows, axis=1)[:, None]


__all__ = ["cone_facets", "moment_scale", "pyramid_edges", "pyramid_facets", "soft_finger_facets"]
