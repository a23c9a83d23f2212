"""A scenario: hand, reference, controller gains, contact, noise and mismatch in one record."""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from multifinger.contact import LinearSpringSpec, SpringDamperSpec
from multifinger.control import NO_IMPEDANCE, HandController, ImpedanceGains, JointPDGains
from multifinger.exceptions import ModelError, SpecError
from multifinger.model import HandModel, Orientation, allegro_hand
from multifinger.model.orientation import STANDARD_GRAVITY
from multifinger.scenarios.references import ReferenceSpec
from multifinger.simulation import ForceNoise, SimulationResult, Simulator, mismatched_model
from multifinger.spec import PRESETS, load_spec, preset
from multifinger.spec import _validate as v

log = logging.getLogger(__name__)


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


ContactSpec = LinearSpringSpec | SpringDamperSpec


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
    """

    mass_fraction: float = 0.0
    length_fraction: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """Everything one closed-loop simulation needs.

    Args:
        name: Scenario name (used in file names and reports).
        hand: A preset (``paper``, ``three``, ``five``), ``allegro``, or a hand
            TOML path (relative paths are resolved against ``base_dir``).
        duration: Simulated time [s].
        reference: What the joints (or fingertips) should follow.
        dt: Control period [s].
        substeps: Plant integration steps per control period.
        q0: Initial joint angles [rad] (default all zero).
        orientation: Hand orientation with respect to the earth.
        gravity: Gravity magnitude [m/s^2].
        joint_gains: Joint PD gains.
        impedance: Impedance gains (default off).
        contact: Contact model, or None for free motion.
        noise: Force-measurement noise, or None.
        mismatch: Controller model error.
        description: Free text.
        base_dir: Directory for relative hand paths.
    """

    name: str
    hand: str
    duration: float
    reference: ReferenceSpec
    dt: float = 1e-3
    substeps: int = 1
    q0: tuple[float, ...] | None = None
    orientation: Orientation = field(default_factory=Orientation)
    gravity: float = STANDARD_GRAVITY
    joint_gains: JointGainsSpec = field(default_factory=JointGainsSpec)
    impedance: ImpedanceGains = NO_IMPEDANCE
    contact: ContactSpec | None = None
    noise: NoiseSpec | None = None
    mismatch: MismatchSpec = field(default_factory=MismatchSpec)
    description: str = ""
    base_dir: str = "."

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise SpecError("name", self.name, "must be a non-empty string")
        object.__setattr__(self, "duration", v.in_range(self.duration, "duration", 0, 1e4, "s"))
        object.__setattr__(self, "dt", v.in_range(self.dt, "dt", 1e-6, 0.1, "s"))
        if not isinstance(self.hand, str) or not self.hand:
            raise SpecError("hand", self.hand, "must be a preset name or a hand TOML path")

    # ------------------------------------------------------------------ building
    def plant(self) -> HandModel:
        """The true hand."""
        orientation, g = self.orientation, self.gravity
        if self.hand in PRESETS:
            return HandModel.from_spec(preset(self.hand), orientation=orientation, gravity=g)
        if self.hand == "allegro":
            return allegro_hand(orientation=orientation, gravity=g)
        path = Path(self.hand)
        if not path.is_absolute():
            path = Path(self.base_dir) / path
        if path.suffix.lower() != ".toml":
            raise SpecError(
                "hand",
                self.hand,
                f"must be a preset ({', '.join(PRESETS)}), 'allegro' or a hand TOML file",
            )
        return HandModel.from_spec(load_spec(path), orientation=orientation, gravity=g)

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
        with _field_prefix("contact"):
            contact = self.contact.build(plant) if self.contact is not None else None
        mm = self.mismatch
        model = plant
        if mm.mass_fraction or mm.length_fraction:
            with _field_prefix("mismatch"):
                model = mismatched_model(plant, mm.mass_fraction, mm.length_fraction)
        if model.spec is None and self.reference.type == "tip":
            raise ModelError("fingertip references need a hand built from a spec (planar IK)")
        with _field_prefix("joint_gains"):
            joint_gains = self.joint_gains.gains()
        controller = HandController(
            model,
            joint_gains,
            self.impedance,
            contact_stiffness=contact.stiffness_scale if contact is not None else 0.0,
        )
        with _field_prefix("reference"):
            reference = self.reference.build(model, q0)
        sim = Simulator(plant, controller, reference, contact, dt=self.dt, substeps=self.substeps)
        return sim, q0

    def run(self, progress: Callable[[int, int], None] | None = None) -> SimulationResult:
        """Simulate the scenario.

        With ``noise.signal_power = "measured"`` the scenario is first run
        without noise to measure the contact force's mean-square value.
        """
        plant = self.plant()
        sim, q0 = self.build(plant)
        power = 1.0
        if self.noise is not None and self.noise.signal_power == "measured":
            clean = sim.run(self.duration, q0, progress=progress)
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
        result = sim.run(self.duration, q0, progress=progress)
        result.metadata.update(
            scenario=self.name,
            hand=self.hand,
            impedance=self.impedance.as_dict(),
            joint_gains={"kp": sim.controller.joint_gains.kp, "kv": sim.controller.joint_gains.kv},
        )
        if sim.noise is not None:
            result.metadata["noise"] = dataclasses.asdict(sim.noise)
        return result

    @staticmethod
    def _noisy_tips(result: SimulationResult) -> np.ndarray:
        """Fingertips that carry any force (the power of the others would dilute P_s)."""
        active = np.abs(result.contact_force).max(axis=(0, 2)) > 0.0
        return active if active.any() else np.ones_like(active)
