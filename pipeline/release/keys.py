"""Unique names across sources: a name two sources use is qualified by its source.

Objects and subjects are named per source ('chair' in IMHD and InterCap are different
chairs, 's1' in GRAB and HODome different people). In a release a name used by one source
stays as it is; a name used by several becomes ``<source>.<name>`` in each of them.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

SEPARATOR = "."
RULE = ("the source's own name when only one source uses it, else '<source>.<name>'; "
        "the native name is kept in the index column {column}_name")


def release_keys(names: Mapping[str, Iterable[str]]) -> dict[tuple[str, str], str]:
    """source -> its names  =>  (source, name) -> the release key (unique over all sources).

    Raises ValueError when a qualified key equals a name another source uses as it is.
    """
    owners: dict[str, set[str]] = {}
    for source, these in names.items():
        for name in these:
            owners.setdefault(str(name), set()).add(source)
    keys = {(source, name): name if len(sources) == 1 else f"{source}{SEPARATOR}{name}"
            for name, sources in owners.items() for source in sources}
    seen: dict[str, tuple[str, str]] = {}
    for item, key in sorted(keys.items()):
        if key in seen:
            raise ValueError(f"release key {key!r} names both {seen[key]} and {item} (source, name); "
                             f"rename one of them in its source")
        seen[key] = item
    return keys
