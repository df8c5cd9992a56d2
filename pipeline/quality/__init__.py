"""Per-clip quality figures of human-object interactions (penetration, contact, jitter, ...)."""

from pipeline.quality.clip import clip_quality

__all__ = ["clip_quality"]
