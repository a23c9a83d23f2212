r"""The object-level stage of the controller chain: object PD → wrench → force allocation.

:class:`GraspController` wraps a hand controller (joint PD, eq. 34, and the
optional impedance loop, eqs 54–56) and adds the fingertip forces that hold
the object:

.. math::
    F_d &= m\,(\ddot p_d + k_p (p_d - p) + k_v (\dot p_d - \dot p)) - m g - F_{known},\\
    T_d &= I_w\,(k_r\,\mathrm{log}(R_d R^T) - k_w \omega) + \omega \times I_w \omega - T_{known},\\
    f &= \mathrm{allocate}(c, -n, [F_d; T_d], \text{about } p),\qquad
    \tau = \tau_{hand} + J^T f,

where :math:`p, R, \dot p, \omega` are the object's measured pose and twist,
:math:`I_w = R I R^T`, :math:`c, n` the contact points and outward normals,
and :math:`f` (N, 3) the forces the fingertips should exert on the object.
The fingers press through the compliant contact, so the contact force
follows :math:`f`; the hand controller should therefore not feed the
measured contact force forward (``compensate_contact=False``), which would
cancel the contact's own stiffness.

The wrench is allocated only while at least ``min_contacts`` fingertips touch
(before that the hand controller brings them to the object). With exactly
two contacts the moment about the line through them cannot be produced by
point contacts (:math:`G f` only yields torques with
:math:`a\cdot T = a\cdot((c_1 - p)\times F)`, :math:`a` the line's direction):
that component is dropped (and counted) before allocation.
With soft-finger contacts (an allocator with ``torsional_friction``) the
contacts' torsional friction carries that moment and nothing is dropped; the
allocated moments are not commanded (a fingertip cannot twist on its own):
the patch carries them as friction, and the allocation keeps the normal
forces high enough for it.

When no admissible forces produce the wrench (the allocation is infeasible
under the controller's belief), the grasp applies the closest feasible
forces instead (``on_infeasible="closest"``, the default:
:meth:`~multifinger.grasp.ForceAllocator.closest_feasible`, the admissible
forces whose wrench is nearest, in a least-squares sense) and counts them as
fallbacks; ``on_infeasible="keep"`` keeps the last forces, as the project did
before. Failures are counted (:attr:`GraspController.stats`); the first
failure of a run is diagnosed (which constraint binds, logged once), later
ones are not (the diagnosis solves tens of linear programs, ~40 ms, against
a 1 ms control period). Inside :func:`counting_failures_only` (a campaign,
which records only the count) not even the first one is: the same forces,
the same counts, an undiagnosed message.
"""

from __future__ import annotations

import contextlib
import contextvars
import logging
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin

from multifinger import validation as v
from multifinger.control.contact_phases import ContactPhase, ContactSchedule
from multifinger.control.controller import ControlIO, ControlKernel, Controller, ControlPlan
from multifinger.control.kernels import (
    ALLOCATE_DROPPED,
    LEFT,
    TOO_FEW,
    drop_line_torque,
    grasp_command,
    object_wrench,
)
from multifinger.control.object_trajectory import DROP_DISTANCE, ObjectTrajectory
from multifinger.exceptions import InfeasibleGraspError, SpecError
from multifinger.grasp import ForceAllocator
from multifinger.grasp.closest_feasible import grasp_length as _lever_length
from multifinger.grasp.closest_feasible import weights as closest_weights
from multifinger.grasp.kernels import SOLVED
from multifinger.objects import RigidObject
from multifinger.objects.disturbance import Disturbance, disturbance_wrench
from multifinger.trajectory.ik_kernels import LEAST_SQUARES, REACHED
from multifinger.trajectory.numeric_ik import fingertip_pinv, gauss_newton

log = logging.getLogger(__name__)

_DIAGNOSE_FIRST: contextvars.ContextVar[bool] = contextvars.ContextVar(
    "multifinger_diagnose_first_failure", default=True
)


#: :attr:`GraspSteps.allocate`'s answers: no forces this step (tau as it is), the
#: forces allocated (add J^T f), the batch is to call qp_solve_every then ``settle``.
NOTHING_ALLOCATED, ALLOCATED, RUN_KERNEL = 0, 1, 2


