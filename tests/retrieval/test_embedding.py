"""The packed sentence encoder against the sentence-transformers model it packs."""

from __future__ import annotations

import numpy as np
import pytest

from typetele.retrieval import RetrievalError
from typetele.retrieval.embedding import RandomEmbedder, SentenceEmbedder, _threads


def test_packed_pass_gives_the_models_own_vectors(offline):
    embedder = offline.embedder
    texts = ["pick up the kettle and pour the water into the mug", "mug", "a small red tennis ball", "cup"]
    embedder.clear_cache()
    packed = embedder.encode(texts)
    reference = embedder._model.encode(texts, normalize_embeddings=True, convert_to_numpy=True)
    assert packed.shape == (4, 384)
    assert np.allclose(np.linalg.norm(packed, axis=1), 1.0, atol=1e-4)
    assert (np.sum(packed * reference, axis=1) > 0.999).all()


def test_cached_texts_come_back_the_same(offline):
    embedder = offline.embedder
    first = embedder.encode(["the blue bowl", "a fork"])
    again = embedder.encode(["a fork", "the blue bowl"])
    assert np.array_equal(first[0], again[1]) and np.array_equal(first[1], again[0])


def test_torch_runs_on_one_thread_by_default(offline, monkeypatch):
    import torch

    from typetele.retrieval import embedding

    monkeypatch.delenv("TYPETELE_EMBEDDING_THREADS", raising=False)
    monkeypatch.setattr(embedding, "_load", lambda _directory: offline.embedder._model)  # no second load
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)  # as another part of the process may have left it
        SentenceEmbedder().load()
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
    monkeypatch.setenv("TYPETELE_EMBEDDING_THREADS", "two")
    with pytest.raises(RetrievalError, match="TYPETELE_EMBEDDING_THREADS"):
        _threads()


def test_a_missing_model_directory_is_a_clear_error(tmp_path):
    with pytest.raises(RetrievalError, match="not a sentence-transformers model directory"):
        SentenceEmbedder(str(tmp_path / "nothing_here")).load()


def test_random_vectors_are_fixed_per_text_and_unit_length():
    a, b = RandomEmbedder(), RandomEmbedder()
    va, vb = a.encode(["cup", "mug"]), b.encode(["cup", "mug"])
    assert np.array_equal(va, vb) and not np.allclose(va[0], va[1])
    assert np.allclose(np.linalg.norm(va, axis=1), 1.0)
