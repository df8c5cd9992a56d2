"""Ingest adapters, one per source, reading each release exactly as it lies on disk.

Independence rule: nothing here imports ``pipeline.synth`` (the fixture writers), and the
writers import nothing from here.
"""

from __future__ import annotations

from importlib import import_module

from pipeline.sources.base import SourceAdapter

ADAPTER_MODULES = {
    "grab": "pipeline.sources.grab",
    "behave": "pipeline.sources.behave",
    "intercap": "pipeline.sources.intercap",
    "chairs": "pipeline.sources.chairs",
    "hodome": "pipeline.sources.hodome",
    "omomo": "pipeline.sources.omomo",
    "imhd": "pipeline.sources.imhd",
}


def get_adapter(source: str, options: dict | None = None, layout: str = "native") -> SourceAdapter:
    """The adapter of ``source`` (each module defines ``ADAPTER``), with ``options`` applied
    (``sources.<name>.options`` in params; validated by the adapter's ``Options`` model).
    ``layout`` (``sources.<name>.format``): ``native`` reads the source's own release,
    ``interact`` the official InterAct processed layout of it."""
    if layout == "interact":
        from pipeline.sources.interact_layout import layout_adapter

        return layout_adapter(source, options)
    if layout != "native":
        raise ValueError(f"sources.{source}.format: {layout!r}; expected native or interact")
    if source not in ADAPTER_MODULES:
        raise KeyError(f"unknown source {source!r}; known: {', '.join(ADAPTER_MODULES)}")
    adapter = import_module(ADAPTER_MODULES[source]).ADAPTER
    return adapter.with_options(options) if options else adapter
