"""Train the type reranker on the generated corpus.

Each corpus command is planned by the real offline planner with a chooser that knows the
answers (so the planner's state follows the right types); every query the planner asks
becomes a training example, labelled with the types that suit its object, or "none" for
a phrase no hand takes (a destination, a workpiece, a misread phrase). The reranker
(:mod:`reranker`) is fitted with torch (multi-positive softmax: the log of the total
probability of the suitable types), with the per-type terms dropped at random so that
the shared part, which also scores types it never saw, learns to stand alone. The best
epoch on a tenth of the corpus kept aside is saved.

    python -m typetele.retrieval.training --samples 24000 --seed 0        # both variants into data/
"""

from __future__ import annotations

import argparse
import hashlib
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.library import TypeLibrary
from typetele.retrieval.corpus import Sample, Target, generate
from typetele.retrieval.decompose import _singular
from typetele.retrieval.errors import RetrievalError
from typetele.retrieval.features import N_Z_EXTRA, PAIR_FEATURES, Query, featurize
from typetele.retrieval.offline import Choice, OfflineRetriever
from typetele.retrieval.reranker import WEIGHT_FILES, Reranker, embedding_mask

FloatArray = npt.NDArray[np.float32]
PRIMARY_SHARE = 0.6  # of the target probability that goes to an object's preferred type
NONE_WEIGHT = 0.5  # weight of an example whose phrase no hand takes


@dataclass
class Examples:
    """Featurized training examples: ``pair (n, n_types, N_PAIR)``, ``z (n, N_Z)``,
    ``target (n, n_types + 1)`` target probabilities (the last column: no hand takes it)."""

    pair: FloatArray
    z: FloatArray
    target: FloatArray
    type_ids: list[str]
    objects: list[str]  # each query's object text

    def save(self, path: str | Path) -> None:
        np.savez(path, pair=self.pair, z=self.z, target=self.target, type_ids=self.type_ids, objects=self.objects)

    @classmethod
    def load(cls, path: str | Path) -> Examples:
        with np.load(path, allow_pickle=False) as d:
            return cls(d["pair"], d["z"], d["target"], d["type_ids"].tolist(), d["objects"].tolist())


def _squash(text: str) -> str:
    return text.replace(" ", "").replace("-", "")


def match_target(object_text: str, targets: Sequence[Target], used: set[int] | None = None) -> Target | None:
    """The target a query's object stands for: the same words (spaces aside), one inside the other, or
    the same head noun; a target not ``used`` yet first (an object named in two clauses has a target per
    clause), and each match is added to ``used``."""
    q = _squash(object_text)
    if len(q) < 2:
        return None
    head = _singular(object_text.split()[-1]) if object_text.split() else ""

    def same(t: Target) -> bool:
        return _squash(t.text) == q

    def inside(t: Target) -> bool:
        return _squash(t.text) in q or q in _squash(t.text)

    def same_head(t: Target) -> bool:
        words = t.text.split()
        return bool(words) and _singular(words[-1]) == head

    used = used if used is not None else set()
    for test in (same, inside, same_head):
        found = [k for k, t in enumerate(targets) if test(t)]
        if found:
            fresh = [k for k in found if k not in used]
            k = fresh[0] if fresh else found[-1]
            used.add(k)
            return targets[k]
    return None


def collect_queries(
    retriever: OfflineRetriever, samples: Sequence[Sample]
) -> tuple[list[Query], list[tuple[str, ...]], dict[str, int]]:
    """Every query the planner asks of each sample, with the types that suit it (empty: none); and counts
    of what happened (``matched``, ``unmatched`` queries, ``failed`` commands)."""
    queries: list[Query] = []
    labels: list[tuple[str, ...]] = []
    stats = {"matched": 0, "unmatched": 0, "failed": 0}
    for sample in samples:
        used: set[int] = set()

        def oracle(batch: list[Query], sample: Sample = sample, used: set[int] = used) -> list[Choice | None]:
            out: list[Choice | None] = []
            for q in batch:
                target = match_target(q.object_text, sample.targets, used)
                if target is None or not target.types:
                    stats["unmatched"] += 1
                    queries.append(q)
                    labels.append(())
                    out.append(None)
                    continue
                stats["matched"] += 1
                queries.append(q)
                labels.append(target.types)
                out.append(Choice(target.types[0], 1.0))
            return out

        try:
            retriever.plan(sample.command, chooser=oracle)
        except RetrievalError:
            stats["failed"] += 1
    return queries, labels, stats


