"""Figures like the paper's Figures 6-13, drawn with matplotlib (headless).

:func:`make_figures` builds them (matplotlib ``Figure`` objects, by file
name), :func:`write_figures` saves them as PNG.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")  # files only; never open a window
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.layout_engine import ConstrainedLayoutEngine

if TYPE_CHECKING:
    from multifinger.paper.experiments import Experiments

_AXES = "xyz"
#: Line styles of Figure 7's three joints: their errors coincide, so each gets
#: its own dash pattern and marker (offset along the curve) to stay visible.
STEP_STYLES: tuple[dict[str, Any], ...] = (
    {"ls": "-", "lw": 2.4, "marker": "o", "markevery": (0, 0.12)},
    {"ls": "--", "lw": 1.6, "marker": "s", "markevery": (0.04, 0.12)},
    {"ls": ":", "lw": 1.6, "marker": "^", "markevery": (0.08, 0.12)},
)


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _note_below(fig: plt.Figure, text: str, height: float) -> None:
    """Write ``text`` under the axes, in a band ``height`` (fraction of the figure) kept free."""
    fig.text(0.01, 0.0, text, fontsize=7.5, va="bottom")
    engine = fig.get_layout_engine()
    assert isinstance(engine, ConstrainedLayoutEngine)
    engine.set(rect=(0.0, height, 1.0, 1.0 - height))


def _spring_note(exp: Experiments, role: str) -> str:
    """Why fingertip 1 feels a force at t = 0: eqs (10)-(12) act at every distance."""
    sc, r = exp.scenarios[role], exp.results[role]
    k = sc.contact.stiffness  # type: ignore[union-attr]
    obj = np.array(sc.contact.anchors["f1_tip"])  # type: ignore[union-attr]
    gap = (r.tip_positions[0, 0] - obj) * 1e3
    d = float(np.linalg.norm(gap))
    f0 = float(np.linalg.norm(r.contact_force[0, 0]))
    return (
        f"t = 0: the tip is {d:.1f} mm from its object point (Δx = {gap[0]:.1f}, "
        f"Δy = {gap[1]:.1f} mm) and already feels {f0 * 1e3:.1f} mN: the paper's spring\n"
        f"F = k_object (X_tip − X_obj) (eqs 10-12) acts at every distance, not only in "
        f"contact (k_object = {k:g} N/m × {d:.1f} mm)"
    )


def _tip_motion(exp: Experiments, role: str, title: str) -> plt.Figure:
    sc, r = exp.scenarios[role], exp.results[role]
    target = np.array(sc.reference.targets[0].position) * 1e3  # type: ignore[union-attr]
    obj = np.array(sc.contact.anchors["f1_tip"]) * 1e3  # type: ignore[union-attr]
    fig, axes = plt.subplots(2, 2, figsize=(9, 5.5), sharex=True, layout="constrained")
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
    return fig


def make_figures(exp: Experiments) -> dict[str, plt.Figure]:
    """The figures, by PNG file name (close them, or save with :func:`write_figures`)."""
    figs: dict[str, plt.Figure] = {}
    r = exp.results["sine"]
    fig, axes = plt.subplots(
        2, 3, figsize=(11, 5.5), sharex=True, sharey=True, layout="constrained"
    )
    for j, ax in enumerate(axes.flat):
        ax.plot(r.t, r.q_ref[:, j], "k--", lw=1.0, label="desired")
        ax.plot(r.t, r.q[:, j], lw=1.2, label="joint")
        ax.set_title(r.joint_names[j], fontsize=9)
        ax.set_xlabel("t [s]")
    axes[0, 0].set_ylabel("θ [rad]")
    axes[1, 0].set_ylabel("θ [rad]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Figure 6: joint tracking of θ_d = 0.2 sin(πt)")
    figs["fig06_joint_tracking_sine.png"] = fig

    r = exp.results["step"]
    fig, ax = plt.subplots(figsize=(7, 4.2), layout="constrained")
    errors = np.degrees(r.joint_error[:, :3])
    for j, style in enumerate(STEP_STYLES):
        ax.plot(r.t, errors[:, j], ms=5, mfc="none", label=r.joint_names[j], **style)
    spread = float(np.ptp(errors, axis=1).max())
    ax.text(
        0.97,
        0.55,
        f"the three curves coincide: they differ by at most {spread:.1g}°\n"
        "(computed torque decouples the joints; all three have\n"
        "the same gains and the same 20° step)",
        transform=ax.transAxes,
        ha="right",
        va="center",
        fontsize=8,
    )
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tracking error e = θ_d − θ [deg]")
    ax.set_title("Figure 7: finger 1 joint errors for a 20° step")
    ax.legend()
    figs["fig07_step_errors_finger1.png"] = fig

    figs["fig08_tip1_with_impedance.png"] = _tip_motion(
        exp, "with_impedance", "Figure 8: fingertip 1 with impedance"
    )

    fig, ax = plt.subplots(figsize=(7, 4.6), layout="constrained")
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
    _note_below(fig, _spring_note(exp, "with_impedance"), 0.1)
    figs["fig09_contact_force.png"] = fig

    figs["fig10_tip1_without_impedance.png"] = _tip_motion(
        exp, "without_impedance", "Figure 10: fingertip 1 without impedance"
    )

    r = exp.results["noisy"]
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.6), sharex=True, layout="constrained")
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
    _note_below(fig, _spring_note(exp, "noisy"), 0.08)
    figs["fig11_noisy_contact_force.png"] = fig

    fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
    n = (r.measured_force - r.contact_force)[:, 0, :2].ravel() * 1e3
    ax.hist(n, bins=60, density=True, color="0.5", label="samples (x and y)")
    sigma = float(np.std(n))
    xs = np.linspace(n.min(), n.max(), 200)
    pdf = np.exp(-0.5 * (xs / sigma) ** 2) / (sigma * np.sqrt(2 * np.pi))
    ax.plot(xs, pdf, "k", label=f"normal, σ = {sigma:.3g} mN")
    ax.set_xlabel("noise [mN]")
    ax.set_ylabel("probability density [1/mN]")
    ax.legend(fontsize=8)
    ax.set_title(
        f"Figure 12: applied noise, σ = {sigma:.3g} mN, P_s = "
        f"{noise.get('signal_power', float('nan')) * 1e6:.3g} mN²"
    )
    figs["fig12_noise_parameters.png"] = fig

    clean = exp.results["with_impedance"]
    fig, axes = plt.subplots(
        2, 2, figsize=(10, 5), sharex=True, layout="constrained", width_ratios=(1.2, 1)
    )
    k_end = min(len(clean.t), len(r.t))
    for k in range(2):
        ax = axes[k, 0]
        ax.plot(clean.t, clean.tip_positions[:, 0, k] * 1e3, "k-", lw=2.5, label="no noise")
        ax.plot(
            r.t,
            r.tip_positions[:, 0, k] * 1e3,
            color="tab:orange",
            ls="--",
            lw=1.2,
            label="with noise",
        )
        ax.set_ylabel(f"{_AXES[k]} [mm]")
        ax = axes[k, 1]
        diff = (r.tip_positions[:k_end, 0, k] - clean.tip_positions[:k_end, 0, k]) * 1e6
        ax.plot(r.t[:k_end], diff, color="tab:orange", lw=0.8)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_ylabel(f"Δ{_AXES[k]} = noisy − noise-free [µm]")
    axes[0, 0].legend(fontsize=8)
    axes[1, 0].set_xlabel("t [s]")
    axes[1, 1].set_xlabel("t [s]")
    axes[0, 0].set_title("fingertip 1 position")
    axes[0, 1].set_title("difference (the curves on the left overlap)")
    fig.suptitle("Figure 13: fingertip 1 under force-measurement noise")
    figs["fig13_response_under_noise.png"] = fig
    return figs


def write_figures(exp: Experiments, out: Path) -> list[Path]:
    """Write the figures into folder ``out``; returns their paths."""
    return [_save(fig, Path(out) / name) for name, fig in make_figures(exp).items()]
