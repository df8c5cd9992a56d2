"""A SYNTHETIC walking reference: the first 84 frames (stand, then walk towards the suitcase) of
the fixture generator's hodome suitcase clip at 30 fps, with a 20 cm box resting 3 m aside as the
scene's object (the walk does not touch it)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from pipeline.synth.motions import fixture_clips

N_FRAMES = 84
BOX_AT = (3.0, 0.1, 0.0)


@lru_cache(maxsize=4)
def walking_clip(body_models_root: str):
    """(SynthClip, frames dict of the reference's arrays) of the walk."""
    spec = next(c for c in fixture_clips("hodome") if "suitcase" in c.name)
    clip = spec.sample(30.0, body_models_root)
    n = N_FRAMES
    frames = {"body/transl": clip.transl[:n], "body/global_orient": clip.global_orient[:n],
              "body/body_pose": clip.body_pose[:n], "object/rotation": np.zeros((n, 3)),
              "object/translation": np.tile(BOX_AT, (n, 1))}
    return clip, frames
