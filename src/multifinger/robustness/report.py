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
from multifinger.robustness.paths import axis_label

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


#: Fewest runs a bin (1-D) or a cell (heat map) of the figures holds.
MIN_BIN_RUNS = 10
#: Most bins of a 1-D figure, and most per axis of the heat map.
MAX_BINS = 10
MAX_HEAT_BINS = 8


def quantile_bins(values: Sequence[float] | np.ndarray, k: int) -> list[tuple[int, int]]:
    """Split the sorted distinct values into at most ``k`` runs of about equal counts.

    Returns index ranges ``(first, last)`` into ``np.unique(values)``; equal
    values never fall into two bins, so a grid point stays whole.
    """
    uniq, counts = np.unique(np.asarray(values, dtype=float), return_counts=True)
    if uniq.size == 0:
        return []
    cum = np.cumsum(counts)
    n = int(cum[-1])
    bins, start = [], 0
    for b in range(1, max(1, k)):
        j = int(np.searchsorted(cum, n * b / k - 1e-9))  # first value reaching the quantile
        if start <= j < uniq.size - 1:
            bins.append((start, j))
            start = j + 1
    bins.append((start, uniq.size - 1))
    return bins


def _edges(values: np.ndarray, bins: list[tuple[int, int]], low: float, high: float) -> np.ndarray:
    """Bin edges: halfway between neighbouring bins' values, the range at the ends."""
    uniq = np.unique(values)
    inner = [(uniq[b] + uniq[b + 1]) / 2 for _, b in bins[:-1]]
    return np.array([min(low, uniq[0]), *inner, max(high, uniq[-1])], dtype=float)


