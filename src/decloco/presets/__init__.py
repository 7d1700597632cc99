"""Training presets, one TOML file each: paper (the paper's), quick, demo (`decloco demo`'s), smoke."""
