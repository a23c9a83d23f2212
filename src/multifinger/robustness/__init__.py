"""Robustness campaigns: how often a grasp survives varied conditions, over many runs."""

from multifinger.robustness.campaign import (
    Campaign,
    CampaignResult,
    prepare,
    run_campaign,
    run_trial,
)
from multifinger.robustness.paths import get_path, resolve_key, set_path
from multifinger.robustness.report import (
    campaign_document,
    comparison_rows,
    format_table,
    summarize,
    wilson_interval,
    write_outputs,
)
from multifinger.robustness.sampling import Comparison, Variation

__all__ = [
    "Campaign",
    "CampaignResult",
    "Comparison",
    "Variation",
    "campaign_document",
    "comparison_rows",
    "format_table",
    "get_path",
    "prepare",
    "resolve_key",
    "run_campaign",
    "run_trial",
    "set_path",
    "summarize",
    "wilson_interval",
    "write_outputs",
]
