"""Figures of a held object: pose error, contact forces against the cone, QP vs pinv."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never open a window
import matplotlib.pyplot as plt
import numpy as np

from multifinger.control.object_trajectory import ObjectTrajectory
from multifinger.io_utils import atomic_path
from multifinger.objects.body_state import quaternion_to_rotation
from multifinger.simulation.result import SimulationResult


def _save(fig: plt.Figure, path: str | Path) -> Path:
    fig.tight_layout()
    p = Path(path)
    with atomic_path(p) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return p


def _errors(result: SimulationResult, target: ObjectTrajectory) -> tuple[np.ndarray, np.ndarray]:
    """Position error [mm] and orientation error [deg] over time."""
    o = result.objects
    assert o is not None
    p_d = target.sample(result.t)[0]
    position = np.linalg.norm(o.position - p_d, axis=1) * 1e3
    rot = np.array([quaternion_to_rotation(q) for q in o.quaternion])
    rel = target.rotation @ np.transpose(rot, (0, 2, 1))
    cos = np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1)
    return position, np.degrees(np.arccos(cos))


def _normal_tangential(result: SimulationResult) -> tuple[np.ndarray, np.ndarray]:
    """Normal (into the object) and tangential force of each fingertip (K, N) [N]."""
    o = result.objects
    assert o is not None
    f = result.contact_force
    fn = -(f * o.contact_normals).sum(axis=2)
    ft = np.linalg.norm(f + fn[..., None] * o.contact_normals, axis=2)
    return fn, ft


def object_error_figure(
    result: SimulationResult, target: ObjectTrajectory, path: str | Path
) -> Path:
    """Object position and orientation error against time."""
    position, angle = _errors(result, target)
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    axes[0].plot(result.t, position)
    axes[0].set_ylabel("position error [mm]")
    axes[1].plot(result.t, angle, color="tab:orange")
    axes[1].set_ylabel("orientation error [deg]")
    axes[1].set_xlabel("t [s]")
    axes[0].set_title("object pose error")
    return _save(fig, path)


def contact_force_figure(result: SimulationResult, friction: float, path: str | Path) -> Path:
    """Each fingertip's normal force, tangential force and the cone boundary mu f_n."""
    fn, ft = _normal_tangential(result)
    n = fn.shape[1]
    fig, axes = plt.subplots(n, 1, figsize=(8, 1.9 * n + 0.8), sharex=True, squeeze=False)
    for i, name in enumerate(result.tip_frames):
        ax = axes[i, 0]
        ax.plot(result.t, fn[:, i], label="normal $f_n$")
        ax.plot(result.t, ft[:, i], label=r"tangential $|f_t|$")
        ax.plot(result.t, friction * np.maximum(fn[:, i], 0), "k--", lw=0.8, label=r"$\mu f_n$")
        ax.set_ylabel(f"{name} [N]")
        if i == 0:
            ax.legend(loc="upper right", fontsize=8, ncol=3)
    axes[-1, 0].set_xlabel("t [s]")
    axes[0, 0].set_title(f"contact forces against the friction cone (plant mu = {friction:g})")
    return _save(fig, path)


def allocation_comparison_figure(
    results: Mapping[str, SimulationResult],
    target: ObjectTrajectory,
    friction: float,
    path: str | Path,
) -> Path:
    """Object error and the worst friction use of several allocation methods side by side."""
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for label, result in results.items():
        position, _ = _errors(result, target)
        fn, ft = _normal_tangential(result)
        use = np.where(fn > 1e-9, ft / np.maximum(friction * fn, 1e-12), 0.0).max(axis=1)
        axes[0].plot(result.t, position, label=label)
        axes[1].plot(result.t, use, label=label)
    axes[0].set_ylabel("object position error [mm]")
    axes[1].axhline(1.0, color="k", ls="--", lw=0.8)
    axes[1].set_ylabel(r"max $|f_t| / (\mu f_n)$")
    axes[1].set_xlabel("t [s]")
    axes[0].legend()
    axes[0].set_title("force allocation: QP vs pseudo-inverse")
    return _save(fig, path)


__all__ = ["allocation_comparison_figure", "contact_force_figure", "object_error_figure"]
