"""Which constraint makes an allocation infeasible (private).

Runs only after a failed solve. Feasibility is decided by linear programs
(scipy's HiGHS), independently of the QP backend, in contact-frame
coordinates ``x = (f_t1, f_t2, f_n)`` per active contact:

    E x = w,  f_n >= 0 (contacts push)            -- always kept
    D x <= 0                                       -- "friction"
    f_n >= min_normal_force                        -- "min_normal_force"
    f_n <= max_normal_force                        -- "max_normal_force"

(the bounds may differ between contacts: ``set_normal_bounds``).

If even the first line is infeasible the wrench itself is impossible
(``"wrench"``: outside the range of G, or it needs a contact to pull).
Otherwise a deletion filter over the three families finds a minimal
conflicting set S: the problem with the families of S is infeasible and
dropping any one of them makes it feasible. The error names S, e.g.
``"friction+max_normal_force"`` when neither a larger friction coefficient nor
a larger force limit alone is needed but each would do.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linprog

from multifinger.exceptions import InfeasibleGraspError

#: A normal-force bound: one for every contact, or one per active contact (na,) [N].
Bound = float | NDArray


def _per_contact(value: Bound, na: int) -> NDArray:
    return np.broadcast_to(np.asarray(value, dtype=float), (na,))


def _text(value: Bound) -> str:
    """A bound for a message: ``2 N``, or ``[2, 0.5] N`` when it differs between contacts."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0 or np.ptp(a) == 0:
        return f"{float(a.ravel()[0]) if a.ndim else float(a):g} N"
    return "[" + ", ".join(f"{x:g}" for x in a) + "] N (per contact)"


FAMILIES = ("friction", "min_normal_force", "max_normal_force")


