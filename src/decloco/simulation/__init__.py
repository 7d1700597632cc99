"""The batched closed-loop engines: MuJoCo's C rollout, and MuJoCo Warp (optional install)."""

from decloco.simulation.engine import BodyEpisodes, Engine, SimulationConfig, default_threads

__all__ = ["BodyEpisodes", "Engine", "SimulationConfig", "WarpEngine", "default_threads"]


def __getattr__(name: str):
    """``WarpEngine`` on first use, so the C engine's users never import torch for it."""
    if name == "WarpEngine":
        from decloco.simulation.warp_engine import WarpEngine

        return WarpEngine
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
