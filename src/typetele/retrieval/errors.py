"""Errors of the retrieval module."""

from __future__ import annotations

from typetele.errors import TypeteleError


class RetrievalError(TypeteleError):
    """A command, plan or backend answer that retrieval cannot serve."""


class ParseError(RetrievalError):
    """An MLLM answer that is neither the paper's text format nor the JSON plan format."""


class BackendError(RetrievalError):
    """An endpoint that failed (network, HTTP status, timeout) or is misconfigured."""
