"""Sequence-level motion operations: resampling, world frames, ground, clip cutting,
canonicalisation. Each works on the contract's frame arrays (dict name -> array)."""
