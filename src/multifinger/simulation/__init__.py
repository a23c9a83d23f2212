"""Closed-loop simulation of hands, controllers and contacts."""

from multifinger.simulation.batch import BatchResult, BatchSimulator, PlanarFingers
from multifinger.simulation.mismatch import mismatched_model, scaled_spec
from multifinger.simulation.noise import ForceNoise
from multifinger.simulation.plant_limits import PlantLimits
from multifinger.simulation.result import SimulationResult
from multifinger.simulation.sensors import SensorFaults
from multifinger.simulation.simulator import DEFAULT_DT, Simulator, simulate
from multifinger.simulation.state import SimState
from multifinger.simulation.stop_condition import ObjectDropped, StopCondition

__all__ = [
    "DEFAULT_DT",
    "BatchResult",
    "BatchSimulator",
    "ForceNoise",
    "ObjectDropped",
    "PlanarFingers",
    "PlantLimits",
    "SensorFaults",
    "SimState",
    "SimulationResult",
    "Simulator",
    "StopCondition",
    "mismatched_model",
    "scaled_spec",
    "simulate",
]
