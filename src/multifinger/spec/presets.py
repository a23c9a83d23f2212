"""Built-in hands: the paper's two-finger hand, a tripod and a five-finger hand.

All three use the paper's phalanx model (planar three-phalanx fingers, COM at
mid-length, slender-rod inertia). Their design is documented in
``docs/hands.md`` and in each ``robots/<name>/README.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from multifinger.exceptions import ArgumentError, SpecError
from multifinger.spec.finger import FingerSpec
from multifinger.spec.hand import HandSpec
from multifinger.spec.palm import PalmSpec
from multifinger.spec.phalanx import Inertia, Phalanx


def mm(value: float) -> float:
    """Convert millimetres to metres (by division, so 70 mm prints as 0.07)."""
    return value / 1e3


#: Radius of the drawn phalanx cylinders and fingertip spheres of the presets [m].
PRESET_RADIUS = 0.005


def _paper_phalanges() -> tuple[Phalanx, Phalanx, Phalanx]:
    """Table 1 of the paper in SI units.

    Table 1 gives one moment of inertia per phalanx, about the joint axis z
    through the COM (it equals m L^2 / 12 to the table's rounding). A 3-D
    tensor also needs Ixx and Iyy, which planar motion never excites: we use
    Iyy = Izz (slender rod) and Ixx = m r^2 / 2 (a cylinder of the drawn
    radius about its axis), which satisfies the triangle inequality.
    """
    table = (  # (L [mm], d [mm], m [g], I [g mm^2])
        (50.0, 25.0, 34.0, 7083.0),
        (30.0, 15.0, 15.0, 1125.0),
        (20.0, 10.0, 12.0, 400.0),
    )
    phalanges = []
    radius_mm = PRESET_RADIUS * 1e3
    for length, com, mass, inertia in table:
        # Divide rather than multiply by 1e-3 / 1e-9 so the SI values print
        # exactly as the table's (7083 g mm^2 -> 7.083e-06 kg m^2).
        izz = inertia / 1e9
        ixx = mass * radius_mm**2 / 2.0 / 1e9
        phalanges.append(
            Phalanx(
                length=length / 1e3,
                mass=mass / 1e3,
                com=com / 1e3,
                inertia=Inertia(ixx=ixx, iyy=izz, izz=izz),
                radius=PRESET_RADIUS,
            )
        )
    return (phalanges[0], phalanges[1], phalanges[2])


def _rod_phalanges(lengths_mm: Sequence[float], linear_density: float) -> tuple[Phalanx, ...]:
    """Phalanges of uniform solid cylinders: mass = density * length, COM at mid-length.

    Args:
        lengths_mm: Phalanx lengths [mm].
        linear_density: Mass per length [kg/m].
    """
    out = []
    for length_mm in lengths_mm:
        length = mm(length_mm)
        mass = linear_density * length
        out.append(
            Phalanx(
                length=length,
                mass=mass,
                com=length / 2,
                inertia=Inertia.cylinder(mass, length, PRESET_RADIUS),
                radius=PRESET_RADIUS,
            )
        )
    return tuple(out)


def radial_finger(
    psi: float, position: Sequence[float], phalanges: Sequence[Phalanx]
) -> FingerSpec:
    """A finger whose stretched direction is horizontal at angle ``psi``.

    The finger points along (cos psi, 0, sin psi) of the hand base frame,
    flexes towards +y, and its joint axis is (-sin psi, 0, cos psi): the finger
    base frame is the hand base frame turned by -psi about y. ``psi = 0`` is the
    paper's finger 1, ``psi = pi`` its mirrored finger 2.

    Args:
        psi: Heading of the stretched finger, measured from +x
            towards +z [rad].
        position: MCP joint position in the hand base frame [m].
        phalanges: Proximal, intermediate and distal phalanx.
    """
    return FingerSpec(
        base_position=tuple(position),
        base_rpy=(0.0, -psi if psi else 0.0, 0.0),  # no -0.0 in files
        phalanges=tuple(phalanges),
        tip_radius=PRESET_RADIUS,
    )


def paper_hand() -> HandSpec:
    """The paper's two-finger hand (Section 2, Table 1), in SI units.

    Palm L0 = 70 mm, h = 100 mm, b = 50 mm; finger 1's MCP joint at
    (L0/2, h, -b/2) pointing +x, finger 2's at (-L0/2, h, -b/2) mirrored (turned
    by pi about y) so that eqs (2) and (3) both hold with positive angles
    flexing towards +y.
    """
    palm = PalmSpec(length=mm(70), height=mm(100), width=mm(50))
    phalanges = _paper_phalanges()
    y, z = palm.height, -palm.width / 2
    return HandSpec(
        name="two_finger_paper",
        palm=palm,
        fingers=(
            radial_finger(0.0, (palm.length / 2, y, z), phalanges),
            radial_finger(math.pi, (-palm.length / 2, y, z), phalanges),
        ),
    )


def three_finger_hand() -> HandSpec:
    """A tripod: three paper fingers 120 degrees apart on a square palm.

    Palm 70 x 100 x 70 mm; the MCP joints sit on a circle of radius 35 mm
    around (0, h, -b/2), at headings 0, 120 and 240 degrees, each finger pointing
    radially outwards when stretched and flexing up (+y) and inwards.
    """
    palm = PalmSpec(length=mm(70), height=mm(100), width=mm(70))
    phalanges = _paper_phalanges()
    radius = mm(35)
    fingers = []
    # cos and sin of the headings built exactly (libm's cos(2 pi / 3) differs between
    # processors in the last bit; sqrt is correctly rounded everywhere)
    half_root3 = math.sqrt(3.0) / 2
    for k, (cos_psi, sin_psi) in enumerate(((1.0, 0.0), (-0.5, half_root3), (-0.5, -half_root3))):
        psi = 2 * math.pi * k / 3
        position = (radius * cos_psi, palm.height, -palm.width / 2 + radius * sin_psi)
        fingers.append(radial_finger(psi, position, phalanges))
    return HandSpec(name="three_finger", palm=palm, fingers=tuple(fingers))


def five_finger_hand() -> HandSpec:
    """Four fingers side by side and an opposable thumb facing them.

    Palm 80 x 100 x 80 mm. Index, middle, ring and little fingers sit on the +x
    edge at z = -b/2 + (-27, -9, 9, 27) mm, pointing +x; the thumb sits on the
    -x edge at z = -b/2, pointing -x (mirrored like the paper's finger 2), so it
    closes against the other four. Phalanx lengths follow human proportions;
    each phalanx is a uniform solid cylinder of 0.6 g/mm (the paper's phalanges weigh
    0.5-0.68 g/mm).
    """
    palm = PalmSpec(length=mm(80), height=mm(100), width=mm(80))
    density = 0.6  # [kg/m] = 0.6 g/mm
    y, zc = palm.height, -palm.width / 2
    x = palm.length / 2
    lengths = {  # [mm] proximal, intermediate, distal
        "index": (45.0, 25.0, 18.0),
        "middle": (50.0, 30.0, 20.0),
        "ring": (47.0, 28.0, 19.0),
        "little": (38.0, 22.0, 16.0),
    }
    offsets = (-27.0, -9.0, 9.0, 27.0)  # [mm] along z
    fingers = [
        radial_finger(0.0, (x, y, zc + mm(dz)), _rod_phalanges(lengths[n], density))
        for n, dz in zip(lengths, offsets)
    ]
    thumb = radial_finger(math.pi, (-x, y, zc), _rod_phalanges((40.0, 30.0, 25.0), density))
    return HandSpec(name="five_finger", palm=palm, fingers=(*fingers, thumb))


#: Preset name -> factory. ``paper``, ``three`` and ``five`` are the public names.
PRESETS: dict[str, Callable[[], HandSpec]] = {
    "paper": paper_hand,
    "three": three_finger_hand,
    "five": five_finger_hand,
}


def preset(name: str) -> HandSpec:
    """Return a built-in hand by name.

    Args:
        name: One of ``paper``, ``three``, ``five``.

    Raises:
        SpecError: If the name is unknown (the message lists the presets).
    """
    try:
        return PRESETS[name]()
    except KeyError:
        raise SpecError("preset", name, f"must be one of {', '.join(PRESETS)}") from None


def as_spec(spec: HandSpec | str, field: str = "spec") -> HandSpec:
    """Return ``spec`` itself, or the preset it names (what spec-taking functions accept).

    Args:
        spec: A :class:`HandSpec`, or a preset name (``paper``, ``three``, ``five``).
        field: Argument name for the error.

    Raises:
        ArgumentError: If ``spec`` is neither a :class:`HandSpec` nor a string.
        SpecError: If it is an unknown preset name (the message lists the presets).
    """
    if isinstance(spec, HandSpec):
        return spec
    if isinstance(spec, str):
        return preset(spec)
    raise ArgumentError(field, spec, "must be a HandSpec or a preset name such as 'paper'")
