"""Figures and tables of grasp runs (matplotlib, headless)."""

from multifinger.reports.grasp_figures import (
    allocation_comparison_figure,
    contact_force_figure,
    object_error_figure,
)

__all__ = ["allocation_comparison_figure", "contact_force_figure", "object_error_figure"]
