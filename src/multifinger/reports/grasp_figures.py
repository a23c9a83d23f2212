"""Figures of a held object: pose error, contact forces against the cone, QP vs pinv.

Every figure takes the scenario's event windows (:func:`scenario_windows`):
the pushes on the object (``[[disturbance]]`` and ``[random_pushes]``) and the
object's moves to its ``[[grasp.waypoints]]`` (a *lift* when the move is
mostly against gravity), shaded over the time axis.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal, NamedTuple

import matplotlib

matplotlib.use("Agg")  # files only; never open a window
import matplotlib.pyplot as plt
import numpy as np

from multifinger.control.object_trajectory import ObjectTrajectory
from multifinger.io_utils import atomic_path
from multifinger.objects.body_state import quaternions_to_rotations
from multifinger.simulation.result import SimulationResult

#: Shading of each kind of window: colour, opacity.
WINDOW_STYLE = {"push": ("tab:red", 0.13), "lift": ("tab:blue", 0.11), "move": ("tab:purple", 0.11)}


class EventWindow(NamedTuple):
    """A time window of a grasp scenario, shaded in the figures.

    Attributes:
        kind: ``"push"`` (a disturbance on the object), ``"lift"`` (a move
            to a waypoint mostly against gravity) or ``"move"`` (another move).
        start: When it begins [s].
        end: When it ends [s].
    """

    kind: Literal["push", "lift", "move"]
    start: float
    end: float


def scenario_windows(sc: Any) -> tuple[EventWindow, ...]:
    """The pushes and the moves of a scenario, in time order.

    Pushes: each ``[[disturbance]]`` over ``[start, start + duration]`` and
    each push the scenario's ``random_pushes`` draws (their times do not
    depend on gravity). Moves: each ``[[grasp.waypoints]]`` over
    ``[time - duration, time]``, a lift when its displacement's component
    against the hand's gravity exceeds half its length.

    Args:
        sc: A :class:`~multifinger.scenarios.Scenario`.
    """
    windows = [EventWindow("push", d.start, d.start + d.duration) for d in sc.disturbance]
    if sc.random_pushes is not None:
        drawn = sc.random_pushes.draw(np.zeros(3))
        windows += [EventWindow("push", d.start, d.start + d.duration) for d in drawn]
    grasp = getattr(sc, "grasp", None)
    waypoints = grasp.waypoints if grasp is not None else ()
    if waypoints and sc.object is not None:
        g = np.asarray(sc.plant().gravity_vector, dtype=float)
        up = -g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else np.zeros(3)
        start = np.asarray(sc.object.position, dtype=float)
        for w in waypoints:
            step = np.asarray(w.position, dtype=float) - start
            norm = float(np.linalg.norm(step))
            kind: Literal["lift", "move"] = (
                "lift" if norm > 0 and float(step @ up) > 0.5 * norm else "move"
            )
            windows.append(EventWindow(kind, w.time - w.duration, w.time))
            start = np.asarray(w.position, dtype=float)
    return tuple(sorted(windows, key=lambda w: (w.start, w.end, w.kind)))


def shade_windows(axes: Sequence[Any], windows: Sequence[EventWindow]) -> None:
    """Shade ``windows`` on every axis (``axvspan``), each kind named once in the legend."""
    for ax in axes:
        named: set[str] = set()
        for w in windows:
            color, alpha = WINDOW_STYLE[w.kind]
            ax.axvspan(
                w.start,
                w.end,
                color=color,
                alpha=alpha,
                lw=0,
                label=w.kind if w.kind not in named else "_" + w.kind,
            )
            named.add(w.kind)


def _save(fig: plt.Figure, path: str | Path) -> Path:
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
    rot = quaternions_to_rotations(o.quaternion)
    wanted = target.rotations(result.t) if target.rotates else target.rotation  # a pose goal
    rel = wanted @ np.transpose(rot, (0, 2, 1))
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
    result: SimulationResult,
    target: ObjectTrajectory,
    path: str | Path,
    windows: Sequence[EventWindow] = (),
) -> Path:
    """Object position and orientation error against time.

    Args:
        result: A run with a free object.
        target: The object's target motion (``Scenario.object_target()``).
        path: The PNG to write.
        windows: Push and lift windows to shade (:func:`scenario_windows`).
    """
    return _save(object_error_plot(result, target, windows), path)


def object_error_plot(
    result: SimulationResult, target: ObjectTrajectory, windows: Sequence[EventWindow] = ()
) -> plt.Figure:
    """The Figure of :func:`object_error_figure`."""
    position, angle = _errors(result, target)
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True, layout="constrained")
    shade_windows(axes, windows)
    axes[0].plot(result.t, position)
    axes[0].set_ylabel("position error [mm]")
    axes[1].plot(result.t, angle, color="tab:orange")
    axes[1].set_ylabel("orientation error [deg]")
    axes[1].set_xlabel("t [s]")
    fig.suptitle("object pose error")
    if windows:  # above the axes: the legend covers no data
        axes[0].legend(
            loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=3, fontsize=8, frameon=False
        )
    return fig


def contact_force_figure(
    result: SimulationResult,
    friction: float,
    path: str | Path,
    windows: Sequence[EventWindow] = (),
) -> Path:
    """Each fingertip's normal force, tangential force and the cone boundary mu f_n.

    Args:
        result: A run with a free object.
        friction: The plant's μ (the cone boundary drawn).
        path: The PNG to write.
        windows: Push and lift windows to shade (:func:`scenario_windows`).
    """
    return _save(contact_force_plot(result, friction, windows), path)


def contact_force_plot(
    result: SimulationResult, friction: float, windows: Sequence[EventWindow] = ()
) -> plt.Figure:
    """The Figure of :func:`contact_force_figure`."""
    fn, ft = _normal_tangential(result)
    n = fn.shape[1]
    fig, axes = plt.subplots(
        n, 1, figsize=(8, 1.9 * n + 1.0), sharex=True, squeeze=False, layout="constrained"
    )
    shade_windows(list(axes[:, 0]), windows)
    for i, name in enumerate(result.tip_frames):
        ax = axes[i, 0]
        ax.plot(result.t, fn[:, i], label="normal $f_n$")
        ax.plot(result.t, ft[:, i], label=r"tangential $|f_t|$")
        ax.plot(result.t, friction * np.maximum(fn[:, i], 0), "k--", lw=0.8, label=r"$\mu f_n$")
        ax.set_ylabel(f"{name} [N]")
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(f"contact forces against the friction cone (plant mu = {friction:g})")
    # above the axes: the legend covers no data
    axes[0, 0].legend(
        loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=5, fontsize=8, frameon=False
    )
    return fig


def allocation_comparison_figure(
    results: Mapping[str, SimulationResult],
    target: ObjectTrajectory,
    friction: float,
    path: str | Path,
    windows: Sequence[EventWindow] = (),
) -> Path:
    """Object error and the worst friction use of several allocation methods side by side.

    Args:
        results: Runs by method label.
        target: The object's target motion.
        friction: The plant's μ.
        path: The PNG to write.
        windows: Push and lift windows to shade (:func:`scenario_windows`).
    """
    return _save(allocation_comparison_plot(results, target, friction, windows), path)


def allocation_comparison_plot(
    results: Mapping[str, SimulationResult],
    target: ObjectTrajectory,
    friction: float,
    windows: Sequence[EventWindow] = (),
) -> plt.Figure:
    """The Figure of :func:`allocation_comparison_figure`."""
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, layout="constrained")
    shade_windows(axes, windows)
    for label, result in results.items():
        position, _ = _errors(result, target)
        fn, ft = _normal_tangential(result)
        use = np.where(fn > 1e-9, ft / np.maximum(friction * fn, 1e-12), 0.0).max(axis=1)
        axes[0].plot(result.t, position, label=label)
        axes[1].plot(result.t, use, label=label)
    axes[0].set_ylabel("object position error [mm]")
    axes[1].axhline(1.0, color="k", ls="--", lw=0.8)
    axes[1].set_ylabel(r"max $|f_t| / (\mu f_n)$ [-]")
    axes[1].set_xlabel("t [s]")
    fig.suptitle("force allocation: QP vs pseudo-inverse")
    axes[0].legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=6, fontsize=8, frameon=False)
    return fig


__all__ = [
    "WINDOW_STYLE",
    "EventWindow",
    "allocation_comparison_figure",
    "allocation_comparison_plot",
    "contact_force_figure",
    "contact_force_plot",
    "object_error_figure",
    "object_error_plot",
    "scenario_windows",
    "shade_windows",
]