@dataclass(frozen=True)
class GraspSteps:
    """:meth:`GraspController.bind`'s kernel in the pieces a lockstep batch calls.

    One step of a run is ``tau = before(i, out)``; ``(outcome, touching) =
    grasp_command(i, *head, stats.released, *tail)``; ``a = allocate(outcome,
    touching)``; if ``a`` is :data:`RUN_KERNEL`, ``(o, flag) =
    qp_solve_every(*every, *every_arguments())`` then ``settle(o, flag,
    ns)`` (``ns`` the kernel's share of time [ns]); unless ``a`` is
    :data:`NOTHING_ALLOCATED`, ``finish(tau)``. The same calls in the same
    order as the kernel's, so the same numbers.
    """

    before: Callable[[int, np.ndarray], np.ndarray]
    allocate: Callable[[int, int], int]
    settle: Callable[[int, int, int], None]
    finish: Callable[[np.ndarray], None]
    stats: AllocationStats
    every_arguments: Callable[[], tuple | None] | None
    head: tuple
    tail: tuple
    every: tuple


@contextlib.contextmanager
def counting_failures_only() -> Iterator[None]:
    """Within the block, grasp controllers bound there diagnose no allocation failure.

    The failures are counted and handled exactly as otherwise (the same
    forces, fallbacks and counts); only the first failure's explanation
    (tens of linear programs, 40–60 ms a run) is left out, so
    ``stats.first_error`` holds the backend's undiagnosed message. For
    campaigns, whose entries record only the count. Per thread.
    """
    token = _DIAGNOSE_FIRST.set(False)
    try:
        yield
    finally:
        _DIAGNOSE_FIRST.reset(token)


