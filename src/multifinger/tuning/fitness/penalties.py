"""Finite penalties for runs a fitness cannot score normally, ordered by how bad they are.

Every fitness maps its failures to a number, never NaN and never an
exception, so that the GA keeps ranking. The bands do not overlap, from the
mildest to the worst (``docs/tuning.md`` tabulates them):

====================================  ==========================================
failure                               fitness [fitness units]
====================================  ==========================================
the grasp fitness: object dropped     :func:`drop_penalty`, in [0.5, 1] PENALTY
contact-safety: no contact held       :func:`contact_penalty`, in [0.5, 1] PENALTY
the run diverged                      :func:`divergence_penalty`, in [1, 2] PENALTY
gains violate eq. (74)                :func:`unstable_penalty`, in [3, 4] PENALTY
the scenario refuses the values       :data:`REFUSED_PENALTY` = 4 PENALTY
====================================  ==========================================
"""

from __future__ import annotations

import math

import numpy as np

#: Base of the penalties [fitness units]; every penalty is >= PENALTY / 2.
PENALTY = 1.0e4
#: Fitness of gains the scenario refuses (a section's own check fails, e.g.
#: ``max_normal_force`` below ``min_normal_force``) [fitness units].
REFUSED_PENALTY = 4.0 * PENALTY


def divergence_penalty(time: np.ndarray | float, duration: float) -> np.ndarray | float:
    """Penalty of a run that diverged at ``time`` [s]: ``PENALTY * (2 - time / duration)``.

    In [PENALTY, 2 PENALTY]: the earlier the divergence, the worse. An unknown
    time (NaN) counts as divergence at the start (2 PENALTY).
    """
    time = np.asarray(time, dtype=float)
    if duration > 0:
        frac = np.clip(np.nan_to_num(time / duration, nan=0.0), 0.0, 1.0)
    else:
        frac = np.zeros_like(time)
    out = PENALTY * (2.0 - frac)
    return float(out) if out.ndim == 0 else out


def unstable_penalty(deficit: float = 0.0) -> float:
    """Penalty of gains that violate eq. (74): ``3 PENALTY + min(deficit, PENALTY)``.

    ``deficit`` >= 0 is how far the violated condition misses (0 for
    :math:`K'_V = 0`, the only violation the non-negative bounds allow).
    """
    d = float(deficit) if math.isfinite(deficit) else PENALTY
    return 3.0 * PENALTY + min(max(d, 0.0), PENALTY)


def drop_penalty(time: float, duration: float) -> float:
    """Penalty of a grasp that dropped its object at ``time`` [s].

    ``PENALTY * (1 - 0.5 * time / duration)``, in [PENALTY / 2, PENALTY]: a
    drop at the start scores PENALTY, one at the last sample PENALTY / 2, so
    that among dropping gains the GA still prefers the later drop. A NaN time
    counts as a drop at the start.
    """
    frac = time / duration if duration > 0 and math.isfinite(time) else 0.0
    return PENALTY * (1.0 - 0.5 * min(max(frac, 0.0), 1.0))


def contact_penalty(gap_mm: float) -> float:
    """Penalty of a run that holds no contact at its end (never touched, or let go).

    ``PENALTY * (0.5 + 0.5 * g / (g + 1))`` with ``g`` the fingertip's closest
    approach to the surface [mm] (0 if it touched and let go again), in
    [PENALTY / 2, PENALTY) (an unknown gap, NaN or inf, scores PENALTY): the
    nearer the miss, the better.
    """
    g = max(float(gap_mm), 0.0) if not math.isnan(gap_mm) else math.inf
    frac = 1.0 if math.isinf(g) else g / (g + 1.0)
    return PENALTY * (0.5 + 0.5 * frac)


__all__ = [
    "PENALTY",
    "REFUSED_PENALTY",
    "contact_penalty",
    "divergence_penalty",
    "drop_penalty",
    "unstable_penalty",
]
