"""Model mismatch: the controller's model of the hand differs from the plant."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import pinocchio as pin

from multifinger import validation as v
from multifinger.exceptions import SpecError
from multifinger.model.hand_model import HandModel
from multifinger.spec.hand import HandSpec
from multifinger.spec.phalanx import Inertia, Phalanx
from multifinger.spec.presets import as_spec


def _scaled_phalanx(p: Phalanx, mass: float, length: float) -> Phalanx:
    i = p.inertia
    k = mass * length**2  # inertia scales as m L^2
    return dataclasses.replace(
        p,
        length=p.length * length,
        com=p.com * length,
        mass=p.mass * mass,
        inertia=Inertia(
            ixx=i.ixx * k,
            iyy=i.iyy * k,
            izz=i.izz * k,
            ixy=i.ixy * k,
            ixz=i.ixz * k,
            iyz=i.iyz * k,
        ),
    )


def scaled_spec(spec: HandSpec | str, mass_fraction: float, length_fraction: float) -> HandSpec:
    """A spec (or preset, by name) whose phalanx masses and lengths are scaled by (1 + fraction).

    COM distances scale with the lengths and inertias as m L^2; the palm and
    the finger placements are kept.
    """
    spec = as_spec(spec)
    m, s = 1.0 + mass_fraction, 1.0 + length_fraction
    fingers = tuple(
        dataclasses.replace(f, phalanges=tuple(_scaled_phalanx(p, m, s) for p in f.phalanges))
        for f in spec.fingers
    )
    return dataclasses.replace(spec, fingers=fingers)


def mismatched_model(
    model: HandModel, mass_fraction: float = 0.0, length_fraction: float = 0.0
) -> HandModel:
    """The controller's belief of a hand whose masses and lengths are off.

    Every moving link's mass (and inertia, as m L^2) is scaled by
    ``1 + mass_fraction``, every phalanx length (joint-to-joint and joint-to-tip
    distance, and the COM offsets) by ``1 + length_fraction``. Hands built
    from a spec are rebuilt from the scaled spec (so the controller's inverse
    kinematics uses the wrong lengths too); URDF hands are scaled on the
    Pinocchio model (placements of joints and frames below the first joint of
    each finger).

    Args:
        model: The true hand (the plant).
        mass_fraction: Relative mass error, in (-1, 10).
        length_fraction: Relative length error, in (-1, 10).

    Returns:
        A new :class:`HandModel` with the same orientation and gravity.
    """
    fm = v.in_range(mass_fraction, "mass_fraction", -0.99, 10.0)
    fl = v.in_range(length_fraction, "length_fraction", -0.99, 10.0)
    if model.spec is not None:
        return HandModel.from_spec(
            scaled_spec(model.spec, fm, fl), orientation=model.orientation, gravity=model.gravity
        )
    m = pin.Model(model.model)
    mass, length = 1.0 + fm, 1.0 + fl
    for j in range(1, m.njoints):
        inertia = m.inertias[j]
        m.inertias[j] = pin.Inertia(
            inertia.mass * mass, inertia.lever * length, inertia.inertia * mass * length**2
        )
        if m.parents[j] != 0:
            m.jointPlacements[j].translation = m.jointPlacements[j].translation * length
    for frame in m.frames:
        if frame.parentJoint != 0 and frame.type != pin.FrameType.JOINT:
            frame.placement.translation = frame.placement.translation * length
    return HandModel(
        m,
        model.tip_frames,
        orientation=model.orientation,
        gravity=model.gravity,
        tip_radii=model.tip_radii,
    )


def with_link_masses(model: HandModel, fractions: Sequence[float]) -> HandModel:
    """A copy of ``model`` whose moving links weigh ``1 + fractions[j]`` times as much.

    Link j is the body of joint j (joint order); its mass and rotational
    inertia scale together (the centre of mass stays). Lengths, the spec (for
    the inverse kinematics) and the orientation are kept.

    Args:
        model: The hand.
        fractions: One relative error per joint, each in (-1, 10).

    Raises:
        SpecError: Wrong count or a fraction out of range (``link_mass_fractions[j]``).
    """
    values = list(fractions)
    if len(values) != model.nq:
        raise SpecError(
            "link_mass_fractions", values, f"must give one fraction per joint ({model.nq})"
        )
    m = pin.Model(model.model)
    for j, f in enumerate(values):
        scale = 1.0 + v.in_range(f, f"link_mass_fractions[{j}]", -0.99, 10.0)
        joint = j + 1  # joint 0 is the universe; the model's joints are 1-dof
        inertia = m.inertias[joint]
        m.inertias[joint] = pin.Inertia(
            inertia.mass * scale, inertia.lever, inertia.inertia * scale
        )
    return HandModel(
        m,
        model.tip_frames,
        orientation=model.orientation,
        gravity=model.gravity,
        spec=model.spec,
        tip_radii=model.tip_radii,
    )
