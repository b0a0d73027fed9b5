"""The type reranker: shipped weights, saving, variants, and that training on the corpus learns."""

from __future__ import annotations

import numpy as np
import pytest

from typetele.retrieval import RetrievalError
from typetele.retrieval.features import N_PAIR, N_Z_EXTRA, PAIR_FEATURES
from typetele.retrieval.reranker import Reranker, embedding_mask, packaged_reranker, zero_shot_scores


@pytest.mark.parametrize("variant", ["classifier", "lexical"])
def test_shipped_weights_fit_this_version_and_library(library, variant):
    reranker = packaged_reranker(variant)
    reranker.check(384)
    assert set(library.ids) <= set(reranker.type_ids)
    assert reranker.meta["variant"] == variant and reranker.meta["corpus_samples"] >= 10000
    with pytest.raises(RetrievalError, match="retrain"):
        reranker.check(128)


def random_inputs(n, n_types, dim=384, seed=0):
    rng = np.random.default_rng(seed)
    pair = rng.standard_normal((n, n_types, N_PAIR)).astype(np.float32)
    z = rng.standard_normal((n, 2 * dim + N_Z_EXTRA)).astype(np.float32)
    return pair, z


def test_save_and_load_give_the_same_scores(library, tmp_path):
    reranker = packaged_reranker("classifier")
    pair, z = random_inputs(4, len(library.ids))
    path = tmp_path / "weights.npz"
    reranker.save(path)
    again = Reranker.load(path)
    assert np.allclose(again.scores(pair, z, list(library.ids)), reranker.scores(pair, z, list(library.ids)), atol=1e-2)


def test_a_broken_weights_file_is_a_clear_error(tmp_path):
    path = tmp_path / "weights.npz"
    path.write_bytes(b"not a zip")
    with pytest.raises(RetrievalError, match="cannot read reranker weights"):
        Reranker.load(path)


def test_a_type_the_reranker_never_saw_is_still_scored(library):
    reranker = packaged_reranker("classifier")
    ids = [*library.ids, "my_new_type"]
    pair, z = random_inputs(3, len(ids))
    scores = reranker.scores(pair, z, ids)
    assert scores.shape == (3, len(ids) + 1) and np.isfinite(scores).all()
    own = reranker.scores(pair[:, :-1], z, list(library.ids))
    assert np.allclose(scores[:, : len(library.ids)], own[:, :-1])  # the others are untouched


def test_the_lexical_variant_reads_no_embedding(library):
    reranker = packaged_reranker("lexical")
    pair, z = random_inputs(2, len(library.ids), seed=1)
    pmask, zmask = embedding_mask(384)
    noise_pair, noise_z = random_inputs(2, len(library.ids), seed=2)
    moved = reranker.scores(pair + noise_pair * (1 - pmask), z + noise_z * (1 - zmask), list(library.ids))
    assert np.allclose(moved, reranker.scores(pair, z, list(library.ids)), atol=1e-4)


def test_zero_shot_never_chooses_none():
    pair = np.zeros((2, 5, N_PAIR), dtype=np.float32)
    pair[:, 2, PAIR_FEATURES.index("obj_cat")] = 0.9
    scores = zero_shot_scores(pair)
    assert (scores.argmax(axis=1) == 2).all() and scores.shape == (2, 6)


def test_training_on_a_small_corpus_beats_the_untrained_scores(offline):
    """The real pipeline, tiny: corpus, planner with the answers, features, fit (the shipped weights come from
    ``python -m typetele.retrieval.training``; the suite never retrains them)."""
    from typetele.retrieval.corpus import generate
    from typetele.retrieval.training import collect_queries, featurize_corpus, fit

    samples = generate(offline.library, 150, seed=11)
    queries, labels, stats = collect_queries(offline, samples)
    assert stats["matched"] > 200 and stats["failed"] <= 2
    examples = featurize_corpus(offline, queries, labels)
    reranker, info = fit(examples, epochs=20, lr=1e-2, seed=0)
    scores = reranker.scores(examples.pair.astype(np.float32), examples.z.astype(np.float32), examples.type_ids)
    untrained = zero_shot_scores(examples.pair.astype(np.float32))
    has_type = examples.target[:, :-1].sum(axis=1) > 0

    def top1(s):
        best = s[has_type].argmax(axis=1)
        return float((examples.target[has_type][np.arange(len(best)), best] > 0).mean())

    assert top1(scores) > top1(untrained) + 0.15
    assert 0.0 < info["val_top1"] <= 1.0
