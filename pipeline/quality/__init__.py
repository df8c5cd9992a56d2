"""Per-clip quality figures of human-object interactions (penetration, contact, jitter, ...):
`pipeline.quality.clip.clip_quality`. Nothing is imported here (`pipeline.quality.summary`
needs no torch)."""
