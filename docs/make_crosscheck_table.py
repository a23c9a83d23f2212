"""Regenerate the verdict table of docs/crosscheck.md: tripod-hold's cases, allegro-hold.

Run from anywhere (about a minute):

    python docs/make_crosscheck_table.py

Each case runs in our simulator and in MuJoCo with the same controller and
the same plant stages (torque saturation, joint stops, sensors), and the rows
between the table markers of docs/crosscheck.md are rewritten. Nothing else
is written.
"""

from __future__ import annotations

from pathlib import Path

from multifinger.crosscheck import MujocoContact, cross_check
from multifinger.scenarios import scenario

DOC = Path(__file__).resolve().parent / "crosscheck.md"
BEGIN = "<!-- begin crosscheck table (docs/make_crosscheck_table.py) -->"
END = "<!-- end crosscheck table -->"

#: (label, the truth's overrides, duration [s], MuJoCo contact options); the
#: controller believes tripod-hold as written.
CASES = (
    ("(a) as written (μ 0.8, believed 0.6; 0.3 N push at 1 s; 2 cm lift 2–3 s)", {}, 4.0, {}),
    ("(b) plant μ = 0.05", {"contact.friction": 0.05}, 1.0, {}),
    ("(b′) plant μ = 0.25 (the 0.5 N squeeze needs 0.33)", {"contact.friction": 0.25}, 1.0, {}),
    ("(b″) plant μ = 0.45", {"contact.friction": 0.45}, 4.0, {}),
    ("(c) object 3× heavier than believed (150 g)", {"object.mass": 0.15}, 4.0, {}),
    ("(c′) 1.2× heavier (60 g)", {"object.mass": 0.06}, 4.0, {}),
    ("(c″) 1.5× heavier (75 g)", {"object.mass": 0.075}, 4.0, {}),
    ("(d) MuJoCo `tips=\"sphere\"` (rolling tips), as written", {}, 1.0, {"tips": "sphere"}),
)


#: (label, built-in scenario, duration [s]): other hands' scenarios as written.
OTHERS = (
    ("(e) `allegro-hold` as written (palm down, 100 g ball; 0.5 N push at 1.5 s)",
     "allegro-hold", 3.0),
)  # fmt: skip


def cell(outcome) -> str:
    """Verdict, max and final error, mean normal force of a run's outcome."""
    force = float(outcome.mean_normal_force.mean())
    blew = "" if outcome.diverged_at is None else f" (diverged at {outcome.diverged_at:.3f} s)"
    return (
        f"**{outcome.verdict.value}**{blew}: max {1e3 * outcome.max_error:.2f} mm, "
        f"final {1e3 * outcome.final_error:.2f} mm; normal {force:.3f} N"
    )


def rows() -> list[str]:
    """The table's lines."""
    belief = scenario("tripod-hold")
    lines = ["| case | duration | ours | MuJoCo |", "|---|---|---|---|"]
    for label, overrides, duration, contact in CASES:
        truth = scenario("tripod-hold", overrides) if overrides else belief
        check = cross_check(
            truth,
            belief if overrides else None,
            duration=duration,
            contact=MujocoContact(**contact) if contact else None,
        )
        ours, theirs = check.outcomes
        lines.append(f"| {label} | {duration:g} s | {cell(ours)} | {cell(theirs)} |")
        print(lines[-1], flush=True)
    for label, name, duration in OTHERS:
        ours, theirs = cross_check(scenario(name), duration=duration).outcomes
        lines.append(f"| {label} | {duration:g} s | {cell(ours)} | {cell(theirs)} |")
        print(lines[-1], flush=True)
    return lines


def main() -> None:
    """Rewrite the table between the markers."""
    text = DOC.read_text(encoding="utf-8")
    head, rest = text.split(BEGIN)
    _, tail = rest.split(END)
    DOC.write_text(head + BEGIN + "\n" + "\n".join(rows()) + "\n" + END + tail, encoding="utf-8")
    print(f"wrote {DOC}")


if __name__ == "__main__":
    main()
