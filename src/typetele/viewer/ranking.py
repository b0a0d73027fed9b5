"""Types ranked for a plan step, for the console's type switch.

The step's own type comes first; the others follow by how well their purposes match
the step's description in the offline retriever's sentence embedding (the same
model and type texts that retrieval scores with). Without the embedding model, the
rest keep the library's order, types of the step's category first. A live session
ranks in its helper process (:mod:`typetele.teleop.helper_process`), where loading
the model cannot stall the control loop.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from typetele.library import TypeLibrary


class TypeRanker:
    """Ranks the library's types for a step description; the embedding loads on the first :meth:`rank`.

    Args:
        library: the type library.
        index: a :class:`~typetele.retrieval.scoring.TypeIndex` (default: the offline retriever's,
            loaded on first use; ``False`` never loads one).
    """

    def __init__(self, library: TypeLibrary, index: Any = None) -> None:
        self.library = library
        self._index = index
        self.error: str | None = None

    def _load(self) -> Any:
        if self._index is None:
            try:
                from typetele.retrieval.offline import OfflineRetriever

                self._index = OfflineRetriever(self.library).load().index
            except Exception as exc:  # no model here: fall back to the library's order
                self.error = f"{type(exc).__name__}: {exc}"
                self._index = False
        return self._index or None

    def rank(self, description: str, planned: str | None = None, *, limit: int | None = None) -> list[str]:
        """Type ids, best first: ``planned`` (the step's type for this hand), then by similarity to ``description``."""
        ids = list(self.library.ids)
        index = self._load()
        if index is not None and description.strip():
            vector = index.encode([description])[description]
            score = dict(zip(index.ids, np.asarray(index.purpose_similarity(vector), dtype=np.float64), strict=True))
            ids.sort(key=lambda t: -score.get(t, -np.inf))
        elif planned is not None:
            category = self.library.get(planned).category
            ids.sort(key=lambda t: self.library.get(t).category != category)
        if planned is not None and planned in ids:
            ids.remove(planned)
            ids.insert(0, planned)
        return ids[:limit] if limit is not None else ids
