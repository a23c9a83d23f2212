"""A scenario: hand, reference, controller gains, contact, noise and mismatch in one record."""

from __future__ import annotations

import copy
import dataclasses
import logging
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from multifinger import validation as v
from multifinger.contact import (
    CoulombContactSpec,
    LinearSpringSpec,
    SpringDamper,
    SpringDamperSpec,
)
from multifinger.control import NO_IMPEDANCE, HandController, ImpedanceGains, JointPDGains
from multifinger.control.controller import Controller
from multifinger.control.grasp_controller import GraspController
from multifinger.control.object_trajectory import ObjectTrajectory
from multifinger.exceptions import ModelError, SpecError
from multifinger.grasp import make_allocator
from multifinger.io_utils import check_file_name
from multifinger.metrics.object_hold import object_summary
from multifinger.metrics.torque import torque_summary
from multifinger.model import HandModel, Orientation, resolve_hand
from multifinger.model.orientation import STANDARD_GRAVITY
from multifinger.objects import BodyState, ObjectScene, RigidObject
from multifinger.objects.disturbance import Disturbance, RandomPushes
from multifinger.resource_limits import MAX_SUBSTEPS
from multifinger.scenarios.grasp_sections import GraspSpec, GroundSpec, ObjectSpec, rotation_of
from multifinger.scenarios.plausibility import check_fixed_sphere, check_object_start
from multifinger.scenarios.references import ReferenceSpec
from multifinger.scenarios.tuning_section import TuningSpec
from multifinger.simulation import ForceNoise, SimulationResult, Simulator, mismatched_model
from multifinger.simulation.link_contacts import LinkContacts
from multifinger.simulation.mismatch import with_link_masses
from multifinger.simulation.object_world import ObjectWorld
from multifinger.simulation.plant_limits import PlantLimits
from multifinger.simulation.sensors import SensorFaults
from multifinger.simulation.simulator import contact_stiffness
from multifinger.simulation.stop_condition import ObjectDropped

log = logging.getLogger(__name__)

#: Most plant substeps per control period chosen automatically (``substeps``
#: left out): a contact that needs more is refused, naming its stiffness.
MAX_AUTO_SUBSTEPS = min(64, MAX_SUBSTEPS)

_WARNED: set[str] = set()


def _warn_once(message: str) -> None:
    """``log.warning(message)``, the first time this process sees ``message``."""
    if message not in _WARNED:
        _WARNED.add(message)
        log.warning("%s", message)


@contextmanager
def _field_prefix(prefix: str) -> Iterator[None]:
    """Prefix the field of a :class:`SpecError` raised inside with ``prefix``."""
    try:
        yield
    except SpecError as e:
        if e.source is not None:  # located in another file (e.g. a hand TOML)
            raise
        raise e.within(prefix) from None


@dataclass(frozen=True)
class JointGainsSpec:
    """Joint PD gains, either from a closed-loop time constant or given directly.

    Args:
        time_constant: T [s]; ω_n = 1/T, k_p = ω_n², k_v = 2ζω_n (the paper: 0.1 s).
        damping_ratio: ζ (the paper: 1).
        kp: k_p [1/s^2]; with ``kv``, overrides the time constant.
        kv: k_v [1/s].
    """

    time_constant: float = 0.1
    damping_ratio: float = 1.0
    kp: float | None = None
    kv: float | None = None

    def __post_init__(self) -> None:
        if (self.kp is None) != (self.kv is None):
            given, other = ("kp", "kv") if self.kv is None else ("kv", "kp")
            raise SpecError(
                given,
                getattr(self, given),
                f"needs {other} as well: give both kp and kv, or neither",
            )

    def gains(self) -> JointPDGains:
        """The resolved gains."""
        if self.kp is not None and self.kv is not None:
            return JointPDGains(kp=self.kp, kv=self.kv)
        return JointPDGains.from_time_constant(self.time_constant, self.damping_ratio)


ContactSpec = LinearSpringSpec | SpringDamperSpec | CoulombContactSpec


