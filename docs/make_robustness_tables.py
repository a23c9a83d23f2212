"""Regenerate the fault table of docs/robustness.md: impedance on/off x QP/pinv under each fault.

Run from the repository (about 15-20 minutes on 2 idle cores):

    python docs/make_robustness_tables.py [--workers 2] [--checkpoint results/robustness-table]

For ``tripod-hold`` (2 s) and ``trifinger-lift`` (shortened to 4 s: the
approach, the 5 cm lift from 2 to 3 s, one second of holding), every fault
of :data:`FAULTS` is one campaign (:func:`multifinger.robustness.prepare`):
the same seeded trials (the plant's friction and the object's mass drawn per
trial, plus the fault's own random parts) run under the four settings
impedance off/on x allocation qp/pinv (two ``--compare`` keys). The script
writes

* ``docs/data/robustness_faults.json``: every cell's counts, success rate,
  Wilson 95 % interval and object errors, and how the table was computed;
* ``docs/figures/robustness_faults_<scenario>.png``: success rate per fault
  and setting, with the intervals as whiskers;
* the table between the ``fault-table`` markers of ``docs/robustness.md``;
* each campaign's full ``campaign.json`` under ``--out`` (git-ignored
  ``results/`` by default).

``--check`` rebuilds the Markdown table from the committed JSON and exits 1
if ``docs/robustness.md`` holds another one (no simulation; a test runs it).
``--checkpoint DIR`` keeps one checkpoint per campaign, so an interrupted
run continues where it stopped.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from multifinger.control import NO_IMPEDANCE, ImpedanceGains
from multifinger.objects.disturbance import RandomPushes
from multifinger.robustness import Comparison, campaign_document, prepare, run_campaign
from multifinger.scenarios import Scenario, scenario
from multifinger.simulation import SensorFaults

DOCS = Path(__file__).resolve().parent
BEGIN, END = "<!-- fault-table:begin -->", "<!-- fault-table:end -->"

#: "Impedance on" in a grasp: the hand controller's impedance loop (eqs 54-56)
#: under the object-level stage. Per fingertip it adds
#: K'_P (X_D - X - K_F1 F) + K'_V (Xdot_D - Xdot - K_F2 F): a 100 N/m task-space
#: spring to the fingertip reference, 1 N s/m of damping, and a yield of 5 mm per
#: newton of *measured* contact force (K'_P K_F1 = 0.5: half the measured force
#: is fed back against the allocated one). The paper's GA gains (1.8089, 1, 1, 1)
#: feed back 2.8 times the measured force and drop the object in every run.
IMPEDANCE_ON = ImpedanceGains(kf1=0.005, kf2=0.0, kp=100.0, kv=1.0)

SETTINGS = (
    Comparison("impedance", (NO_IMPEDANCE, IMPEDANCE_ON), ("off", "on")),
    Comparison("grasp.allocation", ("qp", "pinv")),
)


@dataclass(frozen=True)
class Setup:
    """One scenario of the table.

    Attributes:
        name: Built-in scenario.
        duration: Simulated time per run [s].
        trials: Trials per fault (each runs under the four settings).
        friction: Range of the plant's friction coefficient drawn per trial.
        mass: Range of the object's mass drawn per trial [kg].
        nominal_mass: The scenario's own object mass [kg].
        push_window: When the random pushes may act [s].
    """

    name: str
    duration: float
    trials: int
    friction: tuple[float, float]
    mass: tuple[float, float]
    nominal_mass: float
    push_window: tuple[float, float]

    def nuisance(self, friction: tuple[float, float] | None = None) -> list[str]:
        """The per-trial draws every fault shares (the plant's mu, the object's mass)."""
        lo, hi = friction or self.friction
        return [f"contact.friction={lo}:{hi}", f"object.mass={self.mass[0]}:{self.mass[1]}"]


SETUPS = {
    "tripod-hold": Setup("tripod-hold", 2.0, 30, (0.7, 0.9), (0.0425, 0.0575), 0.05, (0.2, 1.9)),
    "trifinger-lift": Setup(
        "trifinger-lift", 4.0, 20, (0.7, 0.9), (0.08, 0.108), 0.094, (3.0, 3.9)
    ),
}


def _sensors(**faults: Any) -> Callable[[Scenario, Setup], Scenario]:
    return lambda sc, _: dataclasses.replace(sc, sensors=SensorFaults(**faults))


def _belief(factor: float) -> Callable[[Scenario, Setup], Scenario]:
    def apply(sc: Scenario, setup: Setup) -> Scenario:
        grasp = dataclasses.replace(sc.grasp, object_mass=factor * setup.nominal_mass)
        return dataclasses.replace(sc, grasp=grasp)

    return apply


def _pushes(low: float, high: float) -> Callable[[Scenario, Setup], Scenario]:
    def apply(sc: Scenario, setup: Setup) -> Scenario:
        start, end = setup.push_window
        pushes = RandomPushes(
            count=2,
            magnitude_low=low,
            magnitude_high=high,
            duration=0.1,
            start=start,
            end=end,
            direction="horizontal",
        )
        return dataclasses.replace(sc, random_pushes=pushes)

    return apply


def _links(sc: Scenario, _: Setup) -> Scenario:
    zeros = (0.0,) * sc.plant().nq
    return dataclasses.replace(
        sc, mismatch=dataclasses.replace(sc.mismatch, link_mass_fractions=zeros)
    )


@dataclass(frozen=True)
class Fault:
    """One row of the table.

    Attributes:
        key: Short name (``--faults``).
        label: Row label.
        description: What it changes, for the doc.
        apply: Adds the fault's sections to the base scenario.
        vary: The per-trial draws (default: the shared nuisance ones).
    """

    key: str
    label: str
    description: str
    apply: Callable[[Scenario, Setup], Scenario] = lambda sc, _: sc
    vary: Callable[[Setup, Scenario], list[str]] = field(default=lambda setup, sc: setup.nuisance())


def _bias_vary(b: float) -> Callable[[Setup, Scenario], list[str]]:
    return lambda setup, sc: (
        setup.nuisance() + [f"sensors.force_bias[{i}]={-b}:{b}" for i in range(3)]
    )


def _links_vary(setup: Setup, sc: Scenario) -> list[str]:
    n = len(sc.mismatch.link_mass_fractions or ())
    return setup.nuisance() + [f"mismatch.link_mass_fractions[{i}]=-0.3:0.3" for i in range(n)]


FAULTS = (
    Fault("nominal", "nominal", "no fault: only the per-trial friction and mass draws"),
    Fault(
        "bias-0.1",
        "force bias 0.1 N",
        "force-sensor bias, each component uniform in [-0.1, 0.1] N (one vector per trial, the "
        "same on every fingertip)",
        _sensors(),
        _bias_vary(0.1),
    ),
    Fault(
        "bias-0.5",
        "force bias 0.5 N",
        "as above, components in [-0.5, 0.5] N",
        _sensors(),
        _bias_vary(0.5),
    ),
    Fault("delay-5", "force delay 5 ms", "force readings 5 periods late", _sensors(force_delay=5)),
    Fault(
        "delay-20", "force delay 20 ms", "force readings 20 periods late", _sensors(force_delay=20)
    ),
    Fault(
        "dropout-0.5",
        "force dropout 50 %",
        "each reading lost with probability 0.5 (the last one held), seeded per trial",
        _sensors(force_dropout=0.5),
    ),
    Fault(
        "dropout-0.9",
        "force dropout 90 %",
        "each reading lost with probability 0.9",
        _sensors(force_dropout=0.9),
    ),
    Fault(
        "quant-0.1",
        "force quantisation 0.1 N",
        "readings rounded to 0.1 N",
        _sensors(force_quantization=0.1),
    ),
    Fault(
        "quant-0.5",
        "force quantisation 0.5 N",
        "readings rounded to 0.5 N",
        _sensors(force_quantization=0.5),
    ),
    Fault(
        "encoder",
        "encoder noise",
        "white noise of 1e-3 rad on the measured joint angles and 0.1 rad/s on the joint "
        "velocities, seeded per trial",
        _sensors(encoder_position_std=1e-3, encoder_velocity_std=0.1),
    ),
    Fault(
        "mass-0.5x",
        "object mass belief 0.5x",
        "the controller believes half the nominal mass (grasp.object_mass)",
        _belief(0.5),
    ),
    Fault(
        "mass-2x",
        "object mass belief 2x",
        "the controller believes twice the nominal mass",
        _belief(2.0),
    ),
    Fault(
        "friction-low",
        "friction below belief",
        "the plant's mu uniform in [0.45, 0.6] instead of [0.7, 0.9]; the controller keeps "
        "believing 0.6",
        vary=lambda setup, sc: setup.nuisance((0.45, 0.6)),
    ),
    Fault(
        "links",
        "link masses off",
        "each link's mass in the controller's model off by a fraction uniform in [-0.3, 0.3] "
        "(mismatch.link_mass_fractions, one draw per link and trial)",
        _links,
        _links_vary,
    ),
    Fault(
        "pushes-0.5",
        "random pushes 0.2-0.5 N",
        "two unknown horizontal pushes of 0.1 s, 0.2-0.5 N, at random times in the push window",
        _pushes(0.2, 0.5),
    ),
    Fault(
        "pushes-1.0",
        "random pushes 0.5-1.0 N",
        "as above, 0.5-1.0 N",
        _pushes(0.5, 1.0),
    ),
)
FAULT_KEYS = tuple(f.key for f in FAULTS)


def campaign_of(setup: Setup, fault: Fault, trials: int, duration: float, seed: int):
    """The prepared campaign of one (scenario, fault) cell group."""
    base = fault.apply(scenario(setup.name, {"duration": duration}), setup)
    return prepare(base, trials, fault.vary(setup, base), seed=seed, compare=list(SETTINGS))


#: What a cell takes from its setting's row of ``campaign.json``'s comparison table.
_CELL_KEYS = (
    "cases",
    "successes",
    "success_rate",
    "success_ci95",
    "dropped",
    "error",
    "diverged",
    "stopped_early",
)


def cell(row: dict[str, Any], entries: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """One cell: its setting's comparison row (``summarize``) and the held runs' largest error."""
    held = [e["max_position_error_mm"] for e in entries if e["success"]]
    return {
        **{k: row[k] for k in _CELL_KEYS},
        "held_error_mm_median": row["median_max_position_error_mm_held"],
        "held_error_mm_max": float(max(held)) if held else None,
        "allocation_failures": row["allocation_failures"],
    }


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Run every campaign; the JSON document of the table."""
    out = Path(args.out)
    data: dict[str, Any] = {
        "format": "multifinger-fault-table/1",
        "generated_by": "python docs/make_robustness_tables.py",
        "impedance_on": dataclasses.asdict(IMPEDANCE_ON),
        "seed": args.seed,
        "scenarios": {},
    }
    for name in args.scenarios:
        setup = SETUPS[name]
        trials = args.trials or setup.trials
        duration = args.duration or setup.duration
        block: dict[str, Any] = {
            "duration_s": duration,
            "trials": trials,
            "friction": list(setup.friction),
            "mass_kg": list(setup.mass),
            "push_window_s": list(setup.push_window),
            "faults": {},
        }
        for fault in (f for f in FAULTS if f.key in args.faults):
            c = campaign_of(setup, fault, trials, duration, args.seed)
            ckpt = Path(args.checkpoint) / name / fault.key if args.checkpoint else None
            resume = ckpt is not None and (ckpt / "campaign-checkpoint.json").exists()
            t0 = time.perf_counter()
            result = run_campaign(
                c, workers=args.workers, checkpoint=ckpt, resume=resume, progress=args.progress
            )
            doc = campaign_document(result)
            (out / name).mkdir(parents=True, exist_ok=True)
            (out / name / f"{fault.key}.json").write_text(json.dumps(doc, indent=1) + "\n")
            cells = {}
            for row in doc["compare"]["table"]:  # one per setting, already summarized
                setting = row["setting"]
                mine = [e for e in result.entries if e["setting"] == setting]
                cells[f"{setting['impedance']}/{setting['grasp.allocation']}"] = cell(row, mine)
            block["faults"][fault.key] = {
                "label": fault.label,
                "description": fault.description,
                "vary": doc["config"]["vary"],
                "cells": cells,
                "cpu_s": doc["execution"]["trial_cpu_s_total"],
            }
            print(
                f"{name} {fault.key}: "
                + ", ".join(f"{k} {v['successes']}/{v['cases']}" for k, v in cells.items())
                + f" ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
        data["scenarios"][name] = block
    return data


COLUMNS = ("off/qp", "off/pinv", "on/qp", "on/pinv")


def _pct(x: float) -> str:
    return f"{100 * x:.0f}"


def markdown(data: dict[str, Any]) -> str:
    """The table section of docs/robustness.md from the JSON document."""
    lines = [
        BEGIN,
        "<!-- generated by `python docs/make_robustness_tables.py`; do not edit by hand -->",
    ]
    for name, block in data["scenarios"].items():
        lines += [
            "",
            f"**`{name}`** ({block['duration_s']:g} s, {block['trials']} trials per fault, "
            f"each under the four settings; plant μ {block['friction'][0]:g}–"
            f"{block['friction'][1]:g}, object mass {1e3 * block['mass_kg'][0]:g}–"
            f"{1e3 * block['mass_kg'][1]:g} g per trial). A cell: success rate "
            "(held/runs; Wilson 95 % interval) · median / max object error of the held "
            "runs [mm].",
            "",
            "| fault | impedance off, QP | impedance off, pinv | impedance on, QP "
            "| impedance on, pinv |",
            "|---|---|---|---|---|",
        ]
        for fault in block["faults"].values():
            row = [fault["label"]]
            for col in COLUMNS:
                c = fault["cells"][col]
                lo, hi = c["success_ci95"]
                err = (
                    "–"
                    if c["held_error_mm_median"] is None
                    else f"{c['held_error_mm_median']:.2g} / {c['held_error_mm_max']:.2g}"
                )
                extra = ""
                if c["error"] or c["diverged"]:
                    extra = f", {c['error']} refused, {c['diverged']} diverged"
                row.append(
                    f"**{_pct(c['success_rate'])} %** ({c['successes']}/{c['cases']}; "
                    f"{_pct(lo)}–{_pct(hi)}{extra}) · {err}"
                )
            lines.append("| " + " | ".join(row) + " |")
        lines += ["", f"![success rate per fault, {name}](figures/robustness_faults_{name}.png)"]
    lines.append(END)
    return "\n".join(lines)


def figure(name: str, block: dict[str, Any], path: Path) -> None:
    """Grouped bars: success rate per fault, one bar per setting, Wilson whiskers."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    faults = list(block["faults"].values())
    x = np.arange(len(faults))
    width = 0.2
    fig, ax = plt.subplots(figsize=(11.0, 3.8))
    labels = {
        "off/qp": "impedance off, QP",
        "off/pinv": "impedance off, pinv",
        "on/qp": "impedance on, QP",
        "on/pinv": "impedance on, pinv",
    }
    colors = {"off/qp": "#1f77b4", "off/pinv": "#9ecae1", "on/qp": "#d62728", "on/pinv": "#fc9272"}
    for k, col in enumerate(COLUMNS):
        cells = [f["cells"][col] for f in faults]
        rate = 100 * np.array([c["success_rate"] for c in cells])  # [%]
        ci = 100 * np.array([c["success_ci95"] for c in cells])
        err = np.abs(ci.T - rate)
        ax.bar(x + (k - 1.5) * width, rate, width, color=colors[col], label=labels[col])
        ax.errorbar(x + (k - 1.5) * width, rate, yerr=err, fmt="none", ecolor="k", capsize=2)
    ax.set_xticks(x, [f["label"] for f in faults], rotation=35, ha="right", fontsize=8)
    ax.set_ylabel("success rate [%]")
    ax.set_ylim(0.0, 105.0)
    ax.set_title(
        f"{name}: {block['trials']} trials per fault and setting, 95 % Wilson intervals",
        fontsize=9,
        pad=24,
    )
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, ncol=4, loc="lower center", bbox_to_anchor=(0.5, 1.0), frameon=False)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def replace_section(doc: str, table: str) -> str:
    """``doc`` with the text between the markers replaced by ``table``."""
    start, end = doc.find(BEGIN), doc.find(END)
    if start < 0 or end < start:
        raise SystemExit(f"the doc has no {BEGIN} ... {END} section")
    return doc[:start] + table + doc[end + len(END) :]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the campaigns (or ``--check`` the doc); the exit code."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scenarios", nargs="+", choices=list(SETUPS), default=list(SETUPS))
    p.add_argument("--faults", nargs="+", choices=FAULT_KEYS, default=list(FAULT_KEYS))
    p.add_argument("--trials", type=int, help="trials per fault (default: per scenario)")
    p.add_argument(
        "--duration", type=float, help="simulated time per run [s] (default: per scenario)"
    )
    p.add_argument("--out", default="results/robustness-table", help="per-campaign JSON")
    p.add_argument("--checkpoint", help="one checkpoint per campaign below this folder")
    p.add_argument("--docs", default=str(DOCS), help="folder of robustness.md, data/, figures/")
    p.add_argument("--progress", action="store_true", help="a progress bar per campaign")
    p.add_argument(
        "--check", action="store_true", help="only check the doc's table against the JSON"
    )
    p.add_argument(
        "--from-json",
        action="store_true",
        help="no simulation: redraw the figures and the table from the committed JSON",
    )
    args = p.parse_args(argv)
    docs = Path(args.docs)
    data_path = docs / "data" / "robustness_faults.json"
    doc_path = docs / "robustness.md"
    if args.check:
        data = json.loads(data_path.read_text(encoding="utf-8"))
        text = doc_path.read_text(encoding="utf-8")
        if replace_section(text, markdown(data)) != text:
            print(f"{doc_path}: the fault table differs from {data_path}; rerun {sys.argv[0]}")
            return 1
        return 0
    if args.from_json:
        data = json.loads(data_path.read_text(encoding="utf-8"))
    else:
        load = os.getloadavg()[0]
        start = time.perf_counter()
        data = run(args)
        data["wall_s"] = time.perf_counter() - start
        data["cpu_s"] = sum(
            f["cpu_s"] for b in data["scenarios"].values() for f in b["faults"].values()
        )
        data["workers"] = args.workers
        data["load_average"] = [load, os.getloadavg()[0]]
        data_path.parent.mkdir(parents=True, exist_ok=True)
        data_path.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    (docs / "figures").mkdir(parents=True, exist_ok=True)
    for name, block in data["scenarios"].items():
        figure(name, block, docs / "figures" / f"robustness_faults_{name}.png")
    doc_path.write_text(
        replace_section(doc_path.read_text(encoding="utf-8"), markdown(data)), encoding="utf-8"
    )
    print(
        f"wrote {data_path}, the figures and the table of {doc_path} "
        f"({data['wall_s']:.0f} s wall, {data['cpu_s']:.0f} s CPU of the runs)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
