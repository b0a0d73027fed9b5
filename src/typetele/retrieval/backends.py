"""Choosing a retrieval backend by name."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol

from typetele.errors import UnknownNameError
from typetele.library import TypeLibrary
from typetele.retrieval.plan import Plan

BACKENDS = ("offline", "openai")


class Retriever(Protocol):
    """What every backend offers."""

    name: str

    def load(self) -> Any: ...

    def retrieve(
        self, command: str, *, objects: Sequence[str] | None = None, image: str | Path | None = None
    ) -> Plan: ...


def make_retriever(backend: str = "offline", library: TypeLibrary | None = None, **options: Any) -> Retriever:
    """The backend named ``backend`` (``offline`` or ``openai``); options go to the openai config."""
    library = library if library is not None else TypeLibrary.load()
    if backend == "offline":
        from typetele.retrieval.offline import OfflineRetriever

        return OfflineRetriever(library)
    if backend == "openai":
        from typetele.retrieval.openai_backend import OpenAIConfig, OpenAIRetriever

        return OpenAIRetriever(library, OpenAIConfig.from_env(**options))
    raise UnknownNameError("retrieval backend", backend, BACKENDS)
