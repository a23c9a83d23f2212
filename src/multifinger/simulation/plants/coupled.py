r"""The hand and a free object stepped together, linearly implicit in their fingertip contacts.

With :math:`F_i(x_i - c_i, \dot x_i - \dot c_i)` the force of fingertip
:math:`i` on the object (:math:`x_i` the fingertip, :math:`c_i` the object's
contact point), :math:`K_i = \partial F_i/\partial x_i`,
:math:`D_i = \partial F_i/\partial \dot x_i` (from the contact law), the
fingertip velocity :math:`\dot x_i = J_i v` and the contact point's
:math:`\dot c_i = \Gamma_i \nu` with the object's twist :math:`\nu = (v_o, \omega)`
and :math:`\Gamma_i = [I, -[r_i]_\times]` (:math:`r_i` from the centre of mass),
one step of :math:`h` solves for :math:`u = (\Delta v, \Delta\nu)`

.. math::
    \Big(\mathrm{diag}(M, M_o) + h \sum_i L_i^T C_i L_i\Big)\, u
      = h \begin{bmatrix} \tau - b - \sum_i J_i^T \hat F_i \\
                          \sum_i \Gamma_i^T \hat F_i + m g \end{bmatrix},
    \qquad L_i = [J_i, -\Gamma_i],\; C_i = h K_i + D_i,

with :math:`\hat F_i = F_i + h K_i (J_i v - \Gamma_i \nu)` (the force predicted
at the end of the step without the velocity changes) and
:math:`M_o = \mathrm{diag}(m I, R I_b R^T)`. The force applied over the step is
:math:`F_i' = \hat F_i + C_i L_i u`: the hand receives :math:`-J_i^T F_i'`, the
object :math:`F_i'` (its own explicit integrator then adds gravity, the
ground's contacts and pushes, which the system above predicts only by
gravity). The matrix is symmetric positive definite, so the fingertip contact
is stable at any stiffness and step on both sides: a light object needs no
substeps for a stiff fingertip law. Without the object's block (an object far
heavier than the contact is stiff) it is the hand-only implicit step.

The finger links' contacts (:func:`coupled_step_with_links`,
:mod:`~multifinger.simulation.link_contacts`) are more terms of the same
kind: :math:`J_i` is then the Jacobian of the link's material point at the
contact point :math:`c_i` and :math:`r_i = c_i - p` (the force acts at
:math:`c_i` on both bodies).
"""

from __future__ import annotations

import numpy as np

from multifinger.jit import jit, jit_inline


@jit
def _add_contact(li, ki, di, fi, v, twist, h, n, nd, a, rhs, pred, ci, rel):  # pragma: no cover
    """One contact's terms: A += h L^T C L, rhs -= h L^T F_hat; F_hat, C L into ``pred``, ``ci``.

    ``li`` is :math:`L_i` (3, n + 6) filled by the caller, ``fi`` the force at
    the start of the step (3,).
    """
    # relative velocity J v - Gamma nu = L_i [v; nu]
    for k in range(3):
        s = 0.0
        for j in range(n):
            s += li[k, j] * v[j]
        for j in range(6):
            s += li[k, n + j] * twist[j]
        rel[k] = s
    for k in range(3):
        s = fi[k]
        for m in range(3):
            s += h * ki[k, m] * rel[m]
        pred[k] = s
    for k in range(3):
        for j in range(nd):
            s = 0.0
            for m in range(3):
                s += (h * ki[k, m] + di[k, m]) * li[m, j]
            ci[k, j] = s
    # A += h L^T C L ; rhs -= h L^T F_hat  (hand: -J^T F, object: +Gamma^T F)
    for r in range(nd):
        s = 0.0
        for k in range(3):
            s += li[k, r] * pred[k]
        rhs[r] -= h * s
        for c in range(nd):
            s = 0.0
            for k in range(3):
                s += li[k, r] * ci[k, c]
            a[r, c] += h * s


