"""Scenarios: named, file-described closed-loop simulations (the paper's Tests 1-3 and more)."""

from multifinger.scenarios.field_paths import get_path, set_path
from multifinger.scenarios.references import (
    PointToPointReference,
    SineReference,
    StepReference,
    TipReference,
    TipTarget,
)
from multifinger.scenarios.scenario import (
    JointGainsSpec,
    LimitsSpec,
    LinearSpringSpec,
    MismatchSpec,
    NoiseSpec,
    Scenario,
    SpringDamperSpec,
)
from multifinger.scenarios.toml_io import (
    load_scenario,
    loads_scenario,
    named_scenarios,
    scenario,
    scenario_from_dict,
)
from multifinger.scenarios.tuning_section import TuningSpec

__all__ = [
    "JointGainsSpec",
    "LimitsSpec",
    "LinearSpringSpec",
    "MismatchSpec",
    "NoiseSpec",
    "PointToPointReference",
    "Scenario",
    "SineReference",
    "SpringDamperSpec",
    "StepReference",
    "TipReference",
    "TipTarget",
    "TuningSpec",
    "get_path",
    "load_scenario",
    "loads_scenario",
    "named_scenarios",
    "scenario",
    "scenario_from_dict",
    "set_path",
]
