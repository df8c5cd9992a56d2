"""The benchmark half of the toolkit: what the task models are trained and scored with.

It reads released shards only (``data/release/<name>``), never the intermediate stages or
raw sources. ``data`` holds the task datasets, ``metrics`` the scores as pure functions.
"""