@jit_inline
def _object_columns(li, n, lever):  # pragma: no cover - compiled
    r""":math:`-\Gamma_i` into the object's columns of ``li``: [-I, [r]x]."""
    for k in range(3):
        for j in range(6):
            li[k, n + j] = 0.0
        li[k, n + k] = -1.0
    # -Gamma_i's angular part: +[r]x (v_c = v_o + w x r = v_o - [r]x w)
    li[0, n + 4], li[0, n + 5] = -lever[2], lever[1]
    li[1, n + 3], li[1, n + 5] = lever[2], -lever[0]
    li[2, n + 3], li[2, n + 4] = -lever[1], lever[0]


@jit
def _system(
    mass, bias, tau, q, row, object_mass, inertia_body, weight, h, a, rhs
):  # pragma: no cover
    """The unconstrained part: diag(M, M_o) and h [tau - b; m g]."""
    n = q.shape[0]
    nd = n + 6
    for r in range(nd):
        rhs[r] = 0.0
        for c in range(nd):
            a[r, c] = 0.0
    for r in range(n):
        for c in range(r, n):
            a[r, c] = mass[r, c]
            a[c, r] = mass[r, c]
        rhs[r] = h * (tau[r] - bias[r])
    rot = row[3:12].reshape(3, 3)
    for r in range(3):
        a[n + r, n + r] = object_mass
        rhs[n + r] = h * weight[r]
        for c in range(3):
            s = 0.0
            for k in range(3):
                for m in range(3):
                    s += rot[r, k] * inertia_body[k, m] * rot[c, m]
            a[n + 3 + r, n + 3 + c] = s


@jit
def _tip_terms(
    jac_t, stiffness, damping, force, v, row, h, a, rhs, ell, cl, pred
):  # pragma: no cover
    """Every fingertip contact's terms (``ell``, ``cl``, ``pred``: (N, 3, n + 6), (N, 3))."""
    n = v.shape[0]
    nd = n + 6
    twist = row[12:18]
    lever = np.empty(3)
    rel = np.empty(3)
    for i in range(force.shape[0]):
        for k in range(3):
            lever[k] = row[18 + 3 * i + k] - row[k]
        li = ell[i]
        for k in range(3):
            for j in range(n):
                li[k, j] = jac_t[j, 3 * i + k]
        _object_columns(li, n, lever)
        _add_contact(
            li, stiffness[i], damping[i], force[i], v, twist, h, n, nd, a, rhs, pred[i], cl[i], rel
        )


@jit
def _solve_and_update(a, rhs, q, v, h, force, pred, cl):  # pragma: no cover - compiled
    """Solve for u = (dv, dnu); advance q, v; the fingertips' forces over the step.

    Returns:
        u, or None for a non-finite system (q and v are then NaN: a diverged state).
    """
    n = q.shape[0]
    nd = n + 6
    if not (np.isfinite(a).all() and np.isfinite(rhs).all()):  # a diverged state: report it
        for j in range(n):
            v[j] = np.nan
            q[j] = np.nan
        return np.full(nd, np.nan)
    u = np.linalg.solve(a, rhs)
    for j in range(n):
        v[j] += u[j]
        q[j] += h * v[j]
    for i in range(force.shape[0]):
        for k in range(3):
            s = pred[i, k]
            for j in range(nd):
                s += cl[i, k, j] * u[j]
            force[i, k] = s
    return u


@jit
def coupled_step(
    mass,
    bias,
    tau,
    jac_t,
    stiffness,
    damping,
    force,
    q,
    v,
    row,
    object_mass,
    inertia_body,
    weight,
    h,
    work,
    rhs,
):  # pragma: no cover - compiled
    """One linearly implicit step of the hand and the object (see the module's docstring).

    Args:
        mass: The hand's mass matrix (n, n), upper triangle read (Pinocchio's ``crba``).
        bias: :math:`b = C(q, v) v + G(q)` (n,) [N m].
        tau: Joint torques (n,) [N m].
        jac_t: Stacked fingertip Jacobian, transposed (n, 3 N).
        stiffness: :math:`K_i` (N, 3, 3) [N/m].
        damping: :math:`D_i` (N, 3, 3) [N s/m].
        force: The fingertips' forces on the object (N, 3) [N]: in, at the
            start of the step; out, applied over it.
        q: Joint positions (n,), advanced in place.
        v: Joint velocities (n,), advanced in place.
        row: The world row (object pose and twist, contact points).
        object_mass: m [kg].
        inertia_body: The object's inertia in body axes (3, 3) [kg m^2].
        weight: m g (3,) [N].
        h: Step [s].
        work: Scratch (n + 6, n + 6).
        rhs: Scratch (n + 6,).
    """
    n = q.shape[0]
    nf = force.shape[0]
    nd = n + 6
    _system(mass, bias, tau, q, row, object_mass, inertia_body, weight, h, work, rhs)
    ell = np.empty((nf, 3, nd))  # L_i
    cl = np.empty((nf, 3, nd))  # C_i L_i
    pred = np.empty((nf, 3))
    _tip_terms(jac_t, stiffness, damping, force, v, row, h, work, rhs, ell, cl, pred)
    _solve_and_update(work, rhs, q, v, h, force, pred, cl)