def rolling_levers(
    relative: np.ndarray,
    turned: np.ndarray,
    omega: np.ndarray,
    alpha: np.ndarray,
    offsets: np.ndarray,
    normals: np.ndarray,
    radii: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Where fingertip spheres that do not spin sit on an object that turns, without slipping.

    A fingertip sphere of radius :math:`r` whose centre is at :math:`x_0`
    from the object's centre, touching it with the outward normal
    :math:`n_0` (both in the start's axes), keeps its contact sticking while
    the object turns by :math:`\Delta R(t)` only if its centre moves with the
    object's material contact point, :math:`\dot c = v + \omega \times (c -
    r n - p)`: it rolls over the surface. In the start's axes the lever
    :math:`z = \Delta R^T (c - p)` obeys :math:`\dot z = -r\,\omega_b \times
    n_0`, so :math:`z = x_0 - r\,T \times n_0` with :math:`T = \int \omega_b`
    (:meth:`~multifinger.control.object_trajectory.ObjectTrajectory.turned`), and in world
    axes, with :math:`n = \Delta R n_0`,

    .. math::
        L = \Delta R z,\quad
        \dot L = \omega \times L - r\,\omega \times n,\quad
        \ddot L = \alpha \times (L - r n) + \omega \times (\omega \times L)
        - 2 r\,\omega \times (\omega \times n).

    With :math:`r = 0` this is the rigid motion :math:`L = \Delta R x_0`.

    Args:
        relative: :math:`\Delta R` per step (K, 3, 3).
        turned: :math:`T` per step (K, 3) [rad].
        omega: :math:`\omega` per step, world axes (K, 3) [rad/s].
        alpha: :math:`\dot\omega` per step (K, 3) [rad/s^2].
        offsets: :math:`x_0` per step and fingertip (K, N, 3) [m].
        normals: :math:`n_0` per step and fingertip (K, N, 3), unit.
        radii: :math:`r` per fingertip (N,) [m].

    Returns:
        :math:`L, \dot L, \ddot L`, each (K, N, 3).
    """
    r = np.asarray(radii, dtype=float)[None, :, None]
    z = offsets - r * np.cross(turned[:, None, :], normals)
    lever = np.einsum("kij,knj->kni", relative, z)
    n = np.einsum("kij,knj->kni", relative, normals)
    w, al = omega[:, None, :], alpha[:, None, :]
    w_n = np.cross(w, n)
    rate = np.cross(w, lever) - r * w_n
    curve = (
        np.cross(al, lever - r * n) + np.cross(w, np.cross(w, lever)) - 2.0 * r * np.cross(w, w_n)
    )
    return lever, rate, curve


@dataclass(frozen=True)
class ObjectGains:
    """PD gains of the object-level loop, as accelerations per unit error.

    Args:
        kp: Position stiffness [1/s^2].
        kv: Position damping [1/s].
        kr: Orientation stiffness [1/s^2].
        kw: Orientation damping [1/s].
    """

    kp: float = 400.0
    kv: float = 40.0
    kr: float = 100.0
    kw: float = 20.0

    def __post_init__(self) -> None:
        for name in ("kp", "kv", "kr", "kw"):
            object.__setattr__(self, name, v.non_negative(getattr(self, name), name))


#: Solve times a run keeps for its percentiles (100 s at 1 kHz): memory stays bounded.
SOLVE_TIMES_KEPT = 100_000


@dataclass
class AllocationStats:
    """What the allocator did over a run.

    Attributes:
        solves: Allocations attempted.
        failures: Allocations that found no admissible forces for the wrench.
        fallbacks: Failures answered with the closest feasible forces (the
            others kept the last forces).
        fallback_residual_max: Largest wrench residual of those answers,
            ``|W (G f - w)|`` [N] (torques over the grasp's lever, see
            :mod:`multifinger.grasp.closest_feasible`).
        kept_residual_max: Largest residual the last forces would have left
            at those same steps (what keeping them gives instead) [N].
        released: Whether the grasp let go of an object that left its target.
        dropped_torque: Steps whose desired torque about the line of two
            contacts was dropped (it cannot be produced).
        solve_ns: Duration of each attempted allocation [ns], the last
            :data:`SOLVE_TIMES_KEPT` of a run.
        first_error: Message of the first failure, with the diagnosis of the
            constraint that binds, if any.
        last_error: Message of the last failure, if any (after the first one
            undiagnosed: the backend's status only).
    """

    solves: int = 0
    failures: int = 0
    fallbacks: int = 0
    fallback_residual_max: float = 0.0
    kept_residual_max: float = 0.0
    released: bool = False
    dropped_torque: int = 0
    solve_ns: deque[int] = field(default_factory=lambda: deque(maxlen=SOLVE_TIMES_KEPT))
    first_error: str = ""
    last_error: str = ""

    def clear(self) -> None:
        """Zero every count, in place (kernels already bound keep this object)."""
        self.solves = self.failures = self.dropped_torque = self.fallbacks = 0
        self.fallback_residual_max = self.kept_residual_max = 0.0
        self.released = False
        self.solve_ns.clear()
        self.first_error = self.last_error = ""

    def state(self) -> dict[str, object]:
        """The counts that steer the controller (not the solve times, which are not physics)."""
        return {
            "solves": self.solves,
            "failures": self.failures,
            "fallbacks": self.fallbacks,
            "fallback_residual_max": self.fallback_residual_max,
            "kept_residual_max": self.kept_residual_max,
            "released": self.released,
            "dropped_torque": self.dropped_torque,
            "first_error": self.first_error,
            "last_error": self.last_error,
        }

    def restore(self, state: dict[str, object]) -> None:
        """Counts of a :meth:`state`, in place; the solve times start again."""
        self.clear()
        for name, value in state.items():
            setattr(self, name, value)

    def percentile_us(self, q: float) -> float:
        """The ``q``-th percentile of the solve time [µs] (NaN without solves)."""
        if not self.solve_ns:
            return float("nan")
        return float(np.percentile(np.asarray(self.solve_ns), q) / 1e3)


class GraspController(Controller):
    """Hand controller + object-level PD + contact-force allocation.

    Args:
        hand: The inner controller (joint PD and impedance), usually with
            ``compensate_contact=False``.
        allocator: Maps the desired object wrench to fingertip forces.
        mass: The controller's belief of the object mass [kg].
        inertia: Its belief of the inertia about the centre of mass, body axes (3, 3).
        gravity: Gravity in the hand base frame (3,) [m/s^2].
        target: The object's desired motion.
        gains: Object-level PD gains.
        disturbances: Pushes; those marked ``known`` are fed forward.
        min_contacts: Contacts needed before the allocator engages, >= 1.
        release_distance: The grasp lets go (allocates no more forces) once the
            object's centre is this far from its target [m] (default the drop
            distance: a dropped object; pushing on would fling the fingers).
        shape: The object's shape, for the contact normals of a turning
            target (None: the direction from the fingertip to the object's
            centre); see :meth:`follow`.
        tip_radii: The fingertip spheres' radii (N,) [m] that roll over a
            turning object (None: zero, the fingertips move rigidly with it).
        on_infeasible: ``"closest"`` (default): when no admissible forces
            produce the wrench, apply the closest feasible ones; ``"keep"``:
            keep the last forces.
        phases: Contact switching: fingers released and joined with a force
            hand-over (:mod:`multifinger.control.contact_phases`); empty: the
            contact set is whoever touches.
        parked: Indices of fingers that are not part of the grasp: they keep
            the hand plan's joint reference while the object's target moves
            (the others move with it, touching or not); empty: none.
    """

    def __init__(
        self,
        hand: Controller,
        allocator: ForceAllocator,
        *,
        mass: float,
        inertia: np.ndarray,
        gravity: Sequence[float] | np.ndarray,
        target: ObjectTrajectory,
        gains: ObjectGains | None = None,
        disturbances: Sequence[Disturbance] = (),
        min_contacts: int = 2,
        release_distance: float = DROP_DISTANCE,
        shape: RigidObject | None = None,
        tip_radii: Sequence[float] | np.ndarray | None = None,
        on_infeasible: Literal["closest", "keep"] = "closest",
        phases: Sequence[ContactPhase] = (),
        parked: Sequence[int] = (),
    ) -> None:
        self.hand = hand
        self.model = hand.model
        self.allocator = allocator
        if allocator.n_contacts != self.model.n_fingers:
            raise SpecError(
                "allocator.n_contacts",
                allocator.n_contacts,
                f"must equal the hand's fingertips ({self.model.n_fingers})",
            )
        self.mass = v.positive(mass, "mass", "kg")
        self.inertia = np.array(inertia, dtype=float)
        self.gravity = np.array(v.vector(gravity, "gravity", 3, "m/s^2"))
        self.target = target
        self.gains = gains or ObjectGains()
        self.disturbances = tuple(disturbances)
        if isinstance(min_contacts, bool) or not isinstance(min_contacts, int) or min_contacts < 1:
            raise SpecError("min_contacts", min_contacts, "must be an integer >= 1")
        self.min_contacts = min_contacts
        self.release_distance = v.positive(release_distance, "release_distance", "m")
        self.shape = shape
        if tip_radii is None:
            self.tip_radii = np.zeros(self.model.n_fingers)
        else:
            radii = v.finite_vector(tip_radii, "tip_radii", self.model.n_fingers)
            if np.any(radii < 0):
                raise SpecError("tip_radii", tuple(radii), "must be >= 0 [m]")
            self.tip_radii = np.array(radii, dtype=float)
        if on_infeasible not in ("closest", "keep"):
            raise SpecError("on_infeasible", on_infeasible, "must be 'closest' or 'keep'")
        self.on_infeasible = on_infeasible
        self.phases = (
            ContactSchedule(
                phases,
                self.model.n_fingers,
                min_normal_force=allocator.min_normal_force,
                max_normal_force=allocator.max_normal_force,
                min_contacts=min_contacts,
            )
            if phases
            else None
        )
        nf = self.model.n_fingers
        parked = tuple(parked)
        if any(isinstance(k, bool) or not isinstance(k, (int, np.integer)) for k in parked) or (
            len(set(parked)) != len(parked) or not all(0 <= k < nf for k in parked)
        ):
            raise SpecError("parked", list(parked), f"must be distinct finger indices in [0, {nf})")
        self.parked = tuple(int(k) for k in parked)
        self.stats = AllocationStats()
        self.forces = np.zeros((self.model.n_fingers, 3))  # the last allocated forces [N]

    def reset(self) -> None:
        """Forget the last run: no forces, zero counts, a cold allocator, no IK guess."""
        self.hand.reset()
        self.stats.clear()
        self.forces[:] = 0.0
        self.allocator.reset()
        if self.phases is not None:
            self.phases.reset()
            self.allocator.clear_normal_bounds()
        self._ik_before = None
        self._moving = None

    def state(self, step_in_block: int) -> dict[str, object]:
        """The controller's memory after ``step_in_block`` steps of the plan bound last.

        The last allocated forces, the counts (a released grasp, the failures
        that decide whether the next one is diagnosed), the allocator's warm
        start and where the moving grasp's IK continues from.
        """
        return {
            "hand": self.hand.state(step_in_block),
            "forces": self.forces.copy(),
            "stats": self.stats.state(),
            "allocator": self.allocator.state(),
            "ik": self._ik_memory(step_in_block),
            **({} if self.phases is None else {"phases": self.phases.state()}),
        }

    def restore(self, state: dict[str, object]) -> None:
        """Continue from a :meth:`state`."""
        self.hand.restore(state["hand"])  # type: ignore[arg-type]
        self.forces[:] = state["forces"]
        self.stats.restore(state["stats"])  # type: ignore[arg-type]
        self.allocator.restore(state["allocator"])  # type: ignore[arg-type]
        if self.phases is not None:
            self.phases.restore(state["phases"])  # type: ignore[arg-type]
        ik = state["ik"]
        self._ik_before = None if ik is None else (ik[0], ik[1])  # type: ignore[index]
        self._moving = None

    def _ik_memory(self, used: int) -> tuple[np.ndarray | None, np.ndarray] | None:
        """(IK solution to start from or None, the reference row) before the next step."""
        bound, moving = getattr(self, "_tracked", None), getattr(self, "_moving", None)
        if bound is None or used == 0 or moving is None:
            return getattr(self, "_ik_before", None)
        plan, tracked = bound
        k = used - 1
        guess = tracked.q_d[k].copy() if moving[k] else None
        return guess, plan.q_d[k].copy()

    def bind(self, plan: ControlPlan, io: ControlIO) -> ControlKernel:
        """The hand controller's kernel plus :math:`J^T f` of the allocated forces."""
        grasp = io.grasp
        if grasp is None:
            raise SpecError(
                "controller", "GraspController", "needs a free object in the simulation (world)"
            )
        g, m = self.gains, self.mass
        p_d, v_d, a_d = self.target.sample(plan.t)
        turning = self.target.rotates
        if turning:  # a pose goal: the desired orientation and its rates at every step
            rot_d, omega_d, alpha_d = self.target.sample_orientation(plan.t)
            turn = (rot_d, omega_d, alpha_d, self.target.turned(plan.t))
            self._tracked = (plan, self.follow(plan, p_d, v_d, a_d, turn))
        else:
            self._tracked = (plan, self.follow(plan, p_d, v_d, a_d))
        inner = self.hand.bind(self._tracked[1], io)
        known_force, known_torque = disturbance_wrench(self.disturbances, plan.t, known_only=True)
        feed_force = m * (a_d + g.kp * p_d + g.kv * v_d) - m * self.gravity - known_force
        r_d = self.target.rotation
        inertia, jac_t = self.inertia, io.jacobian_t
        pos, rot, vel, omega = (
            grasp.position,
            grasp.rotation,
            grasp.velocity,
            grasp.angular_velocity,
        )
        points, normals, depth = grasp.contact_points, grasp.contact_normals, grasp.depth
        allocator, stats, forces = self.allocator, self.stats, self.forces
        closest, soft = self.on_infeasible == "closest", allocator.soft
        lever = closest_weights
        min_contacts, release_sq = self.min_contacts, self.release_distance**2
        # the object level's constants and per-step references, as grasp_command reads them
        gains = np.array([m * g.kp, m * g.kv, g.kr, g.kw])
        p_d, feed_force = np.ascontiguousarray(p_d), np.ascontiguousarray(feed_force)
        known_torque = np.ascontiguousarray(known_torque)
        if turning:
            alpha_d, omega_d = np.ascontiguousarray(alpha_d), np.ascontiguousarray(omega_d)
        else:  # hold the start orientation: no desired rates
            alpha_d = omega_d = np.zeros((len(plan.t), 3))
        wrench = np.zeros(6)
        log3, clock = pin.log3, time.perf_counter_ns
        phases, times = self.phases, plan.t
        diagnosing = _DIAGNOSE_FIRST.get()  # False in a campaign: count only
        n_tips = allocator.n_contacts
        inward = np.empty_like(normals)  # -normals, the allocator's convention
        release_distance = self.release_distance
        forces_flat = forces.reshape(-1)  # a view of the forces (written in place)

        def failed(e: InfeasibleGraspError, active: np.ndarray) -> None:
            """Count a failed allocation and answer it (the closest feasible or the last forces)."""
            stats.failures += 1
            fallback = "keeping the last forces"
            if closest:
                weight = lever(_lever_length(points[active], pos))
                forces[~active] = 0.0
                kept = allocator.check(
                    points, -normals, forces, wrench, center=pos, active=active
                ).wrench_residual
                try:
                    forces[:] = allocator.closest_feasible(
                        points, -normals, wrench, center=pos, active=active
                    )
                except InfeasibleGraspError:
                    pass  # DAQP failed (not seen): keep the last forces
                else:
                    stats.fallbacks += 1
                    fallback = "applying the closest feasible forces"
                    size = float(np.linalg.norm(allocator.last_residual * weight))
                    stats.fallback_residual_max = max(stats.fallback_residual_max, size)
                    size = float(np.linalg.norm(kept * weight))
                    stats.kept_residual_max = max(stats.kept_residual_max, size)
            forces[~active] = 0.0  # forces only where there is contact
            if stats.failures == 1:
                log.warning("force allocation failed (%s): %s", fallback, e)
                stats.first_error = str(e)
            stats.last_error = str(e)

        def solve_now(touching: int) -> None:
            """Allocate the wrench's forces now (a failure answered by :func:`failed`), timed."""
            t0 = clock()
            try:
                if touching == n_tips:  # every tip touching: no mask (the same solve, faster)
                    allocator.solve_every(
                        points, normals, wrench, pos, forces,
                        diagnose=diagnosing and not stats.failures,
                    )  # fmt: skip
                else:
                    forces[:] = allocator.solve(
                        points, np.negative(normals, out=inward), wrench, center=pos,
                        active=depth > 0.0, diagnose=diagnosing and not stats.failures,
                    )  # fmt: skip
            except InfeasibleGraspError as e:
                failed(e, depth > 0.0)
            stats.solve_ns.append(clock() - t0)
            stats.solves += 1

        def kernel(i: int, out: np.ndarray) -> np.ndarray:
            """Every fingertip a contact of its own (no contact switching)."""
            tau = inner(i, out)
            error = log3((rot_d[i] if turning else r_d) @ rot.T)
            outcome, touching = grasp_command(
                i, depth, min_contacts, stats.released, pos, vel, rot, omega, p_d, release_sq,
                feed_force, inertia, gains, error, alpha_d, omega_d, known_torque, soft, points,
                wrench,
            )  # fmt: skip
            if outcome >= TOO_FEW:
                forces[:] = 0.0
                if outcome == LEFT:  # the object is gone (dropped): let go
                    stats.released = True
                    log.warning(
                        "the object left its target by more than %g m: the grasp lets go",
                        release_distance,
                    )
                return tau
            if outcome == ALLOCATE_DROPPED:
                stats.dropped_torque += 1
            solve_now(touching)
            tau += jac_t @ forces_flat
            return tau

        def switching(i: int, out: np.ndarray) -> np.ndarray:
            """The contact set and bounds of the hand-over phases (:attr:`phases`)."""
            tau = inner(i, out)
            touching = depth > 0.0
            active = phases.mask(touching)  # type: ignore[union-attr]
            n_active = int(np.count_nonzero(active))
            if n_active < min_contacts or stats.released:
                forces[:] = 0.0
                return tau
            off = pos - p_d[i]
            if float(off @ off) > release_sq:  # the object is gone (dropped): let go
                stats.released = True
                forces[:] = 0.0
                log.warning(
                    "the object left its target by more than %g m: the grasp lets go",
                    release_distance,
                )
                return tau
            error = log3((rot_d[i] if turning else r_d) @ rot.T)
            object_wrench(
                feed_force[i], pos, vel, rot, omega, inertia, gains[0], gains[1], gains[2],
                gains[3], error, alpha_d[i], omega_d[i], known_torque[i], wrench,
            )  # fmt: skip
            if n_active == 2 and not soft:  # two point contacts: no moment about their line
                if abs(drop_line_torque(points, depth, pos, wrench)) > 1e-9:  # [N m]
                    stats.dropped_torque += 1
            t0 = clock()
            try:  # the hand-over's bounds and contact set (may update active)
                forces[:] = phases.solve(  # type: ignore[union-attr]
                    float(times[i]), allocator, points, -normals, wrench, pos, touching,
                    active, forces, diagnosing and not stats.failures,
                )  # fmt: skip
            except InfeasibleGraspError as e:
                failed(e, active)
            stats.solve_ns.append(clock() - t0)
            stats.solves += 1
            tau += jac_t @ forces_flat
            return tau

        if phases is not None:
            return switching
        # The same step cut where a lockstep batch calls the compiled parts for
        # every run at once (multifinger.simulation.lockstep): ``before``, then
        # grasp_command(i, *args[:2], released, *args[2:]), ``allocate``, then
        # qp_solve_every(*every, *fixed) and ``settle`` (RUN_KERNEL), ``finish``.
        rot_error = np.zeros(3)

        def before(i: int, out: np.ndarray) -> np.ndarray:
            tau = inner(i, out)
            rot_error[:] = log3((rot_d[i] if turning else r_d) @ rot.T)
            return tau

        def allocate(outcome: int, touching: int) -> int:
            if outcome >= TOO_FEW:
                forces[:] = 0.0
                if outcome == LEFT:
                    stats.released = True
                    log.warning(
                        "the object left its target by more than %g m: the grasp lets go",
                        release_distance,
                    )
                return NOTHING_ALLOCATED
            if outcome == ALLOCATE_DROPPED:
                stats.dropped_torque += 1
            if touching == n_tips and every_arguments is not None:
                if every_arguments() is not None:
                    return RUN_KERNEL
            solve_now(touching)
            return ALLOCATED

        def settle(outcome: int, exitflag: int, ns: int) -> None:
            t0 = clock()
            if outcome != SOLVED:
                try:
                    allocator.every_unsolved(  # type: ignore[attr-defined]
                        outcome, exitflag, points, normals, wrench, pos, forces,
                        diagnosing and not stats.failures,
                    )  # fmt: skip
                except InfeasibleGraspError as e:
                    failed(e, depth > 0.0)
            stats.solve_ns.append(ns + clock() - t0)
            stats.solves += 1

        def finish(tau: np.ndarray) -> None:
            tau += jac_t @ forces_flat

        every_arguments = getattr(allocator, "every_arguments", None)
        kernel.lockstep = GraspSteps(  # type: ignore[attr-defined]
            before, allocate, settle, finish, stats, every_arguments,
            (depth, min_contacts),
            (pos, vel, rot, omega, p_d, release_sq, feed_force, inertia, gains, rot_error,
             alpha_d, omega_d, known_torque, soft, points, wrench),
            (points, normals, pos, wrench, forces),
        )  # fmt: skip
        return kernel

    def tracked(self, plan: ControlPlan) -> ControlPlan:
        """The hand reference actually tracked for ``plan``: moved with the object's target."""
        bound = getattr(self, "_tracked", None)
        if bound is not None and bound[0] is plan:
            return bound[1]
        return plan

    def follow(
        self,
        plan: ControlPlan,
        p_d: np.ndarray,
        v_d: np.ndarray,
        a_d: np.ndarray,
        turn: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> ControlPlan:
        r"""The hand's plan moved with the object's target.

        Where the object's target has moved by :math:`\Delta(t) = p_d(t) - p_d(0)`,
        every fingertip's reference moves by the same :math:`\Delta` (the
        grasp travels with the object): the joint reference becomes the IK
        solution of :math:`FK(q_d(t)) + \Delta(t)`
        (:func:`~multifinger.trajectory.solve_fingertips`, least squares where a
        finger cannot follow exactly), with :math:`\dot q_d + J^+ \dot p_d` and
        :math:`\ddot q_d + J^+ \ddot p_d` (the :math:`\dot J` terms neglected).
        Without this the joint loop would pull the fingers back to where the
        grasp started.

        With a turning target (``turn`` = :math:`R_d, \omega_d, \dot\omega_d`
        and :math:`T` per step, see :meth:`ObjectTrajectory.turned`) each
        fingertip rides on the object's desired pose: its reference is
        :math:`p_d + L`, with the lever :math:`L` of :func:`rolling_levers`
        (the fingertip spheres do not spin, so a sticking contact rolls them
        over the surface by :math:`r\,T \times n_0`; moving their centres
        rigidly with the object would drag the contacts by :math:`r\theta`,
        which turned a TriFinger cube 5.6 deg past a 25 deg goal), and
        :math:`\dot p_d + \dot L`, :math:`\ddot p_d + \ddot L` mapped through
        :math:`J^+` the same way (the hand plan's own fingertip velocity is
        not rotated: it is zero while a grasp holds). The normals
        :math:`n_0` are the object's at the hand plan's fingertips, the
        object at its start pose (:attr:`shape`).
        """
        if turn is not None:
            return self._follow_pose(plan, p_d, v_d, a_d, turn)
        shift = p_d - self.target.position
        moving = np.abs(shift).max(axis=1) > 0.0
        # where the IK of this block's first step starts (the simulator restores the
        # memory of the step the block starts at before binding it: see state())
        before = getattr(self, "_ik_before", None)
        self._moving = moving
        if not moving.any():
            return plan
        nf = self.model.n_fingers
        x_d, xd_d = plan.x_d + shift[:, None], plan.xdot_d + v_d[:, None]
        tip_v = np.repeat(v_d[:, None, :], nf, axis=1)
        tip_a = np.repeat(a_d[:, None, :], nf, axis=1)
        self._hold_parked(plan, x_d, xd_d, tip_v, tip_a)
        q_d, qd_d, qdd_d = self._ik_along(plan, moving, x_d, tip_v, tip_a, before)
        return self._parked_plan(ControlPlan(plan.t, q_d, qd_d, qdd_d, x_d, xd_d), plan)

    def _hold_parked(self, plan: ControlPlan, *tips: np.ndarray) -> None:
        """The parked fingertips' targets back to the hand plan's; their rates to zero.

        ``tips`` are the followed targets ``x_d``, ``xdot_d`` and the fingertip
        velocity and acceleration terms (K, N, 3), changed in place.
        """
        if not self.parked:
            return
        idx = list(self.parked)
        x_d, xd_d, tip_v, tip_a = tips
        x_d[:, idx], xd_d[:, idx] = plan.x_d[:, idx], plan.xdot_d[:, idx]
        tip_v[:, idx] = 0.0
        tip_a[:, idx] = 0.0

    def _parked_plan(self, moved: ControlPlan, plan: ControlPlan) -> ControlPlan:
        """``moved`` with the parked fingers' joints exactly the hand plan's."""
        for k in self.parked:
            sl = self.model.finger_slices[k]
            moved.q_d[:, sl] = plan.q_d[:, sl]
            moved.v_d[:, sl] = plan.v_d[:, sl]
            moved.a_d[:, sl] = plan.a_d[:, sl]
        return moved

    def _ik_along(
        self,
        plan: ControlPlan,
        moving: np.ndarray,
        x_d: np.ndarray,
        tip_v: np.ndarray,
        tip_a: np.ndarray,
        before: tuple[np.ndarray, np.ndarray] | None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The joint plan whose fingertips follow ``x_d`` (K, N, 3) where ``moving``.

        Each moving step's IK starts from the previous step's solution moved by
        the hand plan's own change (across blocks too, from ``before``: a run in
        chunks is the whole run), so it converges in two or three Gauss–Newton
        steps; the fingertip velocities and accelerations ``tip_v``, ``tip_a``
        map to the joints through the pseudo-inverse of the answer's Jacobian,
        finger by finger (:func:`~multifinger.trajectory.numeric_ik.fingertip_pinv`).
        """
        model = self.model
        q_d, qd_d, qdd_d = plan.q_d.copy(), plan.v_d.copy(), plan.a_d.copy()
        jac = np.empty((3 * model.n_fingers, model.nv))
        settled, pinv = -2, None  # the last step whose IK ended where its Jacobian was taken
        for k in np.flatnonzero(moving):
            if (
                k > 0
                and settled == k - 1
                and (x_d[k] == x_d[k - 1]).all()
                and (plan.q_d[k] == plan.q_d[k - 1]).all()
            ):  # the same targets from the same start: the same answer, bit for bit
                q_d[k] = q_d[k - 1]
                settled = k
            else:
                if k > 0:
                    guess, previous = (q_d[k - 1] if moving[k - 1] else None), plan.q_d[k - 1]
                else:
                    guess, previous = before if before is not None else (None, None)
                start = q_d[k] if guess is None else guess + (plan.q_d[k] - previous)
                q, answer, _ = gauss_newton(model, start, x_d[k], 1e-10, 20, 1e-8, 1e-13, jac)
                settled = k if answer in (REACHED, LEAST_SQUARES) else -2
                pinv = fingertip_pinv(jac, model.finger_slices)
                q_d[k] = q
            qd_d[k] += pinv @ tip_v[k].reshape(-1)
            qdd_d[k] += pinv @ tip_a[k].reshape(-1)
        return q_d, qd_d, qdd_d

    def _follow_pose(
        self,
        plan: ControlPlan,
        p_d: np.ndarray,
        v_d: np.ndarray,
        a_d: np.ndarray,
        turn: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    ) -> ControlPlan:
        """:meth:`follow` for a target that turns as well as moves."""
        rot_d, omega_d, alpha_d, turned = turn
        start_p, start_r = self.target.position, self.target.rotation
        relative = rot_d @ start_r.T  # (K, 3, 3): how far the target has turned
        shift = p_d - start_p
        angle = np.abs(relative - np.eye(3)).max(axis=(1, 2))
        moving = (np.abs(shift).max(axis=1) > 0.0) | (angle > 0.0)
        before = getattr(self, "_ik_before", None)
        self._moving = moving
        if not moving.any():
            return plan
        # each fingertip's lever from the object's desired centre (K, N, 3), and its motion
        offsets = plan.x_d - start_p
        if self.shape is not None:  # the outward normals at the planned fingertips
            _, _, normals = self.shape.sphere_contact(
                start_p, start_r, plan.x_d.reshape(-1, 3), 0.0
            )
            normals = normals.reshape(offsets.shape)
        else:
            normals = offsets / np.maximum(np.linalg.norm(offsets, axis=2, keepdims=True), 1e-12)
        lever, rate, curve = rolling_levers(
            relative, turned, omega_d, alpha_d, offsets, normals, self.tip_radii
        )
        tip_v = v_d[:, None, :] + rate
        tip_a = a_d[:, None, :] + curve
        x_d = np.where(moving[:, None, None], p_d[:, None, :] + lever, plan.x_d)
        xd_d = np.where(
            moving[:, None, None],
            np.einsum("kij,knj->kni", relative, plan.xdot_d) + tip_v,
            plan.xdot_d,
        )
        self._hold_parked(plan, x_d, xd_d, tip_v, tip_a)
        q_d, qd_d, qdd_d = self._ik_along(plan, moving, x_d, tip_v, tip_a, before)
        return self._parked_plan(ControlPlan(plan.t, q_d, qd_d, qdd_d, x_d, xd_d), plan)

    def describe(self) -> dict[str, object]:
        """The inner controller, the object gains and the allocator."""
        return {
            **self.hand.describe(),
            "controller": type(self).__name__,
            "object_gains": {
                "kp": self.gains.kp,
                "kv": self.gains.kv,
                "kr": self.gains.kr,
                "kw": self.gains.kw,
            },
            "allocation": self.allocator.name,
            "solver": self.allocator.solver,
            "on_infeasible": self.on_infeasible,
            "contact_type": "soft" if self.allocator.soft else "point",
            **({} if self.phases is None else {"contact_phases": len(self.phases.phases)}),
        }


__all__ = ["AllocationStats", "GraspController", "ObjectGains", "counting_failures_only"]
