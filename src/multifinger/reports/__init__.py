"""Figures and tables of grasp runs (matplotlib, headless)."""

from multifinger.reports.grasp_figures import (
    EventWindow,
    allocation_comparison_figure,
    contact_force_figure,
    contact_force_plot,
    object_error_figure,
    object_error_plot,
    scenario_windows,
)

__all__ = [
    "EventWindow",
    "allocation_comparison_figure",
    "contact_force_figure",
    "contact_force_plot",
    "object_error_figure",
    "object_error_plot",
    "scenario_windows",
]
