"""The hand in Pinocchio: alone, against a fixed contact, or with a free object and ground."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv as _dposv

from multifinger.contact.contact_model import ContactModel
from multifinger.exceptions import SpecError
from multifinger.model.hand_model import HandModel
from multifinger.simulation.object_world import GraspIO, ObjectWorld
from multifinger.simulation.plants.coupled import coupled_step, coupled_step_with_links
from multifinger.simulation.state import SimState


class PinocchioPlant:
    r"""The hand's rigid-body dynamics by Pinocchio, with what its fingertips touch.

    One integrator family, semi-implicit Euler on the joint state
    (:math:`v \leftarrow v + h\ddot q`, :math:`q \leftarrow q + h v`):

    * the hand alone or against a fixed contact (``contact``): explicit, with
      Pinocchio's ABA, :math:`M\ddot q + h + G = \tau - J^T F`, the contact force
      :math:`F` evaluated at the start of the step;
    * with a free object (``world``): the hand and the object linearly
      implicit in their fingertip contacts together
      (:mod:`~multifinger.simulation.plants.coupled`; with
      ``ObjectWorld(coupled=False)`` the hand's side only,
      :meth:`_implicit_step`), so stiff fingertip contacts are stable at any
      step, then the object's integration under the force applied over the
      step (the world's compiled kernels); the world's finger links
      (``ObjectWorld(links=...)``) are contacts of the same kind, each at its
      link's point of contact (:mod:`~multifinger.simulation.link_contacts`).

    Each step starts from the state's contact forces: the first of a control
    period from the driver's :meth:`kinematics` (what the sensors read), the
    next substeps from a fresh evaluation.

    Args:
        hand: The true hand.
        contact: Contact model against a fixed object, or None.
        world: A free object (with ground and gravity), or None; exclusive
            with ``contact``.

    Raises:
        SpecError: If both a contact and a world are given, or either has the
            wrong number of fingertips.
    """

    name = "pinocchio"

    def __init__(
        self,
        hand: HandModel,
        contact: ContactModel | None = None,
        world: ObjectWorld | None = None,
    ) -> None:
        nf = hand.n_fingers
        if world is not None and contact is not None:
            raise SpecError(
                "contact",
                type(contact).__name__,
                "a fixed-object contact cannot join a free object",
            )
        if world is not None and world.n_fingers != nf:
            raise SpecError("world", f"<{world.n_fingers} fingertips>", f"must have {nf}")
        if contact is not None and contact.n_fingers != nf:
            raise SpecError(
                "contact",
                f"<{contact.n_fingers} fingertips>",
                f"must have one entry per fingertip ({nf})",
            )
        self.hand, self.contact, self.world = hand, contact, world
        n = hand.nq
        self.row = np.zeros(2 * n + 9 * nf)
        self.q, self.v = self.row[:n], self.row[n : 2 * n]
        self.tip = self.row[2 * n :].reshape(3, nf, 3)
        self.force = self.row[2 * n + 6 * nf :]
        self.object_row = world.row if world is not None else None
        self.grasp: GraspIO | None = world.io if world is not None else None
        self.applied_force = world is not None
        self._fresh = [False]
        self.failure: str | None = None  # Pinocchio's state never becomes unusable by itself
        self.step: Callable[[np.ndarray], None] = _unbound

    def __reduce__(self) -> tuple[object, ...]:
        """Pickle the configuration; the buffers and kernels are rebuilt (and bound at reset)."""
        return (PinocchioPlant, (self.hand, self.contact, self.world))

    def check(self, dt: float, substeps: int) -> None:
        """Refuse a free object's contact too stiff for steps of ``dt / substeps``."""
        if self.world is not None:
            self.world.check_stiffness(dt, substeps)

    def reset(self, q: np.ndarray, v: np.ndarray, h: float, state: SimState | None = None) -> None:
        """Put the hand at ``(q, v)``, the object at its start or ``state``'s; steps of ``h``."""
        self.q[:], self.v[:] = q, v
        self.force[:] = 0.0
        world = self.world
        if world is not None:
            if state is not None:
                world.reset(state.objects, state.contact_memory, state.t)
            else:
                world.reset()
        self._bind(h)

    def state(self) -> tuple[np.ndarray | None, np.ndarray | None, dict[str, Any] | None]:
        """The object's state row, its contact memory and its integrator's exact numbers."""
        world = self.world
        if world is None:
            return None, None, None
        return world.state_row(), world.memory(), world.exact_state()

    def restore(self, part: dict[str, Any]) -> None:
        """Continue the object's integrator from :meth:`state`'s exact part."""
        if self.world is not None:
            self.world.restore_exact(part)

    # ------------------------------------------------------------ the kernels
    def _bind(self, h: float) -> None:
        hand, world, contact = self.hand, self.world, self.contact
        q, vel, tip, fresh = self.q, self.v, self.tip, self._fresh
        hand_kinematics = hand.kinematics_kernel(tip)
        forces: Callable[[], None] | None = None
        #: The bound parts a lockstep batch calls itself (see :meth:`lockstep_parts`).
        self._parts: dict[str, Any] = {"hand_kinematics": hand_kinematics, "h": h}
        if contact is not None:
            forces = contact.forces_kernel(tip[0], tip[1], tip[2])
        if world is not None:
            forces = world.contact_kernel(tip[0], tip[1], tip[2], h)
            self._parts["tips"] = forces
            if world.links is not None and world.links.n_links:
                tip_forces, link_forces = forces, world.link_kernel(hand, vel, h)
                self._parts["links"] = link_forces

                def forces() -> None:
                    tip_forces()
                    link_forces()

        if forces is None:

            def kinematics() -> None:
                hand_kinematics(q, vel)
        else:
            contact_forces = forces

            def kinematics() -> None:
                hand_kinematics(q, vel)
                contact_forces()
                fresh[0] = True

        self.kinematics = kinematics
        if world is not None:
            self.step = self._world_step(h, kinematics)
        else:
            self.step = self._explicit_step(h, kinematics, has_contact=forces is not None)

    def lockstep_parts(self) -> dict[str, Any]:
        """The parts of the bound step, as a lockstep batch makes the same calls.

        ``hand_kinematics`` (``f(q, v)``), ``tips`` and ``links`` (the
        contact kernels, their ``batch_args``), ``coupled`` (the coupled
        step's kernel and its arguments after ``M, nle, tau``), ``advance``
        (the object's, its ``batch_parts``) and ``h`` [s]; only what this
        plant has (``coupled`` only with a coupled free object).
        """
        return self._parts

    def kinematics(self) -> None:  # replaced by the bound kernel at reset
        """Refresh the fingertips' positions, velocities, Jacobian and contact forces."""
        raise RuntimeError("PinocchioPlant.reset() binds the kinematics")  # pragma: no cover

    def _explicit_step(
        self, h: float, kinematics: Callable[[], None], *, has_contact: bool
    ) -> Callable[[np.ndarray], None]:
        hand = self.hand
        model, data, aba, add = hand.model, hand.data, pin.aba, np.add
        n = hand.nq
        q, vel, force, fresh = self.q, self.v, self.force, self._fresh
        x = self.row[: 2 * n]
        jac_t = hand.tip_jacobian_transpose
        # x' = A x + B a on the stacked state: v' = v + h a, q' = q + h v + h^2 a.
        eye = np.eye(n)
        step_a = np.block([[eye, h * eye], [np.zeros((n, n)), eye]])
        step_b = np.vstack([h * h * eye, h * eye])

        if not has_contact:

            def step(tau: np.ndarray) -> None:
                add(step_a @ x, step_b @ aba(model, data, q, vel, tau), out=x)

            return step

        def step_contact(tau: np.ndarray) -> None:
            if not fresh[0]:
                kinematics()
            add(step_a @ x, step_b @ aba(model, data, q, vel, tau - jac_t @ force), out=x)
            fresh[0] = False

        return step_contact

    def _world_step(self, h: float, kinematics: Callable[[], None]) -> Callable[[np.ndarray], None]:
        coupled = self.world.coupled  # type: ignore[union-attr]  # read at each reset
        implicit = self._coupled_step(h) if coupled else self._implicit_step(h)
        advance = self.world.advance_kernel(h, self.tip[2])  # type: ignore[union-attr]
        self._parts["advance"] = advance
        fresh = self._fresh

        def step(tau: np.ndarray) -> None:
            if not fresh[0]:
                kinematics()
            implicit(tau)
            advance()
            fresh[0] = False

        return step

    def _coupled_step(self, h: float) -> Callable[[np.ndarray], None]:
        """``f(tau)``: the hand and the object linearly implicit in their contacts.

        See :mod:`~multifinger.simulation.plants.coupled` (one compiled kernel
        around Pinocchio's ``crba`` and ``nonLinearEffects``).
        """
        hand, world = self.hand, self.world
        assert world is not None
        model, data = hand.model, hand.data
        nf, n = hand.n_fingers, hand.nq
        q, vel, force = self.q, self.v, self.force.reshape(nf, 3)
        jac_t = hand.tip_jacobian_transpose
        stiffness, damping, row = world.tip_stiffness, world.tip_damping, world.row
        obj = world.object
        mass_o = float(obj.mass)
        inertia = np.array(obj.inertia_body, dtype=float)
        weight = mass_o * np.asarray(world.scene.gravity, dtype=float)
        work, rhs = np.zeros((n + 6, n + 6)), np.zeros(n + 6)
        crba, nle = pin.crba, pin.nonLinearEffects
        fixed = (jac_t, stiffness, damping, force, q, vel, row)
        fixed += (mass_o, inertia, weight, h, work, rhs)
        kernel, links = coupled_step, ()
        if world.links is not None and world.links.n_links:  # the links' contacts too
            link = world.link
            kernel = coupled_step_with_links
            links = (link.jacobian, link.stiffness, link.damping)
            links += (link.force, link.points, link.near)

        def step(tau: np.ndarray) -> None:
            kernel(crba(model, data, q), nle(model, data, q, vel), tau, *fixed, *links)

        self._parts["coupled"] = (kernel, (*fixed, *links))
        return step

    def _implicit_step(self, h: float) -> Callable[[np.ndarray], None]:
        r"""``f(tau)``: one linearly implicit Euler step of the hand against its contacts.

        With :math:`F(x, \dot x)` the fingertips' forces on the object,
        :math:`K = \partial F/\partial x`, :math:`D = \partial F/\partial \dot x`
        (per fingertip, from the contact law) and :math:`x' - x = hJv'`,

        .. math::
            (M + h^2 J^T K J + h J^T D J)\,\Delta v
              = h\,(\tau - h(q, v) - J^T F_0 - h J^T K J v),

        then :math:`v \leftarrow v + \Delta v`, :math:`q \leftarrow q + h v`. The
        force applied over the step, :math:`F_0 + K hJv' + D J\Delta v`, is
        written back into the force buffer (the object receives it too, so the
        two bodies exchange equal and opposite forces). Stiff fingertip
        contacts are then stable at any step; the object's side stays explicit.
        """
        hand, world = self.hand, self.world
        assert world is not None
        model, data = hand.model, hand.data
        nf, n = hand.n_fingers, hand.nq
        q, vel, force = self.q, self.v, self.force.reshape(nf, 3)
        jac_t = hand.tip_jacobian_transpose  # (n, 3N), refreshed by the kinematics
        stiffness, damping = world.tip_stiffness, world.tip_damping
        crba, nle = pin.crba, pin.nonLinearEffects
        h2 = h * h
        link = world.link if world.links is not None and world.links.n_links else None

        def step(tau: np.ndarray) -> None:
            jac = jac_t.T.reshape(nf, 3, n)
            mass = crba(model, data, q)  # upper triangle only: all solve_spd reads
            kj = stiffness @ jac  # (N, 3, n)
            dj = damping @ jac
            jt = jac.transpose(0, 2, 1)  # (N, n, 3)
            lhs = mass + (jt @ (h2 * kj + h * dj)).sum(axis=0)
            rhs = tau - nle(model, data, q, vel) - jac_t @ force.reshape(-1)
            rhs -= h * (jt @ (kj @ vel)[..., None]).sum(axis=0)[:, 0]
            touching = np.flatnonzero(link.near) if link is not None else ()
            if len(touching):  # the touching links: contacts like the fingertips
                lj = link.jacobian[touching]  # type: ignore[union-attr]
                lkj = link.stiffness[touching] @ lj  # type: ignore[union-attr]
                ldj = link.damping[touching] @ lj  # type: ignore[union-attr]
                ljt = lj.transpose(0, 2, 1)
                lhs += (ljt @ (h2 * lkj + h * ldj)).sum(axis=0)
                rhs -= (ljt @ link.force[touching][..., None]).sum(axis=0)[:, 0]  # type: ignore[union-attr]
                rhs -= h * (ljt @ (lkj @ vel)[..., None]).sum(axis=0)[:, 0]
            dv = h * solve_spd(lhs, rhs)
            np.add(vel, dv, out=vel)
            np.add(q, h * vel, out=q)
            np.add(force, (h * kj @ vel + dj @ dv).reshape(nf, 3), out=force)
            if len(touching):
                link.force[touching] += h * lkj @ vel + ldj @ dv  # type: ignore[union-attr]

        return step


def _unbound(tau: np.ndarray) -> None:  # pragma: no cover - replaced at reset
    raise RuntimeError("PinocchioPlant.reset() binds the step")


def solve_spd(lhs: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``lhs^-1 rhs`` for a symmetric positive definite ``lhs`` given by its upper triangle.

    LAPACK's Cholesky ``dposv`` reads only the upper triangle, so the lower
    one may hold anything (Pinocchio's ``crba`` fills only the upper). About
    1 µs for a 9x9 system against 4.5 µs for ``np.linalg.solve`` (its
    argument handling). A matrix that is not positive definite (never for
    the implicit hand step, whose matrix is :math:`M` plus positive
    semi-definite contact terms; a non-finite state) is symmetrised from its
    upper triangle and goes to ``np.linalg.solve``, whose LU may still solve
    it or raises as before.
    """
    _, x, info = _dposv(lhs, rhs)
    if info == 0:
        return x
    return np.linalg.solve(np.triu(lhs) + np.triu(lhs, 1).T, rhs)


__all__ = ["PinocchioPlant", "solve_spd"]
