"""The type reranker: per object, a score for every type of the library; numpy only at run time.

score(query, type) =  shared(pair features of the query against the type)     [any type]
                    + w_type . z(query) + b_type                             [types it was trained on]
score(query, none)  =  w_none . z(query) + b_none       [no hand needs to take it: a destination, a workpiece]

``shared`` is a small two-layer network over :data:`features.PAIR_FEATURES` (one set of
weights for all types, so a type added to the library later is still scored from its
attributes); the per-type linear terms read the query's own embeddings and parse flags.
The weights come from :mod:`typetele.retrieval.training` on the generated corpus of
:mod:`typetele.retrieval.corpus` and ship as ``data/reranker.npz``.

Variants (the ablation of ``typetele bench retrieval``):

- ``classifier``: the trained reranker (default);
- ``lexical``: a reranker trained without any embedding input (word matches and parse
  flags only: what rules alone can do);
- ``embedding``: no training, the cosine of the object to the type's object categories
  plus half that of the clause to its purposes (what the sentence model alone can do).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.retrieval.errors import RetrievalError
from typetele.retrieval.features import LEXICAL, N_Z_EXTRA, PAIR_FEATURES, SIMS

FloatArray = npt.NDArray[np.float32]
VARIANTS = ("classifier", "lexical", "embedding")
WEIGHT_FILES = {"classifier": "reranker.npz", "lexical": "reranker_lexical.npz"}
FORMAT = 1


def embedding_mask(dim: int) -> tuple[FloatArray, FloatArray]:
    """``(pair mask (N_PAIR,), z mask (2 * dim + N_Z_EXTRA,))`` that zero every embedding-derived input."""
    pair = np.ones(len(PAIR_FEATURES), dtype=np.float32)
    pair[: 2 * len(SIMS)] = 0.0
    z = np.ones(2 * dim + N_Z_EXTRA, dtype=np.float32)
    z[: 2 * dim] = 0.0
    return pair, z


@dataclass
class Reranker:
    """Trained weights. Shapes: ``pair_mean/pair_std/pair_linear (N_PAIR,)``, ``w1 (N_PAIR, H)``,
    ``b1 (H,)``, ``w2 (H,)``, ``type_w (n_trained, N_Z)``, ``type_b (n_trained,)``, ``none_w (N_Z,)``,
    ``none_b ()``. ``meta["own_scale"]`` weighs the per-type terms against the shared part (chosen on the
    dev set: the per-type terms know the corpus's objects best, the shared part carries to new ones)."""

    type_ids: tuple[str, ...]
    pair_mean: FloatArray
    pair_std: FloatArray
    pair_linear: FloatArray
    w1: FloatArray
    b1: FloatArray
    w2: FloatArray
    type_w: FloatArray
    type_b: FloatArray
    none_w: FloatArray
    none_b: FloatArray
    meta: dict[str, Any]

    @property
    def variant(self) -> str:
        return str(self.meta.get("variant", "classifier"))

    def check(self, dim: int) -> None:
        """Raises :class:`RetrievalError` if these weights were made for other features."""
        names = self.meta.get("pair_features")
        if names != list(PAIR_FEATURES) or self.meta.get("z_dim") != 2 * dim + N_Z_EXTRA:
            raise RetrievalError(
                f"the reranker weights ({self.meta.get('source', 'file')}) were trained for other features "
                "than this version computes; retrain them: python -m typetele.retrieval.training"
            )

    def scores(self, pair: FloatArray, z: FloatArray, type_ids: list[str]) -> FloatArray:
        """``(n_queries, n_types + 1)`` scores for ``pair (n, n_types, N_PAIR)`` and ``z (n, N_Z)``; the
        columns follow ``type_ids`` (the library's order), the last is "none"."""
        if self.variant == "lexical":
            pmask, zmask = embedding_mask((z.shape[1] - N_Z_EXTRA) // 2)
            pair, z = pair * pmask, z * zmask
        x = (pair - self.pair_mean) / self.pair_std
        shared = x @ self.pair_linear + np.maximum(x @ self.w1 + self.b1, 0.0) @ self.w2
        own = (z @ self.type_w.T + self.type_b) * float(self.meta.get("own_scale", 1.0))  # (n, n_trained)
        column = {t: i for i, t in enumerate(self.type_ids)}
        out = shared.astype(np.float32)
        for j, type_id in enumerate(type_ids):
            i = column.get(type_id)
            if i is not None:
                out[:, j] += own[:, i]
        none = (z @ self.none_w + self.none_b).astype(np.float32)
        return np.concatenate([out, none[:, None]], axis=1)

    def save(self, path: str | Path) -> None:
        meta = {**self.meta, "type_ids": list(self.type_ids), "format": FORMAT}
        np.savez_compressed(
            path,
            pair_mean=self.pair_mean,
            pair_std=self.pair_std,
            pair_linear=self.pair_linear,
            w1=self.w1,
            b1=self.b1,
            w2=self.w2,
            type_w=self.type_w.astype(np.float16),
            type_b=self.type_b,
            none_w=self.none_w,
            none_b=self.none_b,
            meta=np.array(json.dumps(meta)),
        )

    @classmethod
    def load(cls, path: str | Path) -> Reranker:
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except (OSError, ValueError) as exc:
            raise RetrievalError(f"cannot read reranker weights {path}: {exc}") from exc
        try:
            meta = json.loads(str(arrays.pop("meta")))
            if meta.get("format") != FORMAT:
                raise RetrievalError(f"reranker weights {path}: format {meta.get('format')}, expected {FORMAT}")
            meta["source"] = str(path)
            return cls(
                type_ids=tuple(meta["type_ids"]),
                **{k: arrays[k].astype(np.float32) for k in ("pair_mean", "pair_std", "pair_linear", "w1", "b1")},
                w2=arrays["w2"].astype(np.float32),
                type_w=arrays["type_w"].astype(np.float32),
                type_b=arrays["type_b"].astype(np.float32),
                none_w=arrays["none_w"].astype(np.float32),
                none_b=arrays["none_b"].astype(np.float32),
                meta=meta,
            )
        except KeyError as exc:
            raise RetrievalError(f"reranker weights {path}: missing {exc}") from exc


def zero_shot_scores(pair: FloatArray) -> FloatArray:
    """The ``embedding`` variant: ``(n, n_types + 1)`` cosine of the object to the categories plus half
    that of the clause to the purposes and of the part said to the contact parts; "none" never wins."""
    col = {name: i for i, name in enumerate(PAIR_FEATURES)}
    scores = pair[..., col["obj_cat"]] + 0.5 * pair[..., col["clause_purpose"]] + 0.5 * pair[..., col["part_parts"]]
    return np.concatenate([scores, np.full((len(scores), 1), -1e9)], axis=1).astype(np.float32)


_PACKAGED: dict[str, Reranker] = {}


def packaged_reranker(variant: str = "classifier") -> Reranker:
    """The shipped weights of ``variant`` (``classifier`` or ``lexical``), loaded once per process."""
    if variant not in WEIGHT_FILES:
        raise RetrievalError(f"no trained weights for reranker variant {variant!r}; valid: {', '.join(WEIGHT_FILES)}")
    if variant not in _PACKAGED:
        ref = resources.files("typetele.retrieval").joinpath("data").joinpath(WEIGHT_FILES[variant])
        if not ref.is_file():
            raise RetrievalError(
                f"the packaged reranker weights data/{WEIGHT_FILES[variant]} are missing; "
                "train them: python -m typetele.retrieval.training"
            )
        with resources.as_file(ref) as path:
            _PACKAGED[variant] = Reranker.load(path)
    return _PACKAGED[variant]


__all__ = ["LEXICAL", "VARIANTS", "Reranker", "packaged_reranker", "zero_shot_scores"]
