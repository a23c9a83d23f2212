"""Compile the project's numba kernels into the on-disk cache, in two processes.

On a fresh clone numba's cache is empty: every test process (the two xdist
workers and the CLI subprocesses the tests start) would compile the kernels it
meets, some of them more than once at the same time. tests/conftest.py runs
this first when the cache is cold: ``python tests/warm_kernels.py FAMILY``
for the two families at once, so that the compile runs on both cores and every
later process loads the kernels from the cache. Variants it misses compile
where they are first called, as without it.

Families, about equal in compile time: ``batch`` (the lockstep simulator and
the GA's compiled fitness, then the finger links' contacts and the grasps'
lockstep batch, :mod:`multifinger.simulation.lockstep`) and ``grasp`` (the
free-object worlds and the coupled step of the built-in grasp scenarios, every
object shape, the soft contact).
"""

from __future__ import annotations

import dataclasses
import logging
import sys
import warnings

import numpy as np


def batch() -> None:
    """The GA's path (``evaluate.warm_up``, one population, one run diverges), then
    the finger links' contacts (tripod-hold: links on), which ``grasp`` leaves."""
    from multifinger.scenarios import scenario
    from multifinger.tuning import evaluate
    from multifinger.tuning.fitness import Eq75Fitness

    sc = scenario("paper-test2", {"duration": 0.3})
    evaluate.warm_up(sc, Eq75Fitness())
    rng = np.random.default_rng(0)
    gains = np.vstack([rng.uniform(0.1, 2.0, (5, 4)), [[50.0, 50.0, 50.0, 50.0]]])
    evaluate.evaluate_population(sc, gains)
    scenario("paper-test1-step", {"duration": 0.05}).run()
    _inverse_kinematics()
    scenario("tripod-hold", {"duration": 0.05}).run()  # by now ``grasp`` cached the world's
    from multifinger.simulation.lockstep import run_scenarios

    tripod = scenario("tripod-hold", {"duration": 0.05})
    run_scenarios([tripod, tripod], stop_on_drop=True)  # the lockstep batch's P-run loops


def _inverse_kinematics() -> None:
    """The numeric IK's kernels (a moving grasp's references, the synthesis)."""
    from multifinger.model import HandModel
    from multifinger.spec import preset
    from multifinger.trajectory.numeric_ik import fingertip_pinv, solve_fingertips

    hand = HandModel.from_spec(preset("three"))
    q0 = np.full(hand.nq, 0.3)
    tips = hand.fingertip_positions(q0)
    solve_fingertips(hand, np.full(hand.nq, 0.25), tips, strict=False)
    fingertip_pinv(hand.fingertip_jacobian(q0), hand.finger_slices)


def grasp() -> None:
    """Short runs of the grasp scenarios without links first (the fingertips' world and
    the coupled step), then every object shape and the soft contact."""
    from multifinger.scenarios import scenario

    for name in ("trifinger-lift", "pinch-hold", "five-finger-hold", "tripod-grasp"):
        scenario(name, {"duration": 0.05}).run()
    tripod = scenario("tripod-hold", {"duration": 0.05, "contact.links": False})
    for shape in ({"shape": "capsule", "radius": 0.02, "length": 0.01},
                  {"shape": "cylinder", "radius": 0.025, "length": 0.04}):  # fmt: skip
        obj = dataclasses.replace(tripod.object, **shape)
        dataclasses.replace(tripod, object=obj).run()
    soft = dataclasses.replace(tripod.grasp, contact_type="soft", torsional_friction=0.001)
    dataclasses.replace(tripod, grasp=soft).run()


FAMILIES = {"batch": batch, "grasp": grasp}

if __name__ == "__main__":
    logging.disable(logging.WARNING)
    warnings.simplefilter("ignore")
    FAMILIES[sys.argv[1]]()