def count_bins(
    values: Sequence[float] | np.ndarray,
    low: float,
    high: float,
    *,
    min_count: int = MIN_BIN_RUNS,
    max_bins: int = MAX_BINS,
) -> np.ndarray:
    """Bin edges sized by counts: quantile bins, each holding >= ``min_count`` values.

    ``min(max_bins, n // min_count)`` bins at the quantiles of the values
    (ties kept together); a bin left with fewer than ``min_count`` values
    (ties, a grid) is merged into its smaller neighbour. Fewer than
    ``min_count`` values give one bin.

    Args:
        values: The varied values of the trials.
        low: Lower end of the varied range (the first edge, unless a value is below).
        high: Upper end (the last edge, unless a value is above).
        min_count: Fewest values per bin, >= 1.
        max_bins: Most bins, >= 1.

    Returns:
        The edges, ascending, one more than the bins.
    """
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return np.array([low, high], dtype=float)
    bins = quantile_bins(v, min(max_bins, max(1, v.size // min_count)))
    _, counts = np.unique(v, return_counts=True)
    cum = np.concatenate([[0], np.cumsum(counts)])
    sizes = [int(cum[b + 1] - cum[a]) for a, b in bins]
    while len(bins) > 1 and min(sizes) < min_count:
        i = int(np.argmin(sizes))
        if i == 0:
            j = 1
        elif i == len(bins) - 1:
            j = i - 1
        else:
            j = i - 1 if sizes[i - 1] <= sizes[i + 1] else i + 1
        a, b = sorted((i, j))
        bins[a : b + 1] = [(bins[a][0], bins[b][1])]
        sizes[a : b + 1] = [sizes[a] + sizes[b]]
    return _edges(v, bins, low, high)


def count_grid(
    x: np.ndarray,
    y: np.ndarray,
    x_range: tuple[float, float],
    y_range: tuple[float, float],
    *,
    min_count: int = MIN_BIN_RUNS,
    max_bins: int = MAX_HEAT_BINS,
) -> tuple[np.ndarray, np.ndarray]:
    """Heat-map edges: the most cells with >= ``min_count`` runs in every one.

    Tries quantile bins of ``kx`` by ``ky`` (each up to ``max_bins``) whose
    emptiest cell still holds ``min_count`` runs, and keeps the one with the
    most bins on its coarser axis, then the most cells (a 3 x 3 split before a
    2 x 5: both keys resolved); one cell if none qualifies.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    best: tuple[int, int, np.ndarray, np.ndarray] | None = None
    for kx in range(1, max_bins + 1):
        ex = _edges(x, quantile_bins(x, kx), *x_range) if x.size else np.array(x_range)
        for ky in range(1, max_bins + 1):
            ey = _edges(y, quantile_bins(y, ky), *y_range) if y.size else np.array(y_range)
            counts, _, _ = np.histogram2d(x, y, bins=(ex, ey))
            if counts.min() < min_count:
                continue
            nx, ny = len(ex) - 1, len(ey) - 1
            score = (min(nx, ny), counts.size)
            if best is None or score > best[:2]:
                best = (*score, ex, ey)
    if best is None:
        return np.array(x_range, dtype=float), np.array(y_range, dtype=float)
    return best[2], best[3]


def _bin_index(values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    return np.clip(np.searchsorted(edges, values, side="right") - 1, 0, len(edges) - 2)


def _rates(values: np.ndarray, success: np.ndarray, edges: np.ndarray):
    idx = _bin_index(values, edges)
    n = np.bincount(idx, minlength=len(edges) - 1)
    s = np.bincount(idx, weights=success.astype(float), minlength=len(edges) - 1)
    return idx, n, s


def variation_label(campaign: Any, k: int) -> str:
    """The axis label of varied key ``k``, with its unit (e.g. ``object.mass [kg]``)."""
    return axis_label(campaign.scenario, campaign.variations[k].key)


def binned_success(
    values: np.ndarray, success: np.ndarray, edges: np.ndarray
) -> dict[str, np.ndarray]:
    """Per bin: ``count``, ``successes``, ``rate``, Wilson ``low``/``high`` and the median value.

    Bins without runs have rate NaN and the whole [0, 1] interval.
    """
    idx, counts, succ = _rates(values, success, edges)
    has = counts > 0
    rate = np.where(has, succ / np.maximum(counts, 1), np.nan)
    ci = np.array([wilson_interval(int(s), int(c)) for s, c in zip(succ, counts)]).reshape(-1, 2)
    median = np.array(
        [np.median(values[idx == b]) if counts[b] else np.nan for b in range(len(counts))]
    )
    return {
        "count": counts,
        "successes": succ.astype(int),
        "rate": rate,
        "low": ci[:, 0],
        "high": ci[:, 1],
        "median": median,
    }


def write_figures(result: CampaignResult, paths: dict[str, Path]) -> list[Path]:
    """Success against each varied value (binned by counts, Wilson 95 % bars), a heat map for two.

    Bins and cells hold :data:`MIN_BIN_RUNS` runs or more (:func:`count_bins`,
    :func:`count_grid`); every axis has its unit (:func:`variation_label`;
    success rates in %).

    Args:
        result: The campaign.
        paths: File name (from :func:`figure_names`) -> where to write it.
    """
    written: list[Path] = []
    for name, fig in make_figures(result).items():
        written.append(_save(fig, paths[name]))
    return written


def make_figures(result: CampaignResult) -> dict[str, Any]:
    """The figures of :func:`write_figures` as matplotlib Figures, by file name."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    campaign = result.campaign
    entries = result.entries
    figs: dict[str, Any] = {}
    n = campaign.n_trials
    single = len(campaign.compare) == 1
    labels = [
        f"{campaign.compare_keys[0]} = {s}" if single else setting_text(s)
        for s in campaign.settings
    ]
    key = bool(campaign.compare)
    groups = [
        [e for e in entries if not campaign.compare or e["setting"] == s] for s in campaign.settings
    ]
    names = figure_names(campaign)
    markers = "osD^vP*X"
    for k, var in enumerate(campaign.variations):
        trial_x = np.array([e["params"][var.key] for e in groups[0]], dtype=float)
        edges = count_bins(trial_x, var.low, var.high)
        fig, ax = plt.subplots(figsize=(6.0, 3.8), layout="constrained")
        m = len(groups)
        for i, (label, group) in enumerate(zip(labels, groups)):
            x = np.array([e["params"][var.key] for e in group], dtype=float)
            ok = np.array([e["success"] for e in group], dtype=bool)
            b = binned_success(x, ok, edges)
            has = b["count"] > 0
            width = np.diff(edges)
            # the point at the bin's median value (nudged apart per setting), the bar its extent
            centre = b["median"] + (i - (m - 1) / 2) * 0.06 * width
            rate = b["rate"] * 100
            ax.errorbar(
                centre[has],
                rate[has],
                yerr=np.abs(np.vstack([b["low"], b["high"]]) * 100 - rate)[:, has],
                xerr=np.vstack([centre - edges[:-1], edges[1:] - centre])[:, has],
                marker=markers[i % len(markers)],
                ls="none",
                capsize=3,
                elinewidth=1.0,
                label=label if key else None,
            )
        counts = np.histogram(trial_x, bins=edges)[0]
        sizes = (
            f"{counts.min()}" if counts.min() == counts.max() else f"{counts.min()}–{counts.max()}"
        )
        ax.set_xlabel(variation_label(campaign, k))
        ax.set_ylabel("success rate [%]")
        ax.set_ylim(-3, 103)
        ax.set_title(
            f"{campaign.scenario.name}: {n} trials in {len(counts)} bins of {sizes} runs "
            "(by count), 95 % Wilson intervals",
            fontsize=9,
        )
        ax.grid(alpha=0.3)
        if key:
            ax.legend(fontsize=8)
        figs[names[k]] = fig
    if len(campaign.variations) == 2:
        vx, vy = campaign.variations
        tx = np.array([e["params"][vx.key] for e in groups[0]], dtype=float)
        ty = np.array([e["params"][vy.key] for e in groups[0]], dtype=float)
        ex, ey = count_grid(tx, ty, (vx.low, vx.high), (vy.low, vy.high))
        fig, axes = plt.subplots(
            1,
            len(groups),
            figsize=(4.2 * len(groups) + 1.0, 3.8),
            squeeze=False,
            sharey=True,
            layout="constrained",
        )
        image = None
        for ax, label, group in zip(axes[0], labels, groups):
            x = np.array([e["params"][vx.key] for e in group], dtype=float)
            y = np.array([e["params"][vy.key] for e in group], dtype=float)
            ok = np.array([e["success"] for e in group], dtype=float)
            counts, _, _ = np.histogram2d(x, y, bins=(ex, ey))
            succ, _, _ = np.histogram2d(x, y, bins=(ex, ey), weights=ok)
            rate = np.where(counts > 0, 100 * succ / np.maximum(counts, 1), np.nan)
            image = ax.pcolormesh(ex, ey, rate.T, vmin=0.0, vmax=100.0, cmap="RdYlGn")
            for i in range(len(ex) - 1):
                for j in range(len(ey) - 1):
                    if counts[i, j]:
                        ax.text(
                            (ex[i] + ex[i + 1]) / 2,
                            (ey[j] + ey[j + 1]) / 2,
                            f"{rate[i, j]:.0f} %\n({int(counts[i, j])})",
                            ha="center",
                            va="center",
                            fontsize=7,
                        )
            ax.set_xlabel(variation_label(campaign, 0))
            if key:
                ax.set_title(label, fontsize=9)
        axes[0][0].set_ylabel(variation_label(campaign, 1))
        fig.suptitle(
            f"{campaign.scenario.name}: success rate (runs per cell; cells by count, "
            f">= {MIN_BIN_RUNS} runs each)",
            fontsize=9,
        )
        assert image is not None
        fig.colorbar(image, ax=list(axes[0]), label="success rate [%]")
        figs["success_heatmap.png"] = fig
    return figs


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
    "MAX_BINS",
    "MAX_HEAT_BINS",
    "MIN_BIN_RUNS",
    "Z95",
    "binned_success",
    "campaign_csv",
    "campaign_document",
    "comparison_rows",
    "count_bins",
    "count_grid",
    "figure_names",
    "format_table",
    "make_figures",
    "output_names",
    "quantile_bins",
    "setting_text",
    "setting_values",
    "summarize",
    "variation_label",
    "wilson_interval",
    "write_figures",
    "write_outputs",
]
