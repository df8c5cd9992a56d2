"""One factory: `AnnotateParams` -> the backend they ask for."""

from __future__ import annotations

from pipeline.text.cache import ResponseCache
from pipeline.text.chat import ChatClient
from pipeline.text.embedding import SentenceEncoder
from pipeline.text.llm import LLMAnnotator
from pipeline.text.offline import OfflineAnnotator
from pipeline.text.records import Annotator
from schemas.annotate import AnnotateParams


def make_offline(params: AnnotateParams) -> OfflineAnnotator:
    o = params.offline
    encoder = SentenceEncoder(o.model_package, device=o.device, batch_size=o.batch_size)
    return OfflineAnnotator(params.labels, encoder=encoder, rule_priority=o.rule_priority)


def make_annotator(params: AnnotateParams) -> Annotator:
    """The offline or LLM backend of ``params``; the offline model loads on first use."""
    if params.backend == "offline":
        return make_offline(params)
    p = params.llm
    client = ChatClient(base_url=p.base_url, model=p.model, api_key_env=p.api_key_env, timeout=p.timeout,
                        max_retries=p.max_retries, backoff=p.backoff, max_backoff=p.max_backoff,
                        temperature=p.temperature, cache=ResponseCache(p.cache_dir))
    return LLMAnnotator(client, params.labels, n_rephrase=p.n_rephrase, fallback_offline=p.fallback_offline,
                        offline=lambda: make_offline(params))
