"""Training presets (TOML): paper, quick, smoke."""
