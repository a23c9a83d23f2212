r"""What a campaign reports: success rates with Wilson intervals, worst cases, tables, figures.

A case *succeeds* when it ran (``status = "ok"``: its checks accepted it and
it did not diverge) and did not drop the object (``object.dropped``, see
:mod:`multifinger.metrics.object_hold`). The 95 % interval of a success rate
:math:`\hat p = s/n` is Wilson's score interval

.. math::

    \frac{\hat p + \frac{z^2}{2n} \pm z\sqrt{\frac{\hat p(1-\hat p)}{n} + \frac{z^2}{4n^2}}}
         {1 + \frac{z^2}{n}},\qquad z = \Phi^{-1}(0.975),

which stays inside [0, 1] and keeps its coverage at rates near 0 or 1,
where the normal approximation does not.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from multifinger.io_utils import OutputGroup
from multifinger.robustness.campaign import METRICS, CampaignResult

#: Φ⁻¹(0.975): the two-sided 95 % normal quantile.
Z95 = 1.959963984540054

#: Numbers in error messages (step, time, value), ignored when grouping them.
_NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?")

#: Worst cases listed in a summary.
WORST = 5

FORMAT = "multifinger-campaign/2"


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (see the module docstring).

    Args:
        successes: s, 0 <= s <= n.
        n: Trials; with 0 the interval is the whole [0, 1].
        z: Normal quantile (default: 95 % two-sided).

    Raises:
        ValueError: If s is not in [0, n].
    """
    if not 0 <= successes <= n:
        raise ValueError(f"successes = {successes} must be in [0, n = {n}]")
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    lo = 0.0 if successes == 0 else max(0.0, centre - half)  # exact at the ends, where
    hi = 1.0 if successes == n else min(1.0, centre + half)  # centre - half rounds off 0
    return lo, hi


def _median(values: list[float]) -> float | None:
    return float(np.median(values)) if values else None