@jit
def coupled_step_with_links(
    mass,
    bias,
    tau,
    jac_t,
    stiffness,
    damping,
    force,
    q,
    v,
    row,
    object_mass,
    inertia_body,
    weight,
    h,
    work,
    rhs,
    link_jac,
    link_stiffness,
    link_damping,
    link_force,
    link_points,
    link_near,
):  # pragma: no cover - compiled
    """:func:`coupled_step` with the links' contacts too (the touching ones).

    Args:
        mass: As :func:`coupled_step`.
        bias: As :func:`coupled_step`.
        tau: As :func:`coupled_step`.
        jac_t: As :func:`coupled_step`.
        stiffness: As :func:`coupled_step`.
        damping: As :func:`coupled_step`.
        force: As :func:`coupled_step`.
        q: As :func:`coupled_step`.
        v: As :func:`coupled_step`.
        row: As :func:`coupled_step`.
        object_mass: As :func:`coupled_step`.
        inertia_body: As :func:`coupled_step`.
        weight: As :func:`coupled_step`.
        h: As :func:`coupled_step`.
        work: As :func:`coupled_step`.
        rhs: As :func:`coupled_step`.
        link_jac: The Jacobian of each link's material point at its contact
            point (L, 3, n) [m/rad].
        link_stiffness: :math:`K` of each link contact (L, 3, 3) [N/m].
        link_damping: :math:`D` (L, 3, 3) [N s/m].
        link_force: Each link's force on the object (L, 3) [N]: in, at the
            start of the step; out, applied over it (0 where not touching).
        link_points: The contact points on the object (L, 3) [m].
        link_near: 1.0 for the touching links (the others are left out).
    """
    n = q.shape[0]
    nf = force.shape[0]
    nd = n + 6
    _system(mass, bias, tau, q, row, object_mass, inertia_body, weight, h, work, rhs)
    ell = np.empty((nf, 3, nd))
    cl = np.empty((nf, 3, nd))
    pred = np.empty((nf, 3))
    _tip_terms(jac_t, stiffness, damping, force, v, row, h, work, rhs, ell, cl, pred)
    active = 0
    for i in range(link_near.shape[0]):
        if link_near[i] != 0.0:
            active += 1
    link_ell = np.empty((active, 3, nd))
    link_cl = np.empty((active, 3, nd))
    link_pred = np.empty((active, 3))
    twist = row[12:18]
    lever = np.empty(3)
    rel = np.empty(3)
    m = 0
    for i in range(link_near.shape[0]):
        if link_near[i] == 0.0:
            continue
        for k in range(3):
            lever[k] = link_points[i, k] - row[k]
        li = link_ell[m]
        for k in range(3):
            for j in range(n):
                li[k, j] = link_jac[i, k, j]
        _object_columns(li, n, lever)
        _add_contact(
            li,
            link_stiffness[i],
            link_damping[i],
            link_force[i],
            v,
            twist,
            h,
            n,
            nd,
            work,
            rhs,
            link_pred[m],
            link_cl[m],
            rel,
        )
        m += 1
    u = _solve_and_update(work, rhs, q, v, h, force, pred, cl)
    m = 0
    for i in range(link_near.shape[0]):
        if link_near[i] == 0.0:
            continue
        for k in range(3):
            s = link_pred[m, k]
            for j in range(nd):
                s += link_cl[m, k, j] * u[j]
            link_force[i, k] = s
        m += 1


__all__ = ["coupled_step", "coupled_step_with_links"]
