"""Per-object assets: surface samples, BPS shape code, signed-distance grid."""
