"""Print docs/tuning.md's Test 2 comparison table: contact speed, overshoot, settling per gain set.

Run after paper-sized GA runs of docs/tuning.md, e.g.::

    multifinger tune --scenario paper-test2 --out results/eq75 --workers 2
    multifinger tune --scenario paper-test2 --fitness contact-safety --out results/cs --workers 2
    python docs/compare_tuned_gains.py results/eq75/tuning.json results/cs/tuning.json

Rows: the paper's gains, the best gains of each ``tuning.json`` given (in
order), the impedance loop off. Each row simulates Test 2 (3 s) once with its
impedance gains and prints the contact-safety terms (docs/tuning.md), the
final fingertip error and both fitness values.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from multifinger.control import NO_IMPEDANCE, PAPER_IMPEDANCE_GAINS, ImpedanceGains
from multifinger.scenarios import scenario
from multifinger.tuning import ContactSafetyFitness, Eq75Fitness
from multifinger.tuning.fitness import run_contact_terms


def row(name: str, gains: ImpedanceGains) -> str:
    """One markdown row of the table."""
    sc = dataclasses.replace(scenario("paper-test2"), impedance=gains)
    result = sc.run()
    tm = run_contact_terms(sc, result)["f1_tip"]
    target = np.array(sc.reference.targets[0].position)
    final_error = float(np.linalg.norm(result.tip_positions[-1, 0] - target)) * 1e3
    eq75 = Eq75Fitness().score(sc, result)
    safety = ContactSafetyFitness().score(sc, result)
    g = ", ".join(f"{x:.4g}" for x in (gains.kf1, gains.kf2, gains.kp, gains.kv))
    return (
        f"| {name} | {g} | {tm.contact_time_s:.3f} | {tm.contact_speed_mm_s:.2f} | "
        f"{tm.impact_speed_mm_s:.2f} | {tm.overshoot_pct:.3g} | {tm.settling_s:.3f} | "
        f"{tm.settled_force_n * 1e3:.3g} | {final_error:.2f} | {eq75:.4g} | {safety:.4g} |"
    )


def main() -> None:
    """Print the table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", type=Path, nargs="*", help="tuning.json files of Test 2 GA runs")
    args = p.parse_args()
    print(
        "| gains | K_F1, K_F2, K'_P, K'_V | t_c [s] | contact speed [mm/s] | impact speed "
        "[mm/s] | force overshoot [%] | force settling [s] | f_s [mN] | final tip error [mm] "
        "| eq. (75) | contact-safety |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    print(row("paper", PAPER_IMPEDANCE_GAINS))
    for path in args.runs:
        data = json.loads(path.read_text())
        label = f"{data['fitness']['name']} optimum, seed {data['seed']}"
        print(row(label, ImpedanceGains(**data["best_gains"])))
    print(row("impedance off", NO_IMPEDANCE))


if __name__ == "__main__":
    main()
