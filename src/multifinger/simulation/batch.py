"""Lockstep simulation of many controller variants at once (the GA's inner loop).

A genetic algorithm evaluates a whole population of impedance gains on the
same scenario. :class:`BatchSimulator` advances all P closed loops together:
the rigid-body dynamics go through Pinocchio's batched ``rneaInParallel`` and
``abaInParallel`` over a :class:`pinocchio.ModelPool`, and the fingertip
kinematics of the planar fingers are vectorised over the batch in numpy from
the model's joint placements. The control law is the controller's own
(:meth:`~multifinger.control.Controller.bind_batch`), and the physics are those
of :class:`Simulator` (same contact, noise and semi-implicit Euler step); a
test holds the two equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from multifinger import validation as v
from multifinger.contact.contact_model import ContactModel
from multifinger.control.controller import BatchControlIO, Controller, ControlPlan
from multifinger.control.gains import IMPEDANCE_GAIN_NAMES
from multifinger.exceptions import ModelError, NotBatchableError, SpecError
from multifinger.jit import jit
from multifinger.model.hand_model import HandModel
from multifinger.model.planar_kernels import add_jt, planar_tips, torque_bound
from multifinger.resource_limits import check_log_memory
from multifinger.simulation.driver import CHECK_EVERY, healthy
from multifinger.simulation.noise import ForceNoise
from multifinger.simulation.plant_limits import PlantLimits
from multifinger.simulation.simulator import DEFAULT_DT, DEFAULT_VELOCITY_LIMIT, MAX_STEPS
from multifinger.simulation.stages.limits import saturated, with_stop
from multifinger.trajectory import JointTrajectory, fingertip_reference

_TOL = 1e-12
#: Log shapes :meth:`BatchSimulator.run` keeps with ``reuse_buffers`` (9 MB each for
#: a 15-run chunk of Test 2): a GA's chunks differ by the runs eq. (74) screens out.
_LOG_SHAPES = 4


@jit
def advance(
    state: np.ndarray,
    acc: np.ndarray,
    acc_more: np.ndarray,
    h: float,
    limit: float,
    row: int,
    first_bad: np.ndarray,
    q_log: np.ndarray,
    lengths: np.ndarray,
    origins: np.ndarray,
    x_axes: np.ndarray,
    y_axes: np.ndarray,
    tips: np.ndarray,
    jac: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """One semi-implicit Euler step of P runs in place, checked, logged, then their kinematics.

    ``v += a h`` with ``a = acc + acc_more`` (the acceleration in two parts,
    or ``acc_more`` zero), then ``q += v h`` on ``state`` (2, P, n); the new positions
    are written to ``q_log[row]``; :func:`~multifinger.simulation.simulator.healthy`'s
    rule (finite, every joint speed < ``limit``) is applied to it, and
    ``row`` goes into ``first_bad`` for runs that break it for the first
    time (``first_bad < 0``); last, the fingertips and Jacobian blocks of the
    new state (:func:`~multifinger.model.planar_kernels.planar_tips`).
    """
    q, vel = state[0], state[1]
    n_runs, n = q.shape
    for p in range(n_runs):
        ok = True
        for j in range(n):
            vel[p, j] += (acc[p, j] + acc_more[p, j]) * h
            q[p, j] += vel[p, j] * h
            q_log[row, p, j] = q[p, j]
            if not (math.isfinite(q[p, j]) and abs(vel[p, j]) < limit):
                ok = False
        if not ok and first_bad[p] < 0:
            first_bad[p] = row
    planar_tips(q, vel, lengths, origins, x_axes, y_axes, tips, jac)


@jit
def plant_torques(
    tau: np.ndarray,
    q: np.ndarray,
    vel: np.ndarray,
    effort: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    stiffness: np.ndarray,
    damping: np.ndarray,
    force: np.ndarray,
    jac: np.ndarray,
    out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """The torques that drive the plant of P runs: limited motor torques less ``J^T F``.

    As :class:`Simulator`: each torque saturates at ``±effort``, every joint
    beyond an end adds its limit spring ``-k o - d v`` (``o`` the signed
    penetration), and the contact's reaction ``J^T F`` is subtracted; the
    same operations in the same order as the single run. Without limits pass
    ``effort = upper = inf`` and ``lower = -inf``; without contact, zero forces.

    Args:
        tau: Commanded torques (P, 3 N) [N m]; the applied (limited) torques
            are written back.
        q: Joint positions (P, 3 N) [rad].
        vel: Joint velocities (P, 3 N) [rad/s].
        effort: Motor limits (3 N,) [N m].
        lower: Lower joint limits (3 N,) [rad].
        upper: Upper joint limits (3 N,) [rad].
        stiffness: Limit springs (3 N,) [N m/rad].
        damping: Limit dampers (3 N,) [N m s/rad].
        force: Fingertip forces on the object (P, N, 3) [N].
        jac: Jacobian blocks (P, N, 3, 3).
        out: Output (P, 3 N) [N m].
    """
    n_runs, n = tau.shape
    for p in range(n_runs):
        for i in range(n):
            t = saturated(tau[p, i], effort[i])  # the single run's law (LimitStage's)
            t = with_stop(t, q[p, i], vel[p, i], lower[i], upper[i], stiffness[i], damping[i])
            tau[p, i] = t
    add_jt(tau, -1.0, force, jac, out)


@jit
def split_plant_torques(
    extra: np.ndarray,
    q: np.ndarray,
    vel: np.ndarray,
    acc: np.ndarray,
    plant: np.ndarray,
    force: np.ndarray,
    jac: np.ndarray,
    doomed: np.ndarray,
    out: np.ndarray,
    explicit: np.ndarray,
) -> int:  # pragma: no cover - compiled
    r"""The plant's torques beyond inverse dynamics for a law in computed-torque form.

    With :math:`\tau = ID(q, \dot q, a) + \tau_e` commanded and no motor
    saturating, the plant applies :math:`\tau` plus the joint-stop springs
    (as :func:`plant_torques`), so its acceleration is :math:`a + M^{-1} x`
    with :math:`x = \tau_e - k o - d \dot q - J^T F`, written to ``out``.
    Whether a motor may saturate is decided without :math:`ID`: from
    :func:`~multifinger.model.planar_kernels.torque_bound`, an upper bound on
    :math:`|ID|` at the commanded ``acc``.

    Args:
        extra: :math:`\tau_e` (P, 3 N) [N m].
        q: Joint positions (P, 3 N) [rad].
        vel: Joint velocities (P, 3 N) [rad/s].
        acc: The commanded accelerations :math:`a` (P, 3 N) [rad/s^2].
        plant: Per joint (11, 3 N): the effort limits, lower and upper
            limits, stop stiffness and damping of :func:`plant_torques`, then
            the :class:`PlanarFingers` lengths, masses, com_radii, izz and
            armature (flattened finger-major), last the norm of gravity's
            component in the joint's finger plane [m/s^2].
        force: Fingertip forces on the object (P, N, 3) [N].
        jac: Jacobian blocks (P, N, 3, 3).
        doomed: First bad step of each run (P,), -1 if none: a run that broke
            the divergence rule is flagged whatever it does next, so it is
            never sent to the explicit path.
        out: :math:`x` (P, 3 N) [N m].
        explicit: Output (P,): True for the runs whose motors may saturate (or
            whose values are not finite); their ``out`` is not meaningful and
            the caller computes their torques themselves.

    Returns:
        The number of such runs.
    """
    n_runs, n = extra.shape
    n_fingers = n // 3
    effort, lower, upper, stiffness, damping = plant[0], plant[1], plant[2], plant[3], plant[4]
    lengths = plant[5].reshape((n_fingers, 3))
    masses = plant[6].reshape((n_fingers, 3))
    com_radii = plant[7].reshape((n_fingers, 3))
    izz = plant[8].reshape((n_fingers, 3))
    armature = plant[9].reshape((n_fingers, 3))
    gravity = plant[10]
    bound = np.empty(3)
    count = 0
    for p in range(n_runs):
        ok = True
        for f in range(n_fingers):
            g = gravity[3 * f]
            torque_bound(vel, acc, p, f, lengths, masses, com_radii, izz, armature, g, bound)
            for i in range(3):
                j = 3 * f + i
                t = extra[p, j]
                if not (bound[i] * (1.0 + 1e-9) + abs(t) <= effort[j]):
                    ok = False
                t = with_stop(t, q[p, j], vel[p, j], lower[j], upper[j], stiffness[j], damping[j])
                out[p, j] = t
        explicit[p] = not ok and doomed[p] < 0
        count += explicit[p]
    add_jt(out, -1.0, force, jac, out)
    return count


@dataclass(frozen=True)
class PlanarFingers:
    """Geometry of a hand whose fingers are planar chains of three z-revolutes.

    Read from the Pinocchio model's joint and frame placements (not from a
    spec), so it describes exactly what the single-run simulator simulates.

    Attributes:
        lengths: Joint-to-joint and joint-to-tip distances (N, 3) [m].
        origins: MCP joint positions in the hand base frame (N, 3) [m].
        x_axes: Each finger's stretched direction in the hand base frame (N, 3).
        y_axes: Each finger's flexion direction in the hand base frame (N, 3).
        masses: Link masses (N, 3) [kg].
        com_radii: In-plane distance of each link's centre of mass from its
            joint axis (N, 3) [m].
        izz: Each link's inertia about the axis through its centre of mass
            (N, 3) [kg m^2].
        armature: Rotor inertia of each joint (N, 3) [kg m^2].
    """

    lengths: np.ndarray
    origins: np.ndarray
    x_axes: np.ndarray
    y_axes: np.ndarray
    masses: np.ndarray
    com_radii: np.ndarray
    izz: np.ndarray
    armature: np.ndarray

    def in_plane(self, vector: np.ndarray) -> np.ndarray:
        """Norm of ``vector``'s component in each finger's plane, per joint (3 N,)."""
        normals = np.cross(self.x_axes, self.y_axes)
        along = normals @ np.asarray(vector, dtype=float)
        planar = np.linalg.norm(vector - along[:, None] * normals, axis=1)
        return np.repeat(planar, 3)

    @classmethod
    def from_model(cls, hand: HandModel) -> PlanarFingers:
        """Extract the planar geometry, or raise if the hand is not of that kind.

        Raises:
            ModelError: If a finger is not three z-revolutes in a row whose
                placements are pure translations along the previous link's x,
                ending in a tip frame on that axis.
        """
        m = hand.model
        lengths, origins, xs, ys, inertial = [], [], [], [], []
        for name, fid, sl in zip(hand.tip_frames, hand.tip_frame_ids, hand.finger_slices):
            joints = [j for j in range(1, m.njoints) if sl.start <= m.joints[j].idx_v < sl.stop]
            ok = len(joints) == 3 and all(m.joints[j].shortname() == "JointModelRZ" for j in joints)
            ok = ok and m.parents[joints[1]] == joints[0] and m.parents[joints[2]] == joints[1]
            ok = ok and m.frames[fid].parentJoint == joints[2]
            placements = [m.jointPlacements[joints[1]], m.jointPlacements[joints[2]]]
            placements.append(m.frames[fid].placement)
            for p in placements if ok else []:
                t = p.translation
                ok = ok and np.allclose(p.rotation, np.eye(3), atol=_TOL)
                ok = ok and abs(t[1]) < _TOL and abs(t[2]) < _TOL and t[0] > 0.0
            if not ok or m.parents[joints[0]] != 0:
                raise ModelError(
                    f"finger {name!r} is not a planar chain of three z-revolutes with its tip "
                    "on the last link's x axis: the batched simulator supports generated "
                    "hands (HandModel.from_spec); use the single-run Simulator instead"
                )
            base = m.jointPlacements[joints[0]]
            lengths.append([p.translation[0] for p in placements])
            origins.append(base.translation.copy())
            xs.append(base.rotation[:, 0].copy())
            ys.append(base.rotation[:, 1].copy())
            links = [m.inertias[j] for j in joints]
            inertial.append(
                [
                    [b.mass for b in links],
                    [math.hypot(b.lever[0], b.lever[1]) for b in links],
                    [b.inertia[2, 2] for b in links],
                    [m.armature[m.joints[j].idx_v] for j in joints],
                ]
            )
        masses, radii, izz, armature = np.array(inertial).transpose(1, 0, 2)
        return cls(
            np.array(lengths),
            np.array(origins),
            np.array(xs),
            np.array(ys),
            np.ascontiguousarray(masses),
            np.ascontiguousarray(radii),
            np.ascontiguousarray(izz),
            np.ascontiguousarray(armature),
        )


@dataclass
class BatchResult:
    """Time series of P lockstep runs (K samples, n joints, N fingertips).

    Attributes:
        t: Time (K,) [s].
        q: Joint positions (P, K, n) [rad].
        tip_positions: (P, K, N, 3) [m].
        tip_velocities: (P, K, N, 3) [m/s].
        measured_force: Force the controller measured (P, K, N, 3) [N].
        tip_ref: Desired fingertip positions (K, N, 3) [m].
        tip_vel_ref: Desired fingertip velocities (K, N, 3) [m/s].
        diverged: Which runs diverged (P,); their series after the divergence
            are not meaningful.
        diverged_step: First bad step of each diverged run (-1 if none): the
            step :class:`Simulator` would name in its SimulationDivergedError
            (same check schedule).
        steps: Simulated steps per run.
        explicit_torque_steps: Run-steps (summed over the runs) at which the
            torques were computed explicitly (inverse then forward dynamics),
            because a motor might saturate or the law has no computed-torque
            form; at the others one forward-dynamics call did
            (:meth:`BatchSimulator.run`).
    """

    t: np.ndarray
    q: np.ndarray
    tip_positions: np.ndarray
    tip_velocities: np.ndarray
    measured_force: np.ndarray
    tip_ref: np.ndarray
    tip_vel_ref: np.ndarray
    diverged: np.ndarray
    diverged_step: np.ndarray
    steps: int
    explicit_torque_steps: int = 0


class BatchSimulator:
    """P closed loops that differ only in their impedance gains, advanced together.

    The control law is the controller's own, through
    :meth:`~multifinger.control.Controller.bind_batch`: the runs are exactly
    what :class:`Simulator` would compute with that controller and each row
    of gains; a controller without a batched form is refused with
    :class:`~multifinger.exceptions.NotBatchableError`. The controller's
    model is the plant (no mismatch): the batched evaluation is for tuning on
    a known hand. The plant's geometry and inertia are read when the
    simulator is made (as are the model copies of its pools, except that a
    change of gravity is noticed): edit the model before, not after.

    Args:
        plant: The hand (generated: planar fingers).
        controller: The controller whose law every run follows (its model must
            be ``plant``).
        reference: Joint reference (shared).
        contact: Contact model (shared), or None.
        dt: Control period [s].
        noise: Noise on the measured force (the same sequence for every run), or None.
        limits: Torque saturation and joint-limit springs, applied as
            :class:`Simulator` applies them, or None (ideal motors, unlimited joints).
        velocity_limit: Joint speed that marks a run as diverged [rad/s].

    Raises:
        ModelError: If the hand's fingers are not planar chains.
        NotBatchableError: If the controller has no batched form or does not
            model the plant.
    """

    def __init__(
        self,
        plant: HandModel,
        controller: Controller,
        reference: JointTrajectory,
        contact: ContactModel | None = None,
        *,
        dt: float = DEFAULT_DT,
        noise: ForceNoise | None = None,
        limits: PlantLimits | None = None,
        velocity_limit: float = DEFAULT_VELOCITY_LIMIT,
    ) -> None:
        self.plant = plant
        self.fingers = PlanarFingers.from_model(plant)
        if controller.model is not plant:
            raise NotBatchableError(
                "the batched simulator needs a controller whose model is the plant (no "
                "model mismatch): use the single-run Simulator"
            )
        if type(controller).bind_batch is Controller.bind_batch:
            controller.bind_batch(None, None, None)  # type: ignore[arg-type]  # raises
        self.controller = controller
        self.reference = reference
        self.contact = contact
        self.dt = v.in_range(dt, "dt", 1e-6, 0.1, "s")
        self.noise = noise
        if limits is not None and limits.effort.shape != (plant.nq,):
            raise SpecError("limits", limits.effort.shape, f"must have {plant.nq} joints")
        self.limits = limits
        self.velocity_limit = v.positive(velocity_limit, "velocity_limit", "rad/s")
        if reference.n_joints != plant.nq:
            raise SpecError(
                "reference", f"<{reference.n_joints} joints>", f"must have {plant.nq} joints"
            )
        self._pools: dict[tuple[int, tuple[float, ...] | None], pin.ModelPool] = {}
        self._logs: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}

    def _pool(self, size: int, gravity: bool = True) -> pin.ModelPool:
        r"""A pool of ``size`` copies of the plant (made again if its gravity changed).

        With ``gravity=False`` the copies have no gravity, so that forward
        dynamics at rest is :math:`M(q)^{-1}\tau`.
        """
        g = tuple(self.plant.gravity_vector) if gravity else None
        key = (size, g)
        if key not in self._pools:
            model = self.plant.model
            if not gravity:
                model = pin.Model(model)
                model.gravity = pin.Motion.Zero()
            self._pools[key] = pin.ModelPool(model, size)
        return self._pools[key]

    def warm_up(self, q0: np.ndarray | None = None) -> BatchResult:
        """Load every compiled kernel :meth:`run` may call (from numba's disk cache).

        For a process about to fork workers: they inherit the kernels instead
        of each loading them in its first chunk. Runs one step of two runs
        (returned; with one, numpy would call the strided views of the
        buffers contiguous and numba compile other variants than a chunk
        uses), then :func:`plant_torques` as the two-call path and the
        explicit rows call it, which a run whose motors never saturate does
        not reach.
        """
        runs = 2
        result = self.run(np.zeros((runs, len(IMPEDANCE_GAIN_NAMES))), self.dt, q0)
        n, nf = self.plant.nq, self.plant.n_fingers
        state, tips, tau = np.zeros((2, runs, n)), np.zeros((runs, 3, nf, 3)), np.zeros((runs, n))
        bounds = (np.full(n, np.inf), np.full(n, -np.inf), np.full(n, np.inf), *np.zeros((2, n)))
        jac = np.zeros((runs, nf, 3, 3))
        for force in (tips[:, 2], np.zeros((runs, nf, 3))):  # a strided view, gathered rows
            plant_torques(tau, state[0], state[1], *bounds, force, jac, tau)
        return result

    def run(
        self,
        gains: np.ndarray,
        duration: float,
        q0: np.ndarray | None = None,
        *,
        reuse_buffers: bool = False,
    ) -> BatchResult:
        """Simulate one run per row of ``gains`` from ``q0`` at rest.

        Args:
            gains: Impedance gains (P, 4) in the order ``kf1, kf2, kp, kv``.
            duration: Simulated time [s]; ``round(duration/dt) + 1`` samples.
            q0: Initial joint angles (default the reference at t = 0).
            reuse_buffers: Log into buffers this simulator keeps for the shape
                (steps, P) (the last few shapes) instead of new arrays. A GA
                generation's 11 MB of fresh logs cost ~3000 page faults (~10 %
                of the run); with reuse the result's arrays are **overwritten
                by the next reusing run of the same shape**, so consume it
                first (as the tuning evaluator does).

        Returns:
            The series of every run.
        """
        g = np.asarray(gains, dtype=float)
        if g.ndim != 2 or g.shape[1] != len(IMPEDANCE_GAIN_NAMES) or len(g) < 1:
            raise SpecError("gains", g.shape, f"must be (P, 4) in the order {IMPEDANCE_GAIN_NAMES}")
        duration = v.in_range(duration, "duration", 0.0, 1e5, "s")
        plant, fingers = self.plant, self.fingers
        n, nf, batch, dt = plant.nq, plant.n_fingers, len(g), self.dt
        steps = round(duration / dt) + 1
        if steps * batch > MAX_STEPS:
            raise SpecError(
                "duration",
                duration,
                f"must be <= {MAX_STEPS / batch * dt:g} s for {batch} runs at dt = {dt:g} s",
            )
        # Before anything is allocated: the logs (q and the fingertips per run and
        # step) and the plan (q, v, a and the fingertips' references per step).
        check_log_memory(
            8 * steps * (batch * (n + 9 * nf) + 3 * n + 6 * nf),
            steps * batch,
            steps,
            what=f"the {batch} runs",
            advice="shorten the runs (--duration) or evaluate fewer at once (a smaller "
            "population, more workers)",
        )
        t = np.arange(steps) * dt
        q_d, v_d, a_d = self.reference.sample(t)
        x_d, xdot_d = fingertip_reference(plant, self.reference, t)
        plan = ControlPlan(t, q_d, v_d, a_d, x_d, xdot_d)
        noise = self.noise.sample(steps, nf) if self.noise is not None else None

        # Joint state (2, P, n): positions then velocities.
        state = np.empty((2, batch, n))
        state[0] = q_d[0] if q0 is None else np.asarray(q0, dtype=float)
        state[1] = 0.0
        q, vel = state[0], state[1]
        acc = np.zeros((batch, n))
        tau = np.zeros((batch, n))
        plant_tau = np.zeros((batch, n))
        # Work buffers the kernels are bound to: the fingertips (P, 3, N, 3) =
        # positions, velocities, contact forces; what the controller measures
        # (its own buffer when the force is noisy); each finger's Jacobian block.
        tips = np.zeros((batch, 3, nf, 3))
        sensed = tips if noise is None else np.zeros((batch, 3, nf, 3))
        jac = np.zeros((batch, nf, 3, 3))
        pool = self._pool(batch)
        io = BatchControlIO(q=q, v=vel, tips=sensed, jacobian_blocks=jac, pool=pool)
        # The closed loop's acceleration. A law in computed-torque form on the
        # plant's own model, with motors that do not saturate, gives
        # a + M^-1 (tau_e - J^T F) exactly (Controller.bind_batch_computed_torque):
        # one forward-dynamics call, on the gravity-free plant at rest (M^-1 x).
        # Otherwise the torques, limited as the motors and joint stops allow, and ABA.
        split = self.controller.bind_batch_computed_torque(plan, io, g)
        control = self.controller.bind_batch(plan, io, g) if split is None else None
        # Logs, step-major so that each step writes contiguous blocks; the
        # positions get one row more (the state after the last step).
        if reuse_buffers:
            key = (steps, batch)
            if key not in self._logs:
                if len(self._logs) >= _LOG_SHAPES:  # a GA's chunks come in a few sizes
                    self._logs.pop(next(iter(self._logs)))
                self._logs[key] = (
                    np.empty((steps + 1, batch, n)),
                    np.empty((steps, batch, 3, nf, 3)),
                )
            q_log, tip_log = self._logs[key]
        else:
            q_log, tip_log = np.empty((steps + 1, batch, n)), np.empty((steps, batch, 3, nf, 3))
        diverged = np.zeros(batch, dtype=bool)
        diverged_step = np.full(batch, -1)
        # First sample index at which each run broke the divergence rule (-1: none).
        first_bad = np.where(healthy(q, vel, self.velocity_limit), -1, 0)
        check_from = 0

        lengths, origins = fingers.lengths, fingers.origins
        x_axes, y_axes = fingers.x_axes, fingers.y_axes
        geometry = (lengths, origins, x_axes, y_axes)
        h, limit = dt, self.velocity_limit
        pos, tipv, force = tips[:, 0], tips[:, 1], tips[:, 2]
        contact_kernel = (
            self.contact.forces_kernel(pos, tipv, force) if self.contact is not None else None
        )
        q_t, v_t, tau_t, acc_t = q.T, vel.T, plant_tau.T, acc.T
        aba_parallel = pin.abaInParallel
        limits = self.limits
        if limits is not None:
            bounds = (limits.effort, limits.lower, limits.upper, limits.stiffness, limits.damping)
        else:  # no limit ever binds: the kernel's clamps and springs are exact no-ops
            inf, zero = np.full(n, np.inf), np.zeros(n)
            bounds = (inf, -inf, inf, zero, zero)
        acc_more = np.zeros((batch, n))  # M^-1 x in the split form, else 0
        free_pool = self._pool(batch, gravity=False) if split is not None else None
        rest_t, rhs_t, more_t = np.zeros((batch, n)).T, plant_tau.T, acc_more.T
        extra = np.zeros((batch, n))
        inertial = (lengths, fingers.masses, fingers.com_radii, fingers.izz, fingers.armature)
        constants = np.vstack(  # split_plant_torques' plant
            [*bounds, *(a.ravel() for a in inertial), fingers.in_plane(plant.gravity_vector)]
        )
        explicit = np.zeros(batch, dtype=bool)
        explicit_runs = 0  # run-steps at which a motor might saturate: torques computed
        rnea_parallel = pin.rneaInParallel

        def explicit_step(rows: np.ndarray) -> None:
            """The runs ``rows`` from their torques: ID(q, v, a) + tau_e, limited, then ABA.

            ``acc[rows]`` holds the law's accelerations on entry and the
            plant's on exit (``acc_more[rows]`` zeroed). The runs are gathered
            into a compact batch for the pool calls, so each run's numbers are
            the same however many others take this path.
            """
            qs, vs, a_x = q[rows], vel[rows], acc[rows]
            tau_x, out_x = np.empty_like(qs), np.empty_like(qs)
            rnea_parallel(1, pool, qs.T, vs.T, a_x.T, tau_x.T)
            tau_x += extra[rows]
            plant_torques(tau_x, qs, vs, *bounds, force[rows], jac[rows], out_x)
            aba_parallel(1, pool, qs.T, vs.T, out_x.T, a_x.T)
            acc[rows] = a_x
            acc_more[rows] = 0.0

        q_log[0] = q
        planar_tips(q, vel, lengths, origins, x_axes, y_axes, tips, jac)
        with np.errstate(all="ignore"):
            for k in range(steps):
                if contact_kernel is not None:
                    contact_kernel()
                if noise is not None:
                    sensed[:] = tips
                    sensed[:, 2] += noise[k]
                tip_log[k] = tips
                if split is not None:
                    split(k, acc, extra)  # a and tau_e
                    n_explicit = split_plant_torques(
                        extra, q, vel, acc, constants, force, jac, first_bad, plant_tau,
                        explicit,
                    )  # fmt: skip
                    if n_explicit < batch:
                        aba_parallel(1, free_pool, q_t, rest_t, rhs_t, more_t)  # M^-1 x
                    if n_explicit:  # a motor may saturate: tau = ID(q, v, a) + tau_e, limited
                        explicit_runs += n_explicit
                        explicit_step(np.flatnonzero(explicit))
                else:
                    control(k, tau)
                    # The plant: the motors give what they can, the joints stop at
                    # their ends, and the contact's reaction J^T F pushes back.
                    plant_torques(tau, q, vel, *bounds, force, jac, plant_tau)
                    aba_parallel(1, pool, q_t, v_t, tau_t, acc_t)
                advance(
                    state, acc, acc_more, h, limit, k + 1, first_bad, q_log, *geometry, tips, jac
                )
                if k - check_from >= CHECK_EVERY or k == steps - 1:
                    # Simulator's schedule: the runs that broke the rule in rows
                    # check_from..k + 1 are flagged (and parked, so that NaN
                    # does not spread) together, at their first bad row.
                    bad = (first_bad >= 0) & ~diverged
                    if bad.any():
                        diverged_step[bad] = first_bad[bad]
                        diverged |= bad
                        q[bad], vel[bad] = q_d[0], 0.0
                        q_log[k + 1] = q
                        planar_tips(q, vel, lengths, origins, x_axes, y_axes, tips, jac)
                    check_from = k + 1
        q_log = q_log[:steps].transpose(1, 0, 2)  # (P, K, n)
        tip_log = tip_log.transpose(1, 0, 2, 3, 4)  # (P, K, 3, N, 3)
        pos_log, vel_log, f_log = tip_log[:, :, 0], tip_log[:, :, 1], tip_log[:, :, 2]
        if noise is not None:
            measured_log = f_log + noise[None]
        else:
            measured_log = f_log
        return BatchResult(
            t=t,
            q=q_log,
            tip_positions=pos_log,
            tip_velocities=vel_log,
            measured_force=measured_log,
            tip_ref=x_d,
            tip_vel_ref=xdot_d,
            diverged=diverged,
            diverged_step=diverged_step,
            steps=steps,
            explicit_torque_steps=explicit_runs if split is not None else steps * batch,
        )
