"""Edge cases found in review: copies, single-sample runs, missing extras, huge inputs."""

from __future__ import annotations

import copy
import dataclasses
import pickle
import subprocess
import sys

import numpy as np
import pytest

from multifinger import HandModel, preset
from multifinger.control import HandController, JointPDGains
from multifinger.exceptions import SimulationDivergedError, SpecError
from multifinger.scenarios import NoiseSpec, scenario
from multifinger.simulation import BatchSimulator, Simulator
from multifinger.trajectory import Step


def test_copied_and_pickled_models_simulate_the_same() -> None:
    sim, q0 = dataclasses.replace(scenario("paper-test2"), duration=0.3).build()
    reference = sim.run(0.3, q0)
    for clone in (copy.deepcopy(sim), pickle.loads(pickle.dumps(sim))):
        again = clone.run(0.3, q0)
        assert np.array_equal(again.q, reference.q)
        assert np.array_equal(again.tip_positions, reference.tip_positions)
    hand = HandModel.from_spec(preset("three"))
    q, v = np.full(9, 0.3), np.full(9, 0.1)
    expected = [a.copy() for a in hand.tip_kinematics(q, v)]
    for clone in (copy.deepcopy(hand), pickle.loads(pickle.dumps(hand))):
        clone.tip_kinematics(np.zeros(9), np.zeros(9))  # the buffers are its own
        for got, want in zip(clone.tip_kinematics(q, v), expected):
            assert np.array_equal(got, want)
        assert clone.tip_jacobian_transpose.base is clone.tip_kinematics(q, v)[2]


@pytest.mark.parametrize("duration", [0.0, 0.0004])
def test_divergence_in_a_single_sample_run_is_reported(duration: float) -> None:
    hand = HandModel.from_spec(preset("paper"))
    ctrl = HandController(hand, JointPDGains(kp=1e12, kv=1e6))
    sim = Simulator(hand, ctrl, Step(tuple(np.zeros(6)), tuple(np.full(6, 0.3))))
    with pytest.raises(SimulationDivergedError, match=r"step 1 \(t = 0\.0010 s\)"):
        sim.run(duration, q0=np.zeros(6))


def test_measured_noise_power_without_contact_is_a_clear_error() -> None:
    sc = dataclasses.replace(scenario("paper-test1-step"), duration=0.05, noise=NoiseSpec(20.0))
    with pytest.raises(SpecError, match=r"noise.signal_power .*no contact force to measure"):
        sc.run()


def test_huge_runs_are_refused_before_allocating() -> None:
    sim, q0 = scenario("paper-test2").build()
    with pytest.raises(SpecError, match=r"duration = 100000\.0 is invalid: must be <= 10000 s"):
        sim.run(1e5, q0)


def test_batch_follows_a_change_of_gravity() -> None:
    """The model pool is rebuilt when the plant's gravity changes (not a stale copy)."""
    sc = dataclasses.replace(scenario("paper-test2"), duration=0.2)
    sim, q0 = sc.build()
    batch = BatchSimulator(sim.plant, sim.controller, sim.reference, sim.contact)
    gains = np.array([[1.8089, 1.0, 1.0, 1.0]])
    batch.run(gains, 0.2, q0)
    sim.plant.set_gravity(sim.plant.orientation, 2.0)
    batch.run(gains, 0.2, q0)
    pool = batch._pool(1)
    assert np.allclose(pool.getModel(0).gravity.linear, [0.0, -2.0, 0.0])


@pytest.mark.slow
def test_commands_work_without_meshcat(tmp_path) -> None:
    """Only ``view`` needs the viz extra: block meshcat and run another command.

    One interpreter with meshcat blocked runs both commands, ``urdf`` first (it
    must not need meshcat) then ``view`` (one line naming the package).
    """
    code = (
        "import sys; sys.modules['meshcat'] = None\n"
        "from multifinger.cli import main\n"
        f"urdf = main(['urdf', 'paper', '-o', r'{tmp_path / 'p.urdf'}'])\n"
        "print('urdf exit', urdf, file=sys.stderr, flush=True)\n"
        f"sys.exit(main(['view', 'paper', '--html', r'{tmp_path / 'p.html'}']))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    first, _, rest = done.stderr.partition("\n")
    assert first == "urdf exit 0", done.stderr
    assert (tmp_path / "p.urdf").is_file()
    assert done.returncode == 2
    assert "Traceback" not in rest
    assert len(rest.strip().splitlines()) == 1 and "pip install meshcat" in rest
    assert not (tmp_path / "p.html").exists()


def test_absurd_tuning_bounds_are_refused() -> None:
    from multifinger.tuning.space import GainSpace

    with pytest.raises(SpecError, match=r"bounds\.kf1 .*<= 1e\+06"):
        GainSpace.create(bounds={"kf1": (0.0, 1e308)})
