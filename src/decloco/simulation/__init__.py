"""The batched closed-loop engine."""

from decloco.simulation.engine import BodyEpisodes, Engine, SimulationConfig, default_threads

__all__ = ["BodyEpisodes", "Engine", "SimulationConfig", "default_threads"]