def feasible(
    e: NDArray,
    w: NDArray,
    d: NDArray | None,
    lo: Bound,
    hi: Bound,
    mu_scale: float = 1.0,
    width: int = 3,
) -> bool:
    """Is ``E x = w, D x <= 0 (if given), lo <= f_n <= hi`` feasible?

    ``width`` unknowns per contact (4 for soft fingers), the normal force
    third; ``mu_scale`` multiplies the normal-force column of the cone rows
    (for soft fingers: mu and mu_t together).
    """
    nv = e.shape[1]
    if nv == 0:
        return bool(np.abs(w).max() <= 1e-9)
    bounds: list[tuple[float | None, float | None]] = [(None, None)] * nv
    los, his = _per_contact(lo, nv // width), _per_contact(hi, nv // width)
    for a, j in enumerate(range(2, nv, width)):
        bounds[j] = (float(los[a]), None if math.isinf(his[a]) else float(his[a]))
    a_ub = b_ub = None
    if d is not None:
        a_ub = d.copy()
        a_ub[:, 2::width] *= mu_scale  # scales mu in every facet row
        b_ub = np.zeros(d.shape[0])
    res = linprog(np.zeros(nv), A_ub=a_ub, b_ub=b_ub, A_eq=e, b_eq=w, bounds=bounds,
                  method="highs")  # fmt: skip
    return bool(res.status == 0)


def _needed_max(e: NDArray, w: NDArray, d: NDArray | None, lo: Bound, width: int = 3) -> float:
    """Smallest max_normal_force that works with the other constraints (an LP in (x, t))."""
    nv = e.shape[1]
    c = np.zeros(nv + 1)
    c[-1] = 1.0
    rows = [np.hstack([np.eye(nv)[j], -1.0]) for j in range(2, nv, width)]  # f_n - t <= 0
    a_ub = np.array(rows)
    b_ub = np.zeros(len(rows))
    if d is not None:
        a_ub = np.vstack([a_ub, np.hstack([d, np.zeros((d.shape[0], 1))])])
        b_ub = np.concatenate([b_ub, np.zeros(d.shape[0])])
    bounds: list[tuple[float | None, float | None]] = [(None, None)] * nv + [(0.0, None)]
    los = _per_contact(lo, nv // width)
    for a, j in enumerate(range(2, nv, width)):
        bounds[j] = (float(los[a]), None)
    a_eq = np.hstack([e, np.zeros((e.shape[0], 1))])
    res = linprog(c, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=w, bounds=bounds, method="highs")
    return float(res.x[-1]) if res.status == 0 else math.inf


def _needed_friction_scale(
    e: NDArray, w: NDArray, d: NDArray, lo: Bound, hi: Bound, width: int = 3
) -> float:
    """Smallest factor on every mu that makes the problem feasible (bisection, 1e-4 relative)."""
    lower, upper = 1.0, 2.0
    while not feasible(e, w, d, lo, hi, upper, width):
        lower, upper = upper, upper * 4.0
        if upper > 1e6:
            return math.inf
    while upper - lower > 1e-4 * upper:
        mid = 0.5 * (lower + upper)
        if feasible(e, w, d, lo, hi, mid, width):
            upper = mid
        else:
            lower = mid
    return upper


def diagnose(
    e: NDArray,
    w: NDArray,
    d: NDArray,
    lo: Bound,
    hi: Bound,
    friction: NDArray,
    facets: int,
    solver: str,
    status: str,
    tolerance: float,
    width: int = 3,
) -> InfeasibleGraspError:
    """The error to raise after a failed solve (``solver``/``status`` from the backend)."""
    wrench_text = "wrench (" + ", ".join(f"{x:.6g}" for x in w) + ")"
    if not feasible(e, w, None, 0.0, math.inf, width=width):
        if e.shape[1]:
            x = np.linalg.lstsq(e, w, rcond=None)[0]
            residual = float(np.abs(e @ x - w).max())
        else:
            residual = float(np.abs(w).max())
        if residual > tolerance * (1.0 + float(np.abs(w).max())):
            return InfeasibleGraspError(
                "wrench",
                f"the {wrench_text} is outside the range of the grasp matrix of the active "
                f"contacts (least-squares residual {residual:.3g}); no contact forces produce "
                "it. Two contacts cannot produce a torque about the line through them: "
                "see analyze_grasp(...).unresistable",
            )
        return InfeasibleGraspError(
            "wrench",
            f"the {wrench_text} needs a contact to pull: no pushing contact forces produce it "
            "whatever the friction and force limits",
        )
    present = ["friction"]
    if bool(np.any(np.asarray(lo) > 0.0)):
        present.append("min_normal_force")
    if bool(np.any(np.isfinite(hi))):
        present.append("max_normal_force")

    def ok(families: list[str]) -> bool:
        return feasible(
            e,
            w,
            d if "friction" in families else None,
            lo if "min_normal_force" in families else 0.0,
            hi if "max_normal_force" in families else math.inf,
            width=width,
        )

    if ok(present):
        return InfeasibleGraspError(
            "solver",
            f"backend {solver!r} found no answer ({status}) although the problem is feasible "
            "(checked by linear programming); try another solver",
        )
    conflict = list(present)
    for family in present:
        trial = [f for f in conflict if f != family]
        if not ok(trial):
            conflict = trial
    parts = []
    mu = float(friction.min()) if friction.size else 0.0
    mu_text = f"{mu:g}" if np.ptp(friction) == 0 else f"{list(friction)}"
    if "friction" in conflict and friction.max() == 0.0:
        parts.append("friction mu = 0: frictionless contacts cannot give the tangential forces")
    elif "friction" in conflict:
        scale = _needed_friction_scale(
            e, w, d, lo if "min_normal_force" in conflict else 0.0,
            hi if "max_normal_force" in conflict else math.inf, width,
        )  # fmt: skip
        need = "no friction coefficient suffices" if math.isinf(scale) else (
            f"it needs friction >= {scale:.6g} x the given mu"
        )  # fmt: skip
        cone = f"{facets}-facet inscribed pyramid" if width == 3 else (
            f"soft-finger cone, {2 * facets}-facet inscribed bipyramid; mu_t scaled alike"
        )  # fmt: skip
        parts.append(f"friction mu = {mu_text} ({cone}): {need}")
    if "min_normal_force" in conflict:
        parts.append(f"min_normal_force = {_text(lo)}")
    if "max_normal_force" in conflict:
        need_max = _needed_max(
            e, w, d if "friction" in conflict else None,
            lo if "min_normal_force" in conflict else 0.0, width,
        )  # fmt: skip
        if np.ndim(hi) and np.ptp(hi) != 0:  # per contact: the uniform cap says little
            parts.append(f"max_normal_force = {_text(hi)}")
        else:
            parts.append(
                f"max_normal_force = {_text(hi)}: it needs max_normal_force >= {need_max:.6g} N"
            )
    joined = "+".join(conflict)
    together = "this constraint binds" if len(conflict) == 1 else (
        "these constraints bind together (relaxing any one of them makes it feasible)"
    )  # fmt: skip
    return InfeasibleGraspError(joined, f"the {wrench_text}: {together}; " + "; ".join(parts))
