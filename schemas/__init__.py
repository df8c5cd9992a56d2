"""Typed contracts: params.yaml, the shard index rows and the per-stage manifest."""
