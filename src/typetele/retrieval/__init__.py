"""Type retrieval: from an operator's command to a plan of manipulation types per hand and step.

Backends: ``offline`` (default; packaged sentence embeddings, no network) and ``openai``
(any OpenAI-compatible endpoint, with the paper's prompt). Heavy modules load lazily.
"""

from __future__ import annotations

from typetele.retrieval.errors import BackendError, ParseError, RetrievalError
from typetele.retrieval.plan import Plan, Step, build_plan, plan_from_dict

__all__ = ["BackendError", "ParseError", "Plan", "RetrievalError", "Step", "build_plan", "plan_from_dict"]
