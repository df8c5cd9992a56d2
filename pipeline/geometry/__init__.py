"""The math floor: rotations, rigid frames, SDF grids, BPS, nearest points.

Imports no other part of ``pipeline``.
"""
