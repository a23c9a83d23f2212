"""Figures like the paper's Figures 6-13, drawn with matplotlib (headless)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")  # files only; never open a window
import matplotlib.pyplot as plt
import numpy as np

if TYPE_CHECKING:
    from multifinger.paper.experiments import Experiments

_AXES = "xyz"


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _tip_motion(exp: Experiments, role: str, title: str, path: Path) -> Path:
    sc, r = exp.scenarios[role], exp.results[role]
    target = np.array(sc.reference.targets[0].position) * 1e3  # type: ignore[union-attr]
    obj = np.array(sc.contact.anchors["f1_tip"]) * 1e3  # type: ignore[union-attr]
    fig, axes = plt.subplots(2, 2, figsize=(9, 5.5), sharex=True)
    for k in range(2):
        ax = axes[0, k]
        ax.plot(r.t, r.tip_positions[:, 0, k] * 1e3, label="fingertip 1")
        ax.axhline(target[k], color="k", ls="--", lw=0.8, label="target")
        ax.axhline(obj[k], color="tab:red", ls=":", lw=1.0, label="object")
        ax.set_ylabel(f"{_AXES[k]} [mm]")
        ax = axes[1, k]
        ax.plot(r.t, r.tip_velocities[:, 0, k] * 1e3, color="tab:green")
        ax.set_ylabel(f"v{_AXES[k]} [mm/s]")
        ax.set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def write_figures(exp: Experiments, out: Path) -> list[Path]:
    """Write the figures; returns their paths."""
    paths = []
    r = exp.results["sine"]
    fig, axes = plt.subplots(2, 3, figsize=(11, 5.5), sharex=True, sharey=True)
    for j, ax in enumerate(axes.flat):
        ax.plot(r.t, r.q_ref[:, j], "k--", lw=1.0, label="desired")
        ax.plot(r.t, r.q[:, j], lw=1.2, label="joint")
        ax.set_title(r.joint_names[j], fontsize=9)
        ax.set_xlabel("t [s]")
    axes[0, 0].set_ylabel("θ [rad]")
    axes[1, 0].set_ylabel("θ [rad]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Figure 6: joint tracking of θ_d = 0.2 sin(πt)")
    paths.append(_save(fig, out / "fig06_joint_tracking_sine.png"))

    r = exp.results["step"]
    fig, ax = plt.subplots(figsize=(7, 4))
    for j in range(3):
        ax.plot(r.t, np.degrees(r.joint_error[:, j]), label=r.joint_names[j])
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tracking error e = θ_d − θ [deg]")
    ax.set_title("Figure 7: finger 1 joint errors for a 20° step")
    ax.legend()
    paths.append(_save(fig, out / "fig07_step_errors_finger1.png"))

    paths.append(
        _tip_motion(
            exp,
            "with_impedance",
            "Figure 8: fingertip 1 with impedance",
            out / "fig08_tip1_with_impedance.png",
        )
    )

    fig, ax = plt.subplots(figsize=(7, 4))
    for role, label in (
        ("with_impedance", "with impedance"),
        ("without_impedance", "without impedance"),
    ):
        rr = exp.results[role]
        ax.plot(rr.t, np.linalg.norm(rr.contact_force[:, 0], axis=1) * 1e3, label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|F_tip1| [mN]")
    ax.set_title("Figure 9: fingertip 1 contact force")
    ax.legend()
    paths.append(_save(fig, out / "fig09_contact_force.png"))

    paths.append(
        _tip_motion(
            exp,
            "without_impedance",
            "Figure 10: fingertip 1 without impedance",
            out / "fig10_tip1_without_impedance.png",
        )
    )

    r = exp.results["noisy"]
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for k, ax in enumerate(axes):
        ax.plot(r.t, r.measured_force[:, 0, k] * 1e3, lw=0.5, color="0.6", label="measured")
        ax.plot(r.t, r.contact_force[:, 0, k] * 1e3, lw=1.2, label="true")
        ax.set_ylabel(f"F{_AXES[k]} [mN]")
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("t [s]")
    noise = r.metadata.get("noise", {})
    axes[0].set_title(
        "Figure 11: contact force with white Gaussian noise "
        f"(SNR {noise.get('snr_db', '?')} dB, seed {noise.get('seed', '?')})"
    )
    paths.append(_save(fig, out / "fig11_noisy_contact_force.png"))

    fig, ax = plt.subplots(figsize=(6, 4))
    n = (r.measured_force - r.contact_force)[:, 0, :2].ravel() * 1e3
    ax.hist(n, bins=60, density=True, color="0.5")
    sigma = float(np.std(n))
    xs = np.linspace(n.min(), n.max(), 200)
    ax.plot(xs, np.exp(-0.5 * (xs / sigma) ** 2) / (sigma * np.sqrt(2 * np.pi)), "k")
    ax.set_xlabel("noise [mN]")
    ax.set_title(
        f"Figure 12: applied noise, σ = {sigma:.3g} mN, P_s = "
        f"{noise.get('signal_power', float('nan')) * 1e6:.3g} mN²"
    )
    paths.append(_save(fig, out / "fig12_noise_parameters.png"))

    clean = exp.results["with_impedance"]
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for k, ax in enumerate(axes):
        ax.plot(clean.t, clean.tip_positions[:, 0, k] * 1e3, "k--", lw=1.0, label="no noise")
        ax.plot(r.t, r.tip_positions[:, 0, k] * 1e3, lw=1.0, label="with noise")
        ax.set_ylabel(f"{_AXES[k]} [mm]")
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("t [s]")
    axes[0].set_title("Figure 13: fingertip 1 under force-measurement noise")
    paths.append(_save(fig, out / "fig13_response_under_noise.png"))
    return paths
