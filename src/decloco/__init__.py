"""DecLoco: one decentralised per-joint controller that makes many modular robot bodies walk."""

__version__ = "0.1.0"
