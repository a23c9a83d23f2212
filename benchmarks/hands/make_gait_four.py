"""Write benchmarks/hands/gait_four.toml, the four-finger hand of the in-air gait benchmark.

Run from the repository root: ``python benchmarks/hands/make_gait_four.py``.
The design is explained in the file's header and in docs/manipulation.md
("In-air finger gaiting").
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from multifinger.spec.finger import FingerSpec
from multifinger.spec.hand import HandSpec
from multifinger.spec.palm import PalmSpec
from multifinger.spec.phalanx import Inertia, JointLimits, Phalanx
from multifinger.spec.toml_io import dumps_spec

#: The held cube's centre [m] and the MCP joints' distance from it [m].
CUBE_CENTER = np.array([0.0, 0.06, -0.1])
BASE_DISTANCE = 0.105
#: Phalanx lengths [m], linear density [kg/m], joint limit [rad], effort [N m], tip radius [m].
LENGTHS = (0.045, 0.035, 0.025)
DENSITY = 0.6
LIMIT = 2.2
EFFORT = 1.0
TIP_RADIUS = 0.006

HEADER = (
    Path(__file__).with_name("gait_four.toml").read_text().split("# multifinger hand")[0]
    if Path(__file__).with_name("gait_four.toml").exists()
    else ""
)


def phalanx(length: float) -> Phalanx:
    """A uniform rod phalanx of :data:`DENSITY` with the gait hand's joint."""
    mass = DENSITY * length
    return Phalanx(
        length=length,
        mass=mass,
        com=length / 2,
        inertia=Inertia.cylinder(mass, length, 0.005),
        radius=0.005,
        joint=JointLimits(lower=-LIMIT, upper=LIMIT, effort=EFFORT, velocity=10.0),
    )


def gait_four() -> HandSpec:
    """Four horizontal planar fingers round the cube, joint axes vertical (+y)."""
    fingers = []
    for c, s in ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)):
        out = np.array([c, 0.0, s])  # from the cube's centre to the finger's base
        x = -out
        z = np.array([0.0, 1.0, 0.0])
        rotation = np.column_stack([x, np.cross(z, x), z])
        with warnings.catch_warnings():  # roll = pi/2: scipy warns of gimbal lock, the angles hold
            warnings.simplefilter("ignore")
            rpy = Rotation.from_matrix(rotation).as_euler("xyz")
        base = CUBE_CENTER + BASE_DISTANCE * out
        fingers.append(
            FingerSpec(
                base_position=tuple(float(round(b, 12)) + 0.0 for b in base),
                base_rpy=tuple(float(round(a, 15)) + 0.0 for a in rpy),
                phalanges=tuple(phalanx(length) for length in LENGTHS),
                tip_radius=TIP_RADIUS,
            )
        )
    palm = PalmSpec(length=0.2, height=0.02, width=0.2)
    return HandSpec(name="gait_four", palm=palm, fingers=tuple(fingers))


if __name__ == "__main__":
    path = Path(__file__).with_name("gait_four.toml")
    path.write_text(HEADER + dumps_spec(gait_four()))
    print(f"wrote {path}")
