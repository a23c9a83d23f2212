"""Hands with 10 or more fingers keep the finger-major joint order (issue 10, case 1).

Pinocchio's URDF parser sorts sibling joints by name (``f10_mcp`` before
``f1_mcp``); :meth:`HandModel.from_spec` rebuilds the model finger-major. MuJoCo
keeps the file order, so it is an independent check of order and dynamics.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import random_state
from multifinger.model import HandModel
from multifinger.spec import HandSpec, dumps_spec, load_spec, preset
from multifinger.spec.presets import _paper_phalanges, radial_finger
from multifinger.urdf import urdf_string


def ring_hand(n: int) -> HandSpec:
    """``n`` paper fingers on a circle, finger k's proximal phalanx k mm longer."""
    palm = preset("three").palm
    base = _paper_phalanges()
    fingers = []
    for k in range(n):
        psi = 2 * math.pi * k / n
        prox = base[0]
        phalanges = (
            type(prox)(
                length=prox.length + 1e-3 * k,
                mass=prox.mass,
                com=prox.com,
                inertia=prox.inertia,
                radius=prox.radius,
            ),
            *base[1:],
        )
        position = (0.03 * math.cos(psi), palm.height, -palm.width / 2 + 0.03 * math.sin(psi))
        fingers.append(radial_finger(psi, position, phalanges))
    return HandSpec(name=f"ring{n}", palm=palm, fingers=tuple(fingers))


@pytest.fixture(scope="module", params=[11, 23])
def big(request, tmp_path_factory) -> HandModel:
    """An 11-finger hand built in Python and a 23-finger hand read from TOML."""
    spec = ring_hand(request.param)
    if request.param == 23:
        path = tmp_path_factory.mktemp("hand") / "ring23.toml"
        path.write_text(dumps_spec(spec), encoding="utf-8")
        spec = load_spec(path)
    return HandModel.from_spec(spec)


def test_joints_are_finger_major(big: HandModel) -> None:
    n = big.n_fingers
    assert big.joint_names == big.spec.joint_names()
    assert big.joint_names[:4] == ["f1_mcp", "f1_pip", "f1_dip", "f2_mcp"]
    assert big.finger_slices == tuple(slice(3 * i, 3 * i + 3) for i in range(n))
    assert [f.name for f in big.model.frames if f.name.endswith("_tip")] == big.spec.tip_frames()


def test_limits_and_per_joint_lists_follow_the_joints(big: HandModel) -> None:
    limits = [p.joint for f in big.spec.fingers for p in f.phalanges]
    assert np.array_equal(big.model.lowerPositionLimit, [lim.lower for lim in limits])
    assert np.array_equal(big.model.effortLimit, [lim.effort for lim in limits])
    masses = [big.model.inertias[j].mass for j in range(1, big.model.njoints)]
    assert masses == [p.mass for f in big.spec.fingers for p in f.phalanges]


def test_q0_moves_finger_1_only(big: HandModel) -> None:
    q = np.zeros(big.nq)
    q[:3] = 0.5
    moved = np.linalg.norm(big.fingertip_positions(q) - big.fingertip_positions(0 * q), axis=1)
    assert moved[0] > 1e-3
    assert np.all(moved[1:] == 0.0)


def test_finger_k_has_its_own_lengths(big: HandModel) -> None:
    """Finger k (0-based) has a proximal phalanx k mm longer: its tip reach shows it."""
    tips = big.fingertip_positions(big.neutral())
    for k, f in enumerate(big.spec.fingers):
        reach = np.linalg.norm(tips[k] - np.asarray(f.base_position))
        assert reach == pytest.approx(0.05 + 1e-3 * k + 0.03 + 0.02, abs=1e-12)


def test_m_and_bias_match_mujoco(big: HandModel, tmp_path) -> None:
    mujoco = pytest.importorskip("mujoco")
    path = tmp_path / "hand.urdf"
    path.write_text(urdf_string(big.spec))
    m = mujoco.MjSpec.from_file(str(path)).compile()
    d = mujoco.MjData(m)
    m.opt.gravity[:] = big.gravity_vector
    assert [m.joint(j).name for j in range(m.njnt)] == big.joint_names
    rng = np.random.default_rng(10)
    for _ in range(3):
        q, v, _ = random_state(big, rng)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        scale = np.abs(full).max()
        assert np.abs(full - big.mass_matrix(q)).max() <= 1e-10 * scale
        bias = big.nonlinear_effects(q, v)
        assert np.abs(d.qfrc_bias - bias).max() <= 1e-10 * np.abs(bias).max()


def test_cli_info_lists_f1_first(tmp_path) -> None:
    from multifinger.cli import main

    path = tmp_path / "ring11.toml"
    path.write_text(dumps_spec(ring_hand(11)), encoding="utf-8")
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["info", str(path)]) == 0
    joints = next(line for line in out.getvalue().splitlines() if line.startswith("joints:"))
    assert joints.startswith("joints: f1_mcp, f1_pip, f1_dip, f2_mcp")
    assert "f9_dip, f10_mcp" in joints