@dataclass(frozen=True)
class NoiseSpec:
    """Noise on the measured contact force (the paper's Test 3).

    Args:
        snr_db: Signal-to-noise ratio [dB].
        signal_power: Input signal power [N^2], or ``"measured"``: the
            mean-square force of the same scenario run without noise.
        seed: Noise seed.
    """

    snr_db: float
    signal_power: float | Literal["measured"] = "measured"
    seed: int = 0

    def __post_init__(self) -> None:
        if self.signal_power != "measured":
            v.positive(self.signal_power, "signal_power", 'N^2, or "measured"')
        ForceNoise(self.snr_db, 1.0, self.seed)  # validates snr_db and seed

    def resolve(self, power: float) -> ForceNoise:
        """The noise with the signal power filled in."""
        p = power if self.signal_power == "measured" else float(self.signal_power)
        return ForceNoise(self.snr_db, p, self.seed)


@dataclass(frozen=True)
class MismatchSpec:
    """The controller's model errs by these fractions (0 is a perfect model).

    Args:
        mass_fraction: Relative mass error of every link.
        length_fraction: Relative length error of every phalanx.
        link_mass_fractions: Relative mass error of each link (one per joint,
            joint order), on top of ``mass_fraction``; None: none.
    """

    mass_fraction: float = 0.0
    length_fraction: float = 0.0
    link_mass_fractions: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.link_mass_fractions is not None:
            values = self.link_mass_fractions
            if not isinstance(values, (list, tuple)) or not values:
                raise SpecError("link_mass_fractions", values, "must be a list, one per joint")
            object.__setattr__(
                self,
                "link_mass_fractions",
                tuple(
                    v.in_range(x, f"link_mass_fractions[{i}]", -0.99, 10.0)
                    for i, x in enumerate(values)
                ),
            )


@dataclass(frozen=True)
class LimitsSpec:
    """The plant's motor and joint limits (see :class:`~multifinger.simulation.PlantLimits`).

    Args:
        enabled: Saturate torques and stop joints at their limits (default on).
        effort: Override of the motors' effort limits [N m]: one number or one
            per joint (default: the URDF's ``effort``).
    """

    enabled: bool = True
    effort: float | tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise SpecError("enabled", self.enabled, "must be true or false")
        if self.effort is not None:
            values = self.effort if isinstance(self.effort, (list, tuple)) else [self.effort]
            for i, x in enumerate(values):
                v.positive(x, f"effort[{i}]" if len(values) > 1 else "effort", "N m")
            if isinstance(self.effort, list):
                object.__setattr__(self, "effort", tuple(self.effort))


