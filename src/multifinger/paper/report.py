"""The side-by-side table: our figures and the paper's."""

from __future__ import annotations

from typing import Any

#: (label, dotted key in results.json, dotted key in the paper's values, unit)
ROWS: tuple[tuple[str, str, str | None, str], ...] = (
    ("T1 sine: max |e| (whole run)", "test1.sine.max_abs_error_rad", None, "rad"),
    (
        "T1 sine: max |e| after transient",
        "test1.sine.max_abs_error_after_transient_rad",
        None,
        "rad",
    ),
    ("T1 step f1_mcp: rise time 10-90 %", "test1.step.rise_time_s", None, "s"),
    ("T1 step f1_mcp: settling time 2 %", "test1.step.settling_time_s", None, "s"),
    ("T1 step f1_mcp: overshoot", "test1.step.overshoot_pct", "test1.step.overshoot_pct", "%"),
    (
        "T1 step f1_mcp: steady-state error",
        "test1.step.steady_state_error_rad",
        "test1.step.steady_state_error_rad",
        "rad",
    ),
    (
        "T2 impedance: position error",
        "test2.with_impedance.position_error_pct",
        "test2.with_impedance.position_error_pct",
        "%",
    ),
    (
        "T2 impedance: velocity error",
        "test2.with_impedance.velocity_error_pct",
        "test2.with_impedance.velocity_error_pct",
        "%",
    ),
    (
        "T2 impedance: contact-force overshoot",
        "test2.with_impedance.contact_force_overshoot_pct",
        "test2.with_impedance.contact_force_overshoot_pct",
        "%",
    ),
    ("T2 impedance: contact speed", "test2.with_impedance.contact_speed_mm_s", None, "mm/s"),
    (
        "T2 no impedance: position error",
        "test2.without_impedance.position_error_pct",
        "test2.without_impedance.position_error_pct",
        "%",
    ),
    (
        "T2 no impedance: velocity error",
        "test2.without_impedance.velocity_error_pct",
        "test2.without_impedance.velocity_error_pct",
        "%",
    ),
    ("T2 no impedance: contact speed", "test2.without_impedance.contact_speed_mm_s", None, "mm/s"),
    ("T3: SNR", "test3.snr_db", "test3.snr_db", "dB"),
    (
        "T3: max fingertip deviation",
        "test3.max_tip_deviation_mm",
        "test3.max_tip_deviation_mm",
        "mm",
    ),
)


def lookup(data: dict[str, Any], dotted: str) -> Any:
    """``lookup(d, "a.b")`` is ``d["a"]["b"]``; None if any key is missing."""
    node: Any = data
    for key in dotted.split("."):
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node


def _fmt(x: Any) -> str:
    if x is None:
        return "—"
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def results_table(results: dict[str, Any], markdown: bool = False) -> str:
    """Format our results beside the paper's, as plain text or a Markdown table."""
    paper = results.get("paper", {})
    rows = [
        (label, _fmt(lookup(results, ours)), _fmt(lookup(paper, theirs) if theirs else None), unit)
        for label, ours, theirs, unit in ROWS
    ]
    if markdown:
        lines = ["| quantity | ours | paper | unit |", "|---|---:|---:|---|"]
        lines += [f"| {a.replace('|', chr(92) + '|')} | {b} | {c} | {d} |" for a, b, c, d in rows]
        return "\n".join(lines)
    w = max(len(r[0]) for r in rows)
    lines = [f"{'quantity':<{w}}  {'ours':>10}  {'paper':>8}  unit", "-" * (w + 30)]
    lines += [f"{a:<{w}}  {b:>10}  {c:>8}  {d}" for a, b, c, d in rows]
    return "\n".join(lines)
