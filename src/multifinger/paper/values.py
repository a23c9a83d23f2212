"""What the paper reports, for the side-by-side table (Section 4)."""

from __future__ import annotations

from typing import Any

#: The paper's reported figures, keyed like our ``results.json``. ``None``
#: where the paper shows a figure but gives no number.
PAPER_RESULTS: dict[str, Any] = {
    "test1": {
        "sine": {
            "claim": "follows the path with zero steady error and without overshoot",
            "max_abs_error_rad": None,
        },
        "step": {
            "claim": "20 degree step tracked with zero steady error, no overshoot",
            "overshoot_pct": 0.0,
            "steady_state_error_rad": 0.0,
            "rise_time_s": None,
            "settling_time_s": None,
        },
    },
    "test2": {
        "gains": {"kf1": 1.8089, "kf2": 1.0, "kp": 1.0, "kv": 1.0},
        "with_impedance": {
            "position_error_pct": 0.6,
            "velocity_error_pct": 0.0,
            "contact_force_overshoot_pct": 0.0,
        },
        "without_impedance": {"position_error_pct": 0.69, "velocity_error_pct": 100.0},
    },
    "test3": {
        "claim": "the controllers reject the disturbance and keep the finger's motion",
        "snr_db": None,
        "max_tip_deviation_mm": None,
    },
}
