"""The policy's errors."""

from __future__ import annotations

from typetele.errors import TypeteleError


class PolicyError(TypeteleError):
    """A policy configuration, dataset, checkpoint or rollout that cannot be used (one line says why)."""
