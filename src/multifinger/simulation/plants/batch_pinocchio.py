"""P Pinocchio plants with free objects stepped in lockstep: each compiled kernel called once.

A :class:`BatchPinocchioPlant` holds P already bound
:class:`~multifinger.simulation.plants.pinocchio.PinocchioPlant` s (each with
its own hand, world and buffers: one run of a campaign each) and makes, per
plant step, exactly the calls each plant's own bound step makes, in the same
order per run: Pinocchio's calls from Python, run by run (this Pinocchio has
no batched Jacobians or CRBA), and every compiled kernel (the fingertip and
link contacts, the coupled hand-object step, the object's advance) once for
all runs, as a compiled loop over the runs' own buffers
(:func:`numba.typed.List` s of each run's argument tuple: the arrays are
referenced, not copied). numba's dispatch, ~0.1-0.2 µs per array argument,
is then paid once per kernel and step instead of once per run. The same
kernels on the same buffers in the same order: each run's numbers are those
of its plant stepped alone, bit for bit.

What it batches: a free object on the compiled Coulomb law, coupled
(``ObjectWorld(coupled=True)``), with or without finger links whose
placements Pinocchio keeps as one array. Anything else is refused
(:class:`~multifinger.exceptions.NotBatchableError`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numba import typed

from multifinger.exceptions import NotBatchableError
from multifinger.jit import jit
from multifinger.objects.kernels import tip_contacts, world_advance
from multifinger.objects.link_kernels import link_contacts
from multifinger.simulation.plants.coupled import coupled_step, coupled_step_with_links
from multifinger.simulation.plants.pinocchio import PinocchioPlant


# ------------------------------------------------------------------ the P-run loops
@jit
def tip_contacts_all(args, go):  # pragma: no cover - compiled
    """:func:`~multifinger.objects.kernels.tip_contacts` of every run ``p`` with ``go[p]``."""
    for p in range(len(args)):
        if go[p]:
            tip_contacts(*args[p])


@jit
def link_contacts_all(args, go):  # pragma: no cover - compiled
    """:func:`~multifinger.objects.link_kernels.link_contacts` of every run with ``go[p]``."""
    for p in range(len(args)):
        if go[p]:
            link_contacts(*args[p])


@jit
def coupled_step_all(args, go):  # pragma: no cover - compiled
    """:func:`~multifinger.simulation.plants.coupled.coupled_step` of every run with ``go[p]``."""
    for p in range(len(args)):
        if go[p]:
            coupled_step(*args[p])


@jit
def coupled_step_with_links_all(args, go):  # pragma: no cover - compiled
    """:func:`~multifinger.simulation.plants.coupled.coupled_step_with_links` of every run."""
    for p in range(len(args)):
        if go[p]:
            coupled_step_with_links(*args[p])


@jit
def world_advance_all(args, go):  # pragma: no cover - compiled
    """:func:`~multifinger.objects.kernels.world_advance` of every run with ``go[p]``.

    ``args[p]`` is ``(clock, h, arguments)``: the advance, then ``clock[0] += h``
    (the world's clock, as its bound advance moves it).
    """
    for p in range(len(args)):
        if go[p]:
            clock, h, a = args[p]
            world_advance(*a)
            clock[0] += h


@jit
def _new_list(item):  # pragma: no cover - compiled
    out = typed.List()
    out.append(item)
    return out


@jit
def _append(items, item):  # pragma: no cover - compiled
    items.append(item)


def typed_list(items: Sequence[tuple], what: str) -> typed.List:
    """The runs' argument tuples as one :class:`numba.typed.List` (references, no copies).

    Built by compiled helpers, which numba's disk cache keeps per tuple type
    (``typed.List.append`` from Python compiles again in every process:
    ~0.3-0.8 s per type, a second or more per worker).

    Raises:
        NotBatchableError: No runs, or the runs' arguments not of one type
            (arrays of other layouts or dtypes).
    """
    if not items:
        raise NotBatchableError(f"no runs for the {what} kernel")
    try:
        out = _new_list(items[0])
        for item in items[1:]:
            _append(out, item)
    except Exception as e:  # numba's typing errors have no common public base
        raise NotBatchableError(
            f"the runs' {what} arguments differ in type ({type(e).__name__}): "
            "they cannot share one compiled loop"
        ) from None
    return out


class _Run:
    """One plant's Python side of a step: its Pinocchio calls and the advance's bookkeeping."""

    __slots__ = (
        "advance",
        "bias",
        "clock",
        "data",
        "early",
        "h",
        "has_ground",
        "kinematics",
        "late",
        "mass",
        "model",
        "push",
        "pushed",
        "pushes",
        "q",
        "scene",
        "v",
        "wrench",
    )

    def __init__(self, plant: PinocchioPlant, parts: dict[str, Any]) -> None:
        hand = plant.hand
        self.kinematics = parts["hand_kinematics"]
        self.model, self.data, self.q, self.v = hand.model, hand.data, plant.q, plant.v
        # Pinocchio's own buffers, which crba and nonLinearEffects fill (and return copies of)
        self.mass, self.bias = self.data.M, self.data.nle
        mass = crba_view_check(hand)
        if mass is not None:
            raise NotBatchableError(mass)
        adv = parts["advance"].batch_parts
        self.advance = adv
        self.scene, self.clock, self.pushes = adv.scene, adv.clock, adv.pushes
        self.has_ground, self.h = adv.has_ground, adv.h
        self.push, self.wrench, self.pushed = adv.pushes.wrench, np.zeros(6), False
        edges = adv.pushes._edges  # the push stage's windows [low, high) [s]
        self.early = min((low for low, _ in edges), default=np.inf)
        self.late = max((high for _, high in edges), default=-np.inf)


def crba_view_check(hand: Any) -> str | None:
    """Why ``hand.data.M`` / ``data.nle`` are not Pinocchio's live buffers here, or None.

    Checked on the hand's own data: two reads share memory, and ``crba``'s
    answer (a copy) lands in them.
    """
    model, data = hand.model, hand.data
    q, v = pin.neutral(model) + 0.1, np.full(model.nv, 0.2)
    mass, bias = data.M, data.nle
    ok = np.shares_memory(mass, data.M) and np.shares_memory(bias, data.nle)
    ok = ok and np.array_equal(pin.crba(model, data, q), mass)
    ok = ok and np.array_equal(pin.nonLinearEffects(model, data, q, v), bias)
    if ok:
        return None
    return "Pinocchio's data.M and data.nle are copies on this build, not its buffers"


def refusal(plant: Any) -> str | None:
    """Why ``plant`` (bound by its reset) cannot join a :class:`BatchPinocchioPlant`, or None."""
    if not isinstance(plant, PinocchioPlant):
        return f"the plant is {getattr(plant, 'name', type(plant).__name__)}, not Pinocchio's"
    world = plant.world
    if world is None:
        return "no free object (only grasps of a free object are batched)"
    if not world.coupled:
        return "the world is not coupled (ObjectWorld(coupled=False))"
    parts = plant.lockstep_parts()
    if getattr(parts.get("tips"), "batch_args", None) is None:
        return "the contact law is called from Python (not the compiled Coulomb law)"
    if "links" in parts and getattr(parts["links"], "batch_args", None) is None:
        return "the finger links' placements are copied from Python on this Pinocchio build"
    if "coupled" not in parts or getattr(parts.get("advance"), "batch_parts", None) is None:
        return "the object's ground law is called from Python"
    return None


class BatchPinocchioPlant:
    """P bound Pinocchio plants with free objects, each kernel called once for all.

    Args:
        plants: The runs' plants, each reset (bound) for its run; distinct
            hands (each run's Pinocchio data and Jacobian buffers are its own).
        taus: Each run's torque buffer (n,) [N m] that :meth:`step` applies
            (held over the substeps, as a plant's ``step(tau)``).

    Raises:
        NotBatchableError: A plant that is not of the kind batched (see
            :func:`refusal`), plants sharing a hand, or plants that differ in
            having finger links.
    """

    def __init__(self, plants: Sequence[PinocchioPlant], taus: Sequence[np.ndarray]) -> None:
        for p, plant in enumerate(plants):
            reason = refusal(plant)
            if reason is not None:
                raise NotBatchableError(f"run {p}: {reason}")
        if len({id(plant.hand.data) for plant in plants}) != len(plants):
            raise NotBatchableError(
                "two runs share a hand model (Pinocchio data): a lockstep batch needs one per run"
            )
        parts = [plant.lockstep_parts() for plant in plants]
        links = {"links" in part for part in parts}
        if len(links) > 1:
            raise NotBatchableError("some runs have finger-link contacts and others not")
        self.plants = tuple(plants)
        self.has_links = links.pop() if links else False
        self.runs = [_Run(plant, part) for plant, part in zip(plants, parts, strict=True)]
        self.tips = typed_list([part["tips"].batch_args for part in parts], "fingertip contact")
        self.links = (
            typed_list([part["links"].batch_args for part in parts], "link contact")
            if self.has_links
            else None
        )
        coupled = []
        for run, part, tau in zip(self.runs, parts, taus, strict=True):
            kernel, fixed = part["coupled"]
            if (kernel is coupled_step_with_links) != self.has_links:  # pragma: no cover
                raise NotBatchableError("the coupled step does not match the links")
            coupled.append((run.mass, run.bias, tau, *fixed))
        self.coupled = typed_list(coupled, "coupled step")
        self._coupled_all = coupled_step_with_links_all if self.has_links else coupled_step_all
        self.advance = typed_list(
            [
                (r.clock, float(r.h), (*r.advance.before, r.wrench, *r.advance.after))
                for r in self.runs
            ],
            "object advance",
        )

    def kinematics(self, live: Sequence[int], go: np.ndarray) -> None:
        """Each live run's kinematics and contacts, as its plant's ``kinematics()``.

        Args:
            live: The runs to refresh.
            go: (P,) bool, True for the runs in ``live`` that go on; a run
                whose Python part raises is handed to :attr:`on_error` (which
                clears its ``go``) and skipped from there.
        """
        runs = self.runs
        for p in live:
            r = runs[p]
            try:
                r.kinematics(r.q, r.v)
            except Exception as e:  # that run's end, not the batch's
                self.on_error(p, e)
        tip_contacts_all(self.tips, go)
        if self.links is not None:
            link_contacts_all(self.links, go)

    def step(self, live: Sequence[int], go: np.ndarray) -> None:
        """One plant step of each live run under its torque buffer, after :meth:`kinematics`.

        Args:
            live: The runs to step.
            go: As :meth:`kinematics`.
        """
        runs, crba, nle = self.runs, pin.crba, pin.nonLinearEffects
        for p in live:
            if go[p]:
                r = runs[p]
                try:  # into r.mass, r.bias (the coupled step reads them there)
                    crba(r.model, r.data, r.q)
                    nle(r.model, r.data, r.q, r.v)
                except Exception as e:
                    self.on_error(p, e)
        self._coupled_all(self.coupled, go)
        for p in live:
            if go[p]:
                r = runs[p]
                try:
                    scene, h = r.scene, r.h
                    if r.has_ground and scene._checked_dt != h:  # ObjectScene.step's check
                        scene._check_stiffness(h)
                    t = r.clock[0]
                    # outside every window's edges the stage answers False: not asked
                    if r.early <= t < r.late and r.pushes(t):
                        r.wrench[:] = r.push
                        r.pushed = True
                    elif r.pushed:
                        r.wrench[:] = 0.0
                        r.pushed = False
                    scene.time += h  # as the bound advance (the clock: in the kernel)
                except Exception as e:
                    self.on_error(p, e)
        world_advance_all(self.advance, go)

    def on_error(self, p: int, error: BaseException) -> None:  # replaced by the driver
        """Called with a run whose Python part raised; the driver ends that run."""
        raise error


__all__ = [
    "BatchPinocchioPlant",
    "coupled_step_all",
    "coupled_step_with_links_all",
    "link_contacts_all",
    "refusal",
    "tip_contacts_all",
    "typed_list",
    "world_advance_all",
]