def summarize(entries: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Success rate, interval, counts, error statistics and worst cases of some entries."""
    n = len(entries)
    ok = [e for e in entries if e["status"] == "ok"]
    successes = sum(1 for e in entries if e["success"])
    lo, hi = wilson_interval(successes, n)
    errors = [e["max_position_error_mm"] for e in ok]
    slips = [e["max_slip_mm"] for e in ok]
    margins = [e["min_friction_margin"] for e in ok if e["min_friction_margin"] is not None]
    worst = sorted(ok, key=lambda e: (-e["max_position_error_mm"], e["case"]))[:WORST]
    failed = [e for e in entries if e["status"] != "ok"]
    kinds = Counter(_NUMBER.sub("#", e["error"]) for e in failed)
    example = {}
    for e in failed:
        example.setdefault(_NUMBER.sub("#", e["error"]), e["error"])
    return {
        "cases": n,
        "successes": successes,
        "success_rate": successes / n if n else None,
        "success_ci95": [lo, hi],
        "held": sum(1 for e in ok if not e["dropped"]),
        "dropped": sum(1 for e in ok if e["dropped"]),
        "error": sum(1 for e in entries if e["status"] == "error"),
        "diverged": sum(1 for e in entries if e["status"] == "diverged"),
        "stopped_early": sum(1 for e in ok if e.get("stopped_early") is not None),
        "median_max_position_error_mm": _median(errors),
        "median_max_position_error_mm_held": _median(
            [e["max_position_error_mm"] for e in ok if not e["dropped"]]
        ),
        "max_position_error_mm": max(errors) if errors else None,
        "median_max_slip_mm": _median(slips),
        "min_friction_margin": min(margins) if margins else None,
        "allocation_failures": sum(e["allocation_failures"] for e in ok),
        "worst": [
            {
                k: e[k]
                for k in ("case", "trial", "setting", "params", "dropped", "max_position_error_mm")
                if k in e
            }
            for e in worst
        ],
        "errors": [  # the most frequent kinds of message (numbers aside), one example each
            {"kind": k, "cases": c, "example": example[k]}
            for k, c in sorted(kinds.items(), key=lambda kc: (-kc[1], kc[0]))[:WORST]
        ],
    }


def comparison_rows(result: CampaignResult) -> list[dict[str, Any]]:
    """One summary row per ``--compare`` setting (empty without ``--compare``)."""
    campaign = result.campaign
    if not campaign.compare:
        return []
    rows = []
    for value in campaign.settings:
        s = summarize([e for e in result.entries if e["setting"] == value])
        rows.append({"setting": value, **{k: v for k, v in s.items() if k not in ("worst",)}})
    return rows


def campaign_document(result: CampaignResult) -> dict[str, Any]:
    """The content of ``campaign.json``.

    Everything but ``execution`` and the entries' ``wall_s`` and ``cpu_s``
    depends only on the campaign (scenario, options, seed), not on how or
    where it ran.
    """
    campaign = result.campaign
    doc: dict[str, Any] = {
        "format": FORMAT,
        "config": campaign.config(),
        "summary": summarize(result.entries),
    }
    if campaign.compare:
        doc["compare"] = {"keys": list(campaign.compare_keys), "table": comparison_rows(result)}
    doc["trials"] = result.entries
    n = len(result.entries)
    run_s = sum(e["wall_s"] for e in result.entries)
    cpu_s = sum(e["cpu_s"] for e in result.entries)
    doc["execution"] = {
        "runner": result.runner,
        "wall_s": result.wall_s,
        "resumed_cases": result.resumed,
        "trial_wall_s_total": run_s,
        "trial_wall_s_mean": run_s / n if n else None,
        "trial_cpu_s_total": cpu_s,
        "trial_cpu_s_mean": cpu_s / n if n else None,
    }
    return doc


def _cell(x: Any) -> Any:
    if x is None:
        return ""
    if isinstance(x, bool):
        return int(x)
    return x


def campaign_csv(result: CampaignResult) -> str:
    """One row per case: indices, setting, varied values, seeds, status, metrics, error."""
    campaign = result.campaign
    params = [v.key for v in campaign.variations]
    seeds = list(campaign.seeds)
    head = ["case", "trial", *campaign.compare_keys]
    head += params + seeds + ["status", "success", *METRICS, "stopped_early", "simulated_s"]
    head += ["error", "wall_s", "cpu_s"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(head)
    for e in result.entries:
        row = [e["case"], e["trial"]]
        row += [_cell(x) for x in setting_values(campaign, e.get("setting"))]
        row += [e["params"][k] for k in params] + [e["seeds"][k] for k in seeds]
        row += [e["status"], int(e["success"]), *(_cell(e[m]) for m in METRICS)]
        row += [_cell(e.get("stopped_early")), _cell(e.get("simulated_s"))]
        row += [e["error"] or "", f"{e['wall_s']:.4f}", f"{e['cpu_s']:.4f}"]
        w.writerow(row)
    return buf.getvalue()


def _fmt(x: Any, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def setting_values(campaign: Any, setting: Any) -> list[Any]:
    """The label of each compared key in a setting, in ``--compare`` order."""
    keys = campaign.compare_keys
    if not keys:
        return []
    if len(keys) == 1:
        return [setting]
    return [setting[k] for k in keys]


def setting_text(setting: Any) -> str:
    """A setting as one line: ``qp``, or ``impedance = off, grasp.allocation = qp``."""
    if isinstance(setting, dict):
        return ", ".join(f"{k} = {v}" for k, v in setting.items())
    return str(setting)


def format_table(rows: Sequence[dict[str, Any]], key: str | Sequence[str]) -> str:
    """The ``--compare`` rows as a Markdown table, one column per compared key."""
    keys = [key] if isinstance(key, str) else list(key)
    head = (
        "| " + " | ".join(keys) + " | cases | success | 95 % CI | dropped | error | diverged "
        "| median max error [mm]: ran / held | median max slip [mm] | min friction margin |"
    )
    lines = [head, "|" + "---|" * (9 + len(keys))]
    for r in rows:
        lo, hi = r["success_ci95"]
        s = r["setting"]
        cells = [str(s[k]) for k in keys] if isinstance(s, dict) else [str(s)]
        lines.append(
            f"| {' | '.join(cells)} | {r['cases']} | {_fmt(r['success_rate'], '.1%')} "
            f"| {lo:.1%} – {hi:.1%} | {r['dropped']} | {r['error']} | {r['diverged']} "
            f"| {_fmt(r['median_max_position_error_mm'], '.3g')} / "
            f"{_fmt(r['median_max_position_error_mm_held'], '.3g')} "
            f"| {_fmt(r['median_max_slip_mm'], '.3g')} "
            f"| {_fmt(r['min_friction_margin'], '.3f')} |"
        )
    return "\n".join(lines)


def figure_names(campaign: Any) -> list[str]:
    """File names of the figures :func:`write_figures` makes for a campaign."""
    names = [f"success_vs_{v.key.replace('.', '_')}.png" for v in campaign.variations]
    if len(campaign.variations) == 2:
        names.append("success_heatmap.png")
    return names


def _bins(campaign: Any, k: int, per_axis: int) -> np.ndarray:
    """Bin edges of variation ``k``: around the grid points, or ``per_axis`` equal bins."""
    var = campaign.variations[k]
    if campaign.grid:
        points = np.linspace(var.low, var.high, campaign.trials)
        if campaign.trials == 1:
            return np.array([var.low - 0.5, var.low + 0.5])
        mids = (points[1:] + points[:-1]) / 2
        step = points[1] - points[0]
        return np.concatenate([[points[0] - step / 2], mids, [points[-1] + step / 2]])
    return np.linspace(var.low, var.high, per_axis + 1)


def _rates(values: np.ndarray, success: np.ndarray, edges: np.ndarray):
    idx = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, len(edges) - 2)
    n = np.bincount(idx, minlength=len(edges) - 1)
    s = np.bincount(idx, weights=success.astype(float), minlength=len(edges) - 1)
    return idx, n, s


def write_figures(result: CampaignResult, paths: dict[str, Path]) -> list[Path]:
    """Success against each varied value (binned, Wilson 95 % bars), and a heat map for two.

    Args:
        result: The campaign.
        paths: File name (from :func:`figure_names`) -> where to write it.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    campaign = result.campaign
    entries = result.entries
    written: list[Path] = []
    n = campaign.n_trials
    per_axis = int(np.clip(round(math.sqrt(n / 4)), 2, 10))
    single = len(campaign.compare) == 1
    labels = [
        f"{campaign.compare_keys[0]} = {s}" if single else setting_text(s)
        for s in campaign.settings
    ]
    key = bool(campaign.compare)
    groups = [
        [e for e in entries if not campaign.compare or e["setting"] == s] for s in campaign.settings
    ]
    for k, var in enumerate(campaign.variations):
        edges = _bins(campaign, k, per_axis)
        centres = (edges[1:] + edges[:-1]) / 2
        fig, ax = plt.subplots(figsize=(6.0, 3.6))
        for label, group in zip(labels, groups):
            x = np.array([e["params"][var.key] for e in group], dtype=float)
            ok = np.array([e["success"] for e in group], dtype=bool)
            _, counts, succ = _rates(x, ok, edges)
            has = counts > 0
            rate = np.divide(succ, counts, out=np.zeros_like(succ), where=has)
            ci = np.array([wilson_interval(int(s), int(c)) for s, c in zip(succ, counts)]).reshape(
                -1, 2
            )
            err = np.abs(ci.T - rate)
            ax.errorbar(
                centres[has],
                rate[has],
                yerr=err[:, has],
                marker="o",
                capsize=3,
                label=label if key else None,
            )
        ax.set_xlabel(var.key)
        ax.set_ylabel("success rate")
        ax.set_ylim(-0.03, 1.03)
        ax.set_title(f"{campaign.scenario.name}: {n} trials, 95 % Wilson intervals", fontsize=9)
        ax.grid(alpha=0.3)
        if key:
            ax.legend(fontsize=8)
        written.append(_save(fig, paths[figure_names(campaign)[k]]))
    if len(campaign.variations) == 2:
        heat_axis = int(np.clip(round(math.sqrt(n / 5)), 2, 8))
        ex, ey = (_bins(campaign, k, heat_axis) for k in (0, 1))
        vx, vy = campaign.variations
        fig, axes = plt.subplots(
            1, len(groups), figsize=(4.2 * len(groups) + 1.0, 3.8), squeeze=False, sharey=True
        )
        image = None
        for ax, label, group in zip(axes[0], labels, groups):
            x = np.array([e["params"][vx.key] for e in group], dtype=float)
            y = np.array([e["params"][vy.key] for e in group], dtype=float)
            ok = np.array([e["success"] for e in group], dtype=float)
            counts, _, _ = np.histogram2d(x, y, bins=(ex, ey))
            succ, _, _ = np.histogram2d(x, y, bins=(ex, ey), weights=ok)
            rate = np.where(counts > 0, succ / np.maximum(counts, 1), np.nan)
            image = ax.pcolormesh(ex, ey, rate.T, vmin=0.0, vmax=1.0, cmap="RdYlGn")
            for i in range(len(ex) - 1):
                for j in range(len(ey) - 1):
                    if counts[i, j]:
                        ax.text(
                            (ex[i] + ex[i + 1]) / 2,
                            (ey[j] + ey[j + 1]) / 2,
                            f"{rate[i, j]:.0%}\n({int(counts[i, j])})",
                            ha="center",
                            va="center",
                            fontsize=7,
                        )
            ax.set_xlabel(vx.key)
            if key:
                ax.set_title(label, fontsize=9)
        axes[0][0].set_ylabel(vy.key)
        fig.suptitle(f"{campaign.scenario.name}: success rate (runs per cell)", fontsize=9)
        fig.colorbar(image, ax=list(axes[0]), label="success rate")
        written.append(_save(fig, paths["success_heatmap.png"]))
    return written


def output_names(campaign: Any) -> list[str]:
    """Every file a campaign writes into ``--out``."""
    return ["campaign.json", "campaign.csv", *figure_names(campaign)]


def write_outputs(result: CampaignResult, out: str | Path) -> list[Path]:
    """Write ``campaign.json``, ``campaign.csv`` and the figures into ``out``: all, or none.

    Raises:
        OutputPathError: If a file cannot be written (nothing is left behind).
    """
    out = Path(out)
    names = output_names(result.campaign)
    with OutputGroup("--out", create_dirs=True) as group:
        group.write_text(out / names[0], json.dumps(campaign_document(result), indent=1) + "\n")
        group.write_text(out / names[1], campaign_csv(result))
        write_figures(result, {name: group.path(out / name) for name in names[2:]})
    return [out / name for name in names]


def _save(fig: Any, path: Path) -> Path:
    import matplotlib.pyplot as plt

    try:
        fig.savefig(path, dpi=110, format="png", bbox_inches="tight")
    finally:
        plt.close(fig)
    return Path(path)


__all__ = [
    "FORMAT",
    "Z95",
    "campaign_csv",
    "campaign_document",
    "comparison_rows",
    "figure_names",
    "format_table",
    "output_names",
    "setting_text",
    "setting_values",
    "summarize",
    "wilson_interval",
    "write_figures",
    "write_outputs",
]
