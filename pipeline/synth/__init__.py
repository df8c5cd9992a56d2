"""Synthetic stand-ins for licensed material: body models, interaction clips and the seven
sources' native file layouts. Everything here is SYNTHETIC test and demo data.

Independence rule: nothing in this package imports ``pipeline.sources`` (the readers), and
the readers import nothing from here. Writers are written from the published format
description alone, so a misread format cannot hide in code both sides share.
"""
