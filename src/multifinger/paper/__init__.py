"""The paper's experiments (Tests 1-3): runs, metrics, figures and the results table."""

from multifinger.paper.experiments import (
    RUNS,
    Experiments,
    compute_results,
    critically_damped_step_metrics,
    reproduce,
    run_experiments,
)
from multifinger.paper.report import results_table
from multifinger.paper.values import PAPER_RESULTS

__all__ = [
    "PAPER_RESULTS",
    "RUNS",
    "Experiments",
    "compute_results",
    "critically_damped_step_metrics",
    "reproduce",
    "results_table",
    "run_experiments",
]
