"""In-air finger gaiting: plan a held cube's turn as data, one finger at a time, and run it."""

from multifinger.gait.plan import GaitPhase, GaitPlan, load_plan, plan_from_dict, save_plan
from multifinger.gait.planner import GaitTiming, plan_gait

__all__ = [
    "GaitPhase",
    "GaitPlan",
    "GaitTiming",
    "load_plan",
    "plan_from_dict",
    "plan_gait",
    "save_plan",
]
