"""InterAct's per-frame interaction features, one implementation for stages and loaders."""
