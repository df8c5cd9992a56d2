"""Deterministic task splits (train/val/test) from the seed and the clip ids."""
