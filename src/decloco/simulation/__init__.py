"""The batched closed-loop engine, and the factory every caller gets one from."""

from decloco.simulation.engine import BodyEpisodes, Engine, EpisodeEngine, SimulationConfig, default_threads
from decloco.simulation.factory import BACKENDS, make_engine

__all__ = ["BACKENDS", "BodyEpisodes", "Engine", "EpisodeEngine", "SimulationConfig", "default_threads", "make_engine"]