def featurize_corpus(
    retriever: OfflineRetriever, queries: Sequence[Query], labels: Sequence[tuple[str, ...]], batch: int = 512
) -> Examples:
    index = retriever.index
    pairs, zs = [], []
    for start in range(0, len(queries), batch):
        pair, z = featurize(index, list(queries[start : start + batch]))
        pairs.append(pair.astype(np.float16))
        zs.append(z.astype(np.float16))
    column = {t: i for i, t in enumerate(index.ids)}
    target = np.zeros((len(labels), len(index.ids) + 1), dtype=np.float32)
    for k, lab in enumerate(labels):
        known = [column[t] for t in lab if t in column]
        if not known:
            target[k, -1] = 1.0
        elif len(known) == 1:
            target[k, known[0]] = 1.0
        else:
            target[k, known] = (1.0 - PRIMARY_SHARE) / (len(known) - 1)
            target[k, known[0]] = PRIMARY_SHARE
    return Examples(
        np.concatenate(pairs), np.concatenate(zs), target, list(index.ids), [q.object_text for q in queries]
    )


def fit(
    examples: Examples,
    *,
    variant: str = "classifier",
    hidden: int = 48,
    epochs: int = 20,
    lr: float = 3e-3,
    weight_decay: float = 2e-4,
    type_dropout: float = 0.3,
    own_scale: float = 0.6,
    seed: int = 0,
    meta: dict | None = None,
) -> tuple[Reranker, dict[str, float]]:
    """Fit the reranker; returns it and its accuracy on the kept-aside tenth (``val_top1``): the examples of a
    tenth of the objects, so that the figure is for objects the fit never saw."""
    import torch
    from torch import nn

    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    _, n_types, n_pair = examples.pair.shape
    n_z = examples.z.shape[1]
    pmask, zmask = embedding_mask((n_z - N_Z_EXTRA) // 2)
    if variant != "lexical":
        pmask, zmask = np.ones_like(pmask), np.ones_like(zmask)
    names = sorted(set(examples.objects))
    held = set(rng.choice(names, size=max(1, len(names) // 10), replace=False).tolist())
    is_val = np.array([o in held for o in examples.objects])
    val, train = rng.permutation(np.flatnonzero(is_val)), rng.permutation(np.flatnonzero(~is_val))
    total, squares, count = np.zeros(n_pair), np.zeros(n_pair), 0
    for start in range(0, len(train), 2048):  # in chunks: the corpus's features stay float16 in memory
        chunk = examples.pair[np.sort(train[start : start + 2048])].astype(np.float64).reshape(-1, n_pair) * pmask
        total, squares, count = total + chunk.sum(axis=0), squares + (chunk**2).sum(axis=0), count + len(chunk)
    mean = total / count
    std = np.sqrt(np.maximum(squares / count - mean**2, 0.0)) + 1e-3
    mean, std = mean.astype(np.float32), std.astype(np.float32)

    def batch(idx: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        pair = (examples.pair[idx].astype(np.float32) * pmask - mean) / std
        return torch.from_numpy(pair), torch.from_numpy(examples.z[idx].astype(np.float32) * zmask)

    target_t = torch.from_numpy(examples.target)
    pos_t = target_t > 0

    class Net(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.linear = nn.Linear(n_pair, 1, bias=False)
            self.hidden = nn.Linear(n_pair, hidden)
            self.out = nn.Linear(hidden, 1, bias=False)
            self.per_type = nn.Linear(n_z, n_types + 1)  # the last: none
            self.drop = nn.Dropout(0.2)

        def forward(self, pair: torch.Tensor, z: torch.Tensor, own: bool = True) -> torch.Tensor:
            shared = self.linear(pair).squeeze(-1) + self.out(torch.relu(self.hidden(pair))).squeeze(-1)
            shared = torch.cat([shared, torch.zeros(len(shared), 1)], dim=1)
            return shared + self.per_type(self.drop(z)) if own else shared

    net = Net()
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=epochs)

    def loss_of(scores: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        weight = 1.0 - (1.0 - NONE_WEIGHT) * target[:, -1]
        return -(weight * (target * torch.log_softmax(scores, dim=1)).sum(dim=1)).sum() / weight.sum()

    def top1(idx: np.ndarray) -> float:
        net.eval()
        hits = 0.0
        with torch.no_grad():
            for start in range(0, len(idx), 2048):
                part = idx[start : start + 2048]
                best = net(*batch(part)).argmax(dim=1)
                hits += float(pos_t[part][torch.arange(len(part)), best].float().sum())
        return hits / max(1, len(idx))

    best_state, best_acc = None, -1.0
    for _ in range(epochs):
        net.train()
        perm = rng.permutation(train)
        for start in range(0, len(perm), 256):
            idx = perm[start : start + 256]
            own = rng.random() >= type_dropout
            loss = loss_of(net(*batch(idx), own=own), target_t[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
        sched.step()
        acc = top1(val)
        if acc >= best_acc:
            best_acc = acc
            best_state = {k: v.detach().clone() for k, v in net.state_dict().items()}
    assert best_state is not None
    net.load_state_dict(best_state)
    f = {k: v.numpy().astype(np.float32) for k, v in best_state.items()}
    info = {"val_top1": round(best_acc, 4), "train_examples": len(train), "val_examples": len(val)}
    reranker = Reranker(
        type_ids=tuple(examples.type_ids),
        pair_mean=mean.astype(np.float32),
        pair_std=std.astype(np.float32),
        pair_linear=f["linear.weight"][0],
        w1=f["hidden.weight"].T.copy(),
        b1=f["hidden.bias"],
        w2=f["out.weight"][0],
        type_w=f["per_type.weight"][:-1],
        type_b=f["per_type.bias"][:-1],
        none_w=f["per_type.weight"][-1],
        none_b=f["per_type.bias"][-1:].reshape(()),
        meta={
            **(meta or {}),
            **info,
            "variant": variant,
            "pair_features": list(PAIR_FEATURES),
            "z_dim": n_z,
            "hidden": hidden,
            "epochs": epochs,
            "own_scale": own_scale,
        },
    )
    return reranker, info


class CachedEmbedder:
    """Wraps an embedder with a cache kept in a file between training runs (``.npz`` of texts and vectors)."""

    def __init__(self, base: Any, path: str | Path) -> None:
        self.base = base
        self.name = getattr(base, "name", "embedder")
        self.path = Path(path)
        self._vectors: dict[str, np.ndarray] = {}
        if self.path.is_file():
            with np.load(self.path, allow_pickle=False) as data:
                self._vectors = dict(zip(data["texts"].tolist(), data["vectors"], strict=True))

    def encode(self, texts: Sequence[str]) -> FloatArray:
        missing = list(dict.fromkeys(t for t in texts if t not in self._vectors))
        if missing:
            self._vectors.update(zip(missing, self.base.encode(missing), strict=True))
        return np.stack([self._vectors[t] for t in texts]).astype(np.float32)

    def save(self) -> None:
        texts = list(self._vectors)
        np.savez(self.path, texts=np.array(texts), vectors=np.stack([self._vectors[t] for t in texts]))


def corpus_fingerprint(samples: Sequence[Sample]) -> str:
    digest = hashlib.sha256()
    for s in samples:
        digest.update(s.command.encode())
    return digest.hexdigest()[:16]


def train(
    samples: int = 24000,
    seed: int = 0,
    variants: Sequence[str] = ("classifier", "lexical"),
    out_dir: str | Path | None = None,
    library: TypeLibrary | None = None,
    verbose: bool = True,
    cache: str | Path | None = None,
    examples_file: str | Path | None = None,
) -> dict[str, dict[str, float]]:
    """Generate the corpus, featurize it and fit each variant; writes ``reranker*.npz`` into ``out_dir``
    (default: the package's data folder). ``cache``: a file that keeps text embeddings between runs;
    ``examples_file``: where to keep the featurized corpus (reused if it is there: refits only)."""
    from typetele.retrieval.embedding import shared_embedder

    library = library if library is not None else TypeLibrary.load([])
    t0 = time.perf_counter()
    corpus = generate(library, samples, seed)
    meta = {"corpus_samples": samples, "corpus_seed": seed, "corpus_fingerprint": corpus_fingerprint(corpus)}
    out = Path(out_dir) if out_dir is not None else Path(__file__).parent / "data"
    if examples_file is not None and Path(examples_file).is_file():
        return _fit_all(Examples.load(examples_file), variants, seed, meta, out, t0, verbose)
    embedder = CachedEmbedder(shared_embedder(), cache) if cache else None
    retriever = OfflineRetriever(library, embedder=embedder, reranker="embedding").load()
    queries, labels, stats = collect_queries(retriever, corpus)
    if verbose:
        print(f"corpus: {len(corpus)} commands, {len(queries)} queries {stats} ({time.perf_counter() - t0:.0f} s)")
    examples = featurize_corpus(retriever, queries, labels)
    if embedder is not None:
        embedder.save()
    if examples_file is not None:
        examples.save(examples_file)
    if verbose:
        print(f"features: {examples.pair.shape} pair, {examples.z.shape} z ({time.perf_counter() - t0:.0f} s)")
    return _fit_all(examples, variants, seed, meta, out, t0, verbose)


def _fit_all(
    examples: Examples, variants: Sequence[str], seed: int, meta: dict, out: Path, t0: float, verbose: bool
) -> dict[str, dict[str, float]]:
    results = {}
    for variant in variants:
        reranker, info = fit(examples, variant=variant, seed=seed, meta=meta)
        reranker.save(out / WEIGHT_FILES[variant])
        results[variant] = info
        if verbose:
            print(f"{variant}: {info} -> {out / WEIGHT_FILES[variant]} ({time.perf_counter() - t0:.0f} s)")
    return results


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=24000, help="corpus commands to generate")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--variant", action="append", choices=list(WEIGHT_FILES), help="default: all")
    parser.add_argument("--out", default=None, help="folder for the weights (default: the package data)")
    parser.add_argument("--cache", default=None, help="a .npz file that keeps text embeddings between runs")
    parser.add_argument("--examples", default=None, help="a .npz file for the featurized corpus (refit if there)")
    args = parser.parse_args(argv)
    variants = args.variant or list(WEIGHT_FILES)
    train(args.samples, args.seed, variants, args.out, cache=args.cache, examples_file=args.examples)


if __name__ == "__main__":
    main()
