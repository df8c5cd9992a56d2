"""Exchange with other tools: the official InterAct layout, glTF, BVH and AMASS-style
SMPL-X npz, written from released shards (`pipeline.interop.clip` reads one clip)."""
