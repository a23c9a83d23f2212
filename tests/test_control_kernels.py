"""The grasp controller's compiled object PD (control/kernels.py) against its numpy formula."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from multifinger.control.kernels import object_wrench


def test_object_wrench_is_the_pd_law_with_feed_forward_and_gyroscopic_terms():
    rng = np.random.default_rng(4)
    for _ in range(20):
        rot = Rotation.random(random_state=rng).as_matrix()
        rot_d = Rotation.random(random_state=rng).as_matrix()
        a = rng.normal(size=(3, 3))
        inertia = a @ a.T + np.eye(3)
        pos, vel, omega, feed, alpha, omega_d, known = rng.normal(size=(7, 3))
        kp_m, kv_m, kr, kw = 4.0, 0.6, 100.0, 20.0
        error = pin.log3(rot_d @ rot.T)
        out = np.zeros(6)
        object_wrench(
            feed, pos, vel, rot, omega, inertia, kp_m, kv_m, kr, kw, error, alpha, omega_d,
            known, out,
        )  # fmt: skip
        inertia_w = rot @ inertia @ rot.T
        torque = inertia_w @ (alpha + kr * error + kw * (omega_d - omega))
        torque += np.cross(omega, inertia_w @ omega) - known
        assert np.allclose(out[:3], feed - kp_m * pos - kv_m * vel, atol=1e-12)
        assert np.allclose(out[3:], torque, atol=1e-11)


def test_two_point_contacts_lose_exactly_the_torque_about_their_line():
    """After the projection, the torque is what G f can give: (a - p) x F along the axis."""
    from multifinger.control.kernels import drop_line_torque

    rng = np.random.default_rng(7)
    for _ in range(20):
        points = rng.normal(size=(3, 3))
        depth = np.array([1e-4, -1.0, 2e-4])  # the middle one does not touch
        pos, wrench = rng.normal(size=3), rng.normal(size=6)
        before = wrench.copy()
        along = drop_line_torque(points, depth, pos, wrench)
        a, b = points[0], points[2]
        axis = (b - a) / np.linalg.norm(b - a)
        assert np.allclose(wrench[:3], before[:3])
        assert np.isclose(axis @ wrench[3:], axis @ np.cross(a - pos, wrench[:3]), atol=1e-12)
        assert np.allclose(before[3:] - wrench[3:], along * axis, atol=1e-12)
