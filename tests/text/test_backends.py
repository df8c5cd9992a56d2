from __future__ import annotations

from pipeline.text.backends import make_annotator
from pipeline.text.llm import LLMAnnotator
from pipeline.text.offline import OfflineAnnotator
from schemas.annotate import AnnotateParams
from tests.text.fakes import KEY_ENV


def test_offline_by_default_and_model_not_loaded_until_used():
    ann = make_annotator(AnnotateParams(labels=["Hold", "Move"], offline={"rule_priority": False}))
    assert isinstance(ann, OfflineAnnotator)
    assert ann.labels == ("Hold", "Move") and ann.rule_priority is False
    assert ann.encoder._model is None


def test_llm_backend_from_params(scripted_server, tmp_path, monkeypatch):
    monkeypatch.setenv(KEY_ENV, "k")
    server = scripted_server()
    params = AnnotateParams(backend="llm", llm={"base_url": server.base_url, "model": "m", "api_key_env": KEY_ENV,
                                                "cache_dir": str(tmp_path), "fallback_offline": True, "n_rephrase": 2})
    ann = make_annotator(params)
    assert isinstance(ann, LLMAnnotator)
    assert ann.client.base_url == server.base_url and ann.client.cache.folder == tmp_path
    assert ann.fallback_offline and ann.n_rephrase == 2
    assert isinstance(ann.offline(), OfflineAnnotator)  # built on demand from the same params
