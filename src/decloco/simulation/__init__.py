"""The batched closed-loop engines: MuJoCo's C rollout, and MuJoCo Warp (optional install),
and the factory every caller gets one from."""

from decloco.simulation.engine import BodyEpisodes, Engine, EpisodeEngine, SimulationConfig, default_threads
from decloco.simulation.factory import BACKENDS, make_engine

__all__ = ["BACKENDS", "BodyEpisodes", "Engine", "EpisodeEngine", "SimulationConfig", "WarpEngine", "default_threads",
           "make_engine"]


def __getattr__(name: str):
    """``WarpEngine`` on first use, so the C engine's users never import torch for it."""
    if name == "WarpEngine":
        from decloco.simulation.warp_engine import WarpEngine

        return WarpEngine
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