@dataclass(frozen=True)
class Scenario:
    """Everything one closed-loop simulation needs.

    Args:
        name: Scenario name (used in file names and reports): 1-100 letters,
            digits, ``_``, ``-``, ``.`` (not first), no ``..``.
        hand: A name :func:`~multifinger.model.resolve_hand` knows (a preset, a
            named URDF hand such as ``allegro``, ``trifinger`` or ``trifingerpro``, whose
            platform is upright with ``orientation`` roll = -π/2) or a hand TOML path (relative
            paths are resolved against ``base_dir``).
        duration: Simulated time [s].
        reference: What the joints (or fingertips) should follow.
        dt: Control period [s].
        substeps: Plant integration steps per control period; None (the
            default, leave it out of the file): the smallest number that makes
            the explicit object contacts (fingertips and ground) stable at
            ``dt`` (:meth:`resolved_substeps`; 1 without a free object), at
            most :data:`MAX_AUTO_SUBSTEPS`; ``summary()`` reports it
            (``substeps``, ``substeps_auto``). An explicit value is in
            [1, 1000] (:data:`~multifinger.resource_limits.MAX_SUBSTEPS`).
        log_every: Keep every k-th sample of the run in its result (1: all);
            for runs whose full log would not fit in memory. Metrics are then
            computed from the samples kept (``docs/simulation.md``, "Limits").
        q0: Initial joint angles [rad] (default all zero).
        orientation: Hand orientation with respect to the earth.
        gravity: Gravity magnitude [m/s^2].
        joint_gains: Joint PD gains.
        impedance: Impedance gains (default off).
        contact: Contact model, or None for free motion.
        noise: Force-measurement noise, or None.
        mismatch: Controller model error.
        object: A free rigid object (needs ``contact.model = "coulomb"``), or None.
        ground: A ground plane for the object, or None.
        grasp: The object-level controller and force allocation (needs an
            object), or None.
        disturbance: External pushes on the object.
        random_pushes: Seeded pushes at random times and directions, or None.
        limits: Motor effort and joint limits of the plant.
        sensors: Force-sensor faults and joint-encoder noise, or None.
        tuning: The declared gain set and tuning defaults of ``multifinger
            tune`` (``docs/tuning.md``), or None. Simulation ignores it.
        allow_out_of_limits: Let ``q0`` or the reference lie outside the
            joint limits (refused otherwise).
        description: Free text.
        base_dir: Directory for relative hand paths.
    """

    name: str
    hand: str
    duration: float
    reference: ReferenceSpec
    dt: float = 1e-3
    substeps: int | None = None
    log_every: int = 1
    q0: tuple[float, ...] | None = None
    orientation: Orientation = field(default_factory=Orientation)
    gravity: float = STANDARD_GRAVITY
    joint_gains: JointGainsSpec = field(default_factory=JointGainsSpec)
    impedance: ImpedanceGains = NO_IMPEDANCE
    contact: ContactSpec | None = None
    noise: NoiseSpec | None = None
    mismatch: MismatchSpec = field(default_factory=MismatchSpec)
    object: ObjectSpec | None = None
    ground: GroundSpec | None = None
    grasp: GraspSpec | None = None
    disturbance: tuple[Disturbance, ...] = ()
    random_pushes: RandomPushes | None = None
    limits: LimitsSpec = field(default_factory=LimitsSpec)
    sensors: SensorFaults | None = None
    tuning: TuningSpec | None = None
    allow_out_of_limits: bool = False
    description: str = ""
    base_dir: str = "."

    def __post_init__(self) -> None:
        check_file_name(self.name, "name")  # it names the output files (docs/files.md)
        object.__setattr__(self, "duration", v.in_range(self.duration, "duration", 0, 1e4, "s"))
        object.__setattr__(self, "dt", v.in_range(self.dt, "dt", 1e-6, 0.1, "s"))
        if self.substeps is not None:
            v.integer(
                self.substeps,
                "substeps",
                1,
                maximum=MAX_SUBSTEPS,
                valid=f"must be an integer in [1, {MAX_SUBSTEPS}] (plant steps per control "
                "period), or left out to choose it from the contact stiffness",
            )
        v.integer(self.log_every, "log_every", 1)
        if self.duration < self.dt:
            raise SpecError(
                "duration",
                self.duration,
                f"must be >= dt = {self.dt:g} s: a run needs at least two samples",
            )
        if not isinstance(self.allow_out_of_limits, bool):
            raise SpecError(
                "allow_out_of_limits", self.allow_out_of_limits, "must be true or false"
            )
        if not isinstance(self.hand, str) or not self.hand:
            raise SpecError("hand", self.hand, "must be a preset name or a hand TOML path")
        if self.q0 is not None:
            if isinstance(self.q0, (str, bytes)) or not isinstance(
                self.q0, (list, tuple, np.ndarray)
            ):
                raise SpecError(
                    "q0", self.q0, "must be a list of joint angles [rad], one per joint"
                )
            object.__setattr__(
                self,
                "q0",
                tuple(v.number(x, f"q0[{i}]", "rad") for i, x in enumerate(self.q0)),
            )
        free = getattr(self.contact, "free_object", False)
        if self.object is not None and not free:
            raise SpecError(
                "contact.model",
                getattr(self.contact, "model", "<missing>"),
                "must be 'coulomb' (frictional contact with a free object) when there is an "
                "[object]",
            )
        if self.object is None:
            for name in ("ground", "grasp"):
                if getattr(self, name) is not None:
                    raise SpecError(name, "<table>", "needs an [object] to act on")
            if self.disturbance or self.random_pushes is not None:
                raise SpecError("disturbance", "<array>", "needs an [object] to push")
        self._torsional_friction()  # soft contacts need a patch or a mu_t

    # ------------------------------------------------------------------ building
    def plant(self) -> HandModel:
        """The true hand."""
        return resolve_hand(
            self.hand, base_dir=self.base_dir, orientation=self.orientation, gravity=self.gravity
        )

    def build(self, plant: HandModel | None = None) -> tuple[Simulator, np.ndarray]:
        """The simulator (without noise) and the initial joint angles.

        Raises:
            SpecError: Naming the scenario field (``contact.stiffness``,
                ``reference.targets[0].tip``, ...) of a value the hand rejects.
        """
        plant = plant or self.plant()
        q0 = np.zeros(plant.nq) if self.q0 is None else np.array(self.q0, dtype=float)
        if q0.shape != (plant.nq,):
            raise SpecError("q0", q0.tolist(), f"must have {plant.nq} joint angles [rad]")
        world = self._world(plant, q0) if self.object is not None else None
        self._warn_pushes_outside_the_run()
        with _field_prefix("contact"):
            contact = (
                self.contact.build(plant) if self.contact is not None and world is None else None
            )
            if isinstance(contact, SpringDamper):
                check_fixed_sphere(plant, np.array(contact.center), contact.radius)
        mm = self.mismatch
        model = plant
        if mm.mass_fraction or mm.length_fraction:
            with _field_prefix("mismatch"):
                model = mismatched_model(plant, mm.mass_fraction, mm.length_fraction)
        if mm.link_mass_fractions is not None:
            with _field_prefix("mismatch"):
                model = with_link_masses(model, mm.link_mass_fractions)
        if self.sensors is not None and self.sensors.encoder_noise and model is plant:
            model = copy.deepcopy(plant)  # its kinematics run on the noisy angles
        if model.spec is None and self.reference.type == "tip":
            raise ModelError("fingertip references need a hand built from a spec (planar IK)")
        with _field_prefix("joint_gains"):
            joint_gains = self.joint_gains.gains()
        stiffness = contact_stiffness(contact, world)
        controller: Controller = HandController(
            model,
            joint_gains,
            self.impedance,
            contact_stiffness=stiffness,
            compensate_contact=self.grasp is None,
        )
        if self.grasp is not None and world is not None:
            controller = self._grasp_controller(controller, plant)
        with _field_prefix("reference"):
            reference = self.reference.build(model, q0)
        substeps = self.resolved_substeps(world)
        limits = None
        if self.limits.enabled:
            with _field_prefix("limits"):
                limits = PlantLimits.from_model(
                    plant, self.dt / substeps, effort=self.limits.effort, q=q0
                )
        if limits is not None and not self.allow_out_of_limits:
            limits.check_inside(q0, plant.joint_names, "q0")
            t = np.arange(0.0, self.duration + self.dt, max(self.dt, 1e-3))
            limits.check_inside(reference.sample(t)[0], plant.joint_names, "reference")
        sim = Simulator(
            plant,
            controller,
            reference,
            contact,
            dt=self.dt,
            substeps=substeps,
            world=world,
            limits=limits,
            sensors=self.sensors,
        )
        return sim, q0

    def resolved_substeps(self, world: ObjectWorld | None) -> int:
        """The plant substeps per control period: ``substeps``, or chosen.

        With ``substeps`` left out (None), the smallest number in
        ``[1, MAX_AUTO_SUBSTEPS]`` at which the free object's explicit
        contacts are stable at ``dt`` (:meth:`ObjectWorld.stable_substeps`:
        omega h <= 0.3 with omega = sqrt(k / m_app) for the fingertip and the
        ground stiffness, and d h <= m_app for the ground damping, h =
        dt / substeps); 1 without a free object (the hand takes its contacts
        implicitly).

        Args:
            world: The scenario's free object (:meth:`build`), or None.

        Raises:
            ContactStiffnessError: No number up to ``MAX_AUTO_SUBSTEPS`` is
                enough (naming ``contact.stiffness`` or ``ground.stiffness``).
        """
        if self.substeps is not None:
            return self.substeps
        if world is None:
            return 1
        n = world.stable_substeps(self.dt, MAX_AUTO_SUBSTEPS)
        if n > 1:
            log.info(
                "%s: %d plant substeps per %g s control period (chosen)", self.name, n, self.dt
            )
        return n

    def _warn_pushes_outside_the_run(self) -> None:
        """Log a warning for each push that starts after the run or is cut by its end.

        Not an error: a shortened run (``--duration``, a tuning evaluation)
        legitimately ends before the file's pushes. Each warning is logged
        once per process (a campaign builds the same scenario many times).
        """
        end = self.duration
        for i, d in enumerate(self.disturbance):
            if d.start >= end:
                _warn_once(
                    f"{self.name}: disturbance[{i}].start = {d.start:g} s is at or after the "
                    f"run's end (duration = {end:g} s): the push never acts"
                )
            elif d.start + d.duration > end + 1e-12:
                _warn_once(
                    f"{self.name}: disturbance[{i}] ({d.start:g} s to "
                    f"{d.start + d.duration:g} s) is cut off at the run's end "
                    f"(duration = {end:g} s)"
                )
        rp = self.random_pushes
        if rp is not None and rp.end > end + 1e-12:
            _warn_once(
                f"{self.name}: random_pushes.end = {rp.end:g} s is after the run's end "
                f"(duration = {end:g} s): pushes drawn after {end:g} s never act"
            )

    def _world(self, plant: HandModel, q0: np.ndarray) -> ObjectWorld:
        """The free object, its ground and the fingertip contact law."""
        assert self.object is not None and self.contact is not None
        with _field_prefix("object"):
            body = self.object.body()
        ground = self.ground.ground() if self.ground is not None else None
        with _field_prefix("ground"):
            scene = ObjectScene([body], ground, plant.gravity_vector)
        law_spec = self.contact
        radius = getattr(law_spec, "tip_radius", None)  # default: the hand's own tips
        radii = plant.tip_radii.copy() if radius is None else np.full(plant.n_fingers, radius)
        with _field_prefix("contact"):
            law = law_spec.contact_law()  # type: ignore[union-attr]
        initial = self.object.initial_state()
        with _field_prefix("object"):
            check_object_start(plant, body, initial, q0, radii)
        try:
            pushes = self.disturbance
            if self.random_pushes is not None:
                pushes = pushes + self.random_pushes.draw(plant.gravity_vector)
            patch = getattr(law_spec, "patch", lambda: None)()
        except SpecError as e:  # pragma: no cover - the pushes were checked when read
            raise e.within("object") from None
        links = self._link_contacts(plant, radii, body, initial, q0)
        try:
            return ObjectWorld(scene, law, radii, initial, pushes, patch, links=links)
        except SpecError as e:  # an object below the ground
            raise e.within("object") from None

    def _link_contacts(
        self,
        plant: HandModel,
        radii: np.ndarray,
        body: RigidObject,
        initial: BodyState,
        q0: np.ndarray,
    ) -> LinkContacts | None:
        """The finger links' capsules of ``contact.links`` (None: fingertips only).

        Raises:
            SpecError: ``contact.links`` names a link that is not a finger
                link with collision geometry, or a link starts inside the object.
        """
        links = getattr(self.contact, "links", False)
        if links is False:
            return None
        names = None if links is True else list(links)
        contacts = LinkContacts.of(plant, names, tip_radius=radii, field="contact.links")
        contacts.check_start(plant, q0, body, initial.position, initial.rotation, "contact.links")
        return contacts

    def _grasp_controller(self, hand: HandController, plant: HandModel) -> GraspController:
        """The object-level stage around the hand controller."""
        assert self.grasp is not None and self.object is not None
        g = self.grasp
        with _field_prefix("grasp"):
            if g.min_contacts > plant.n_fingers:
                raise SpecError(
                    "min_contacts",
                    g.min_contacts,
                    f"must be <= {plant.n_fingers}, the fingers of hand {self.hand!r}: the "
                    "allocator would never engage",
                )
            allocator = make_allocator(
                g.allocation, plant.n_fingers, **g.allocator_options(self._torsional_friction())
            )
            body = self.object.body()
            target = self.object_target()
            return GraspController(
                hand,
                allocator,
                mass=g.object_mass if g.object_mass is not None else body.mass,
                inertia=(
                    np.array(g.object_inertia)
                    if g.object_inertia is not None
                    else body.inertia_body
                ),
                gravity=plant.gravity_vector,
                target=target,
                gains=g.object_gains(),
                disturbances=self.disturbance,  # the random pushes are unknown
                min_contacts=g.min_contacts,
                shape=body,  # for a turning target: where the fingertips roll
                tip_radii=self._tip_radii(plant),
                on_infeasible=g.on_infeasible,
                phases=g.phases,
                parked=self._parked(plant, g),
            )

    @staticmethod
    def _parked(plant: HandModel, g: GraspSpec) -> tuple[int, ...]:
        """The finger indices of ``[grasp] parked`` (each a fingertip frame of the hand)."""
        frames = list(plant.tip_frames)
        for name in g.parked:
            if name not in frames:
                valid = f"must be a fingertip frame of the hand ({', '.join(frames)})"
                raise SpecError("grasp.parked", name, valid)
        if len(g.parked) >= len(frames):
            raise SpecError("grasp.parked", list(g.parked), "must leave a finger to grasp with")
        return tuple(frames.index(name) for name in g.parked)

    def _tip_radii(self, plant: HandModel) -> np.ndarray:
        """The fingertip spheres' radii [m]: ``contact.tip_radius`` or the hand's own."""
        radius = getattr(self.contact, "tip_radius", None)
        return plant.tip_radii.copy() if radius is None else np.full(plant.n_fingers, radius)

    def _torsional_friction(self) -> float | None:
        """The controller's mu_t [m] of soft contacts from the plant's patch (None: point).

        ``c * grasp.friction * contact.patch_radius`` with c the patch's
        pressure constant (:class:`~multifinger.objects.TorsionalPatch`).

        Raises:
            SpecError: Soft contacts without a ``[grasp].torsional_friction``
                nor a ``contact.patch_radius`` > 0.
        """
        g = self.grasp
        if g is None or g.contact_type != "soft" or g.torsional_friction is not None:
            return None
        patch = getattr(self.contact, "patch", lambda: None)()
        if patch is None:
            raise SpecError(
                "grasp.contact_type",
                "soft",
                "needs grasp.torsional_friction [m] or contact.patch_radius > 0 [m] (the "
                "patch the plant's fingertips press with)",
            )
        return patch.torsional_friction(g.friction)

    def run(
        self,
        progress: Callable[[int, int], None] | None = None,
        *,
        stop_on_drop: bool = False,
    ) -> SimulationResult:
        """Simulate the scenario.

        With ``noise.signal_power = "measured"`` the scenario is first run
        without noise to measure the contact force's mean-square value (that
        run always covers the whole duration).

        Args:
            progress: Called as ``progress(step, n_steps)`` about every 1000 steps.
            stop_on_drop: End the run once the object is farther than 3 cm
                from its target (:class:`~multifinger.simulation.ObjectDropped`,
                checked every 64 steps): the outcome ``object.dropped`` is then
                known. The result holds the samples simulated up to there and
                says so (``result.stopped_early``); campaigns use it. Needs an
                ``[object]``.

        Raises:
            SpecError: ``stop_on_drop`` without an ``[object]``.
        """
        stop = self.run_stop(stop_on_drop)
        plant = self.plant()
        sim, q0 = self.build(plant)
        power = 1.0
        if self.noise is not None and self.noise.signal_power == "measured":
            clean = sim.run(self.duration, q0, progress=progress, log_every=self.log_every)
            power = ForceNoise.signal_power_of(clean.contact_force[:, self._noisy_tips(clean)])
            if not power > 0.0:
                raise SpecError(
                    "noise.signal_power",
                    "measured",
                    "the noiseless run has no contact force to measure: give the power in "
                    "N^2 (e.g. signal_power = 1e-4)",
                )
            log.info("%s: measured contact-force power %.4g N^2", self.name, power)
        if self.noise is not None:
            sim.noise = self.noise.resolve(power)
        result = sim.run(
            self.duration, q0, progress=progress, stop_when=stop, log_every=self.log_every
        )
        return self.described(result, sim, plant)

    def run_stop(self, stop_on_drop: bool) -> ObjectDropped | None:
        """:meth:`run`'s stop condition (None: the whole duration)."""
        if not isinstance(stop_on_drop, bool):
            raise SpecError("stop_on_drop", stop_on_drop, "must be true or false")
        if stop_on_drop and self.object is None:
            raise SpecError(
                "stop_on_drop", True, "needs an [object]: only a free object can be dropped"
            )
        return ObjectDropped(self.object_target()) if stop_on_drop else None

    def described(
        self, result: SimulationResult, sim: Simulator, plant: HandModel
    ) -> SimulationResult:
        """:meth:`run`'s metadata on a run of ``sim`` (built by :meth:`build` on ``plant``)."""
        result.metadata.update(scenario=self.name, hand=self.hand, **sim.controller.describe())
        result.metadata["substeps_auto"] = self.substeps is None
        result.metadata["gravity_vector"] = plant.gravity_vector.tolist()
        if sim.noise is not None:
            result.metadata["noise"] = dataclasses.asdict(sim.noise)
        if sim.limits is not None:
            result.metadata["limits"] = {"effort": sim.limits.effort.tolist()}
        if self.object is not None:  # the free object's shape, for views of the saved run
            result.metadata["object"] = self.object.description()
            law = sim.world.law  # type: ignore[union-attr]
            result.metadata["contact"] = {  # every fingertip contact's law and the plant's mu
                "model": "coulomb",
                "friction": law.friction,
                "stiffness": law.stiffness,
                "damping": law.damping,
                "tangential_stiffness": law.tangential_stiffness,
                "tip_radius": sim.world.tip_radius.tolist(),  # type: ignore[union-attr]
            }
            patch = sim.world.patch  # type: ignore[union-attr]
            if patch is not None:  # soft fingers (absent for point contacts: results unchanged)
                result.metadata["contact"]["patch"] = {
                    "radius": patch.radius,
                    "pressure": patch.pressure,
                    "torsional_friction": patch.torsional_friction(law.friction),
                }
            stats = getattr(sim.controller, "stats", None)
            if stats is not None:
                result.metadata["allocation"] = {
                    "method": self.grasp.allocation if self.grasp is not None else None,
                    "solver": sim.controller.allocator.solver,  # type: ignore[attr-defined]
                    "solves": stats.solves,
                    "failures": stats.failures,
                    "fallbacks": stats.fallbacks,
                    "fallback_residual_max_N": stats.fallback_residual_max,
                    "kept_residual_max_N": stats.kept_residual_max,
                    "on_infeasible": sim.controller.on_infeasible,  # type: ignore[attr-defined]
                    "contact_type": self.grasp.contact_type if self.grasp is not None else None,
                    "dropped_torque_steps": stats.dropped_torque,
                    "released": stats.released,
                    "solve_us_p50": stats.percentile_us(50) if stats.solve_ns else None,
                    "solve_us_p99": stats.percentile_us(99) if stats.solve_ns else None,
                    "first_error": stats.first_error or None,
                    "last_error": stats.last_error or None,
                }
                schedule = getattr(sim.controller, "phases", None)
                if schedule is not None:  # contact switching (absent without phases)
                    result.metadata["allocation"]["contact_phases"] = schedule.summary()
        return result

    def object_target(self) -> ObjectTrajectory:
        """The object's target motion: hold its start, then the grasp's waypoints.

        Raises:
            SpecError: If the scenario has no object.
        """
        if self.object is None:
            raise SpecError("object", None, "the scenario has no [object]")
        waypoints = self.grasp.waypoints if self.grasp is not None else ()
        return ObjectTrajectory(
            self.object.position, rotation_of(self.object.quaternion), waypoints
        )

    def summary(self, result: SimulationResult) -> dict[str, Any]:
        """A run's ``summary.json`` (``multifinger simulate`` writes exactly this dict).

        * ``scenario``, ``hand``, ``duration_s``, ``samples``;
        * ``dt_s``, ``substeps`` (plant steps per control period) and
          ``substeps_auto`` (True when chosen from the contact stiffness, see
          :meth:`resolved_substeps`);
        * ``max_abs_joint_error_rad``, ``final_abs_joint_error_rad``,
          ``final_tip_mm`` and ``final_tip_error_mm`` (per fingertip frame),
          ``max_contact_force_N``;
        * ``step_response`` for a joint-step reference (the metrics of
          :mod:`multifinger.metrics.step_response` over the joints that step,
          measured from the step's time; never reached is null);
        * ``torque`` (see :func:`multifinger.metrics.torque_summary`);
        * for a run that ended early (``run(stop_on_drop=True)``),
          ``stopped_early`` (reason, times; see
          :attr:`SimulationResult.stopped_early`): every entry then covers the
          samples simulated up to the stop;
        * with an object, ``object`` and ``contacts`` (see
          :mod:`multifinger.metrics.object_hold`: without a ``[grasp]``,
          ``object.dropped`` is None, there is no drop verdict) and
          ``allocation`` (solver, failures, the fallbacks to the closest
          feasible forces and their largest residual, solve-time percentiles).
        """
        tips = result.tip_positions[-1] * 1e3
        tip_error = np.linalg.norm(result.tip_positions[-1] - result.tip_ref[-1], axis=1) * 1e3
        substeps = result.metadata.get("substeps", self.substeps)
        out: dict[str, Any] = {
            "scenario": self.name,
            "hand": self.hand,
            "duration_s": self.duration,
            "samples": result.n_samples,
            "dt_s": self.dt,
            "substeps": int(substeps) if substeps is not None else None,
            "substeps_auto": bool(result.metadata.get("substeps_auto", self.substeps is None)),
            "max_abs_joint_error_rad": float(np.abs(result.joint_error).max()),
            "final_abs_joint_error_rad": float(np.abs(result.joint_error[-1]).max()),
            "final_tip_mm": dict(zip(result.tip_frames, tips.tolist())),
            "final_tip_error_mm": dict(zip(result.tip_frames, tip_error.tolist())),
            "max_contact_force_N": float(np.linalg.norm(result.contact_force, axis=2).max()),
            **self._step_summary(result),
        }
        effort = result.metadata.get("limits", {}).get("effort")
        out["torque"] = torque_summary(result, effort)
        if result.stopped_early is not None:
            out["stopped_early"] = dict(result.stopped_early)
        if self.object is None or result.objects is None:
            return out
        friction = float(getattr(self.contact, "friction", 0.0))
        gravity = result.metadata.get("gravity_vector")
        if gravity is None:
            gravity = self.orientation.gravity_in_hand(self.gravity)
        out.update(
            object_summary(
                result,
                self.object_target(),
                friction,
                grasped=self.grasp is not None,
                gravity=np.asarray(gravity, dtype=float),
            )
        )
        if "allocation" in result.metadata:
            out["allocation"] = result.metadata["allocation"]
        return out

    def _step_summary(self, result: SimulationResult) -> dict[str, Any]:
        """The ``step_response`` entry for a joint-step reference, else nothing."""
        from multifinger.metrics import step_metrics

        reference = self.reference
        if getattr(reference, "type", None) != "step":
            return {}
        after = result.t >= float(getattr(reference, "time", 0.0))
        start, goal = result.q[0], result.q_ref[-1]
        moving = np.abs(goal - start) > 1e-12
        if after.sum() < 2 or not moving.any():
            return {}
        metrics = step_metrics(
            result.t[after], result.q[after][:, moving].T, start[moving], goal[moving]
        )
        joints = [name for name, m in zip(result.joint_names, moving) if m]
        return {"step_response": {"joints": joints, **metrics.summary(unit="rad")}}

    @staticmethod
    def _noisy_tips(result: SimulationResult) -> np.ndarray:
        """Fingertips that carry any force (the power of the others would dilute P_s)."""
        active = np.abs(result.contact_force).max(axis=(0, 2)) > 0.0
        return active if active.any() else np.ones_like(active)
