"""The ``openai`` backend: any OpenAI-compatible chat endpoint, with the paper's prompt.

Configuration: ``base_url`` (default ``TYPETELE_OPENAI_BASE_URL``, else ``OPENAI_BASE_URL``,
else ``https://api.openai.com/v1``), ``model`` (``TYPETELE_OPENAI_MODEL``, default ``gpt-4o``)
and the key from ``OPENAI_API_KEY`` (never passed on a command line). Requests time out,
are retried with back-off, and when the endpoint fails or answers something that is not
a plan, the offline backend answers instead and the plan carries a warning saying why.
"""

from __future__ import annotations

import base64
import json
import mimetypes
import os
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from typetele.library import TypeLibrary
from typetele.retrieval.errors import BackendError, ParseError, RetrievalError
from typetele.retrieval.names import NameResolver
from typetele.retrieval.parsing import AnswerParser
from typetele.retrieval.plan import Plan, build_plan
from typetele.retrieval.prompts import PLAN_JSON_SCHEMA, system_prompt, user_prompt

BACKEND = "openai"
DEFAULT_BASE_URL = "https://api.openai.com/v1"
DEFAULT_MODEL = "gpt-4o"


@dataclass(frozen=True, kw_only=True)
class OpenAIConfig:
    """Where and how to ask. ``response_format``: ``text`` (the paper's format) or ``json``."""

    base_url: str
    model: str = DEFAULT_MODEL
    api_key: str | None = None
    timeout_s: float = 30.0
    retries: int = 2
    backoff_s: float = 0.5
    response_format: str = "text"
    temperature: float = 0.0
    max_tokens: int = 1024

    def __post_init__(self) -> None:
        if not self.base_url.startswith(("http://", "https://")):
            raise RetrievalError(f"base_url must start with http:// or https://, got {self.base_url!r}")
        if self.response_format not in ("text", "json"):
            raise RetrievalError(f"response_format must be 'text' or 'json', got {self.response_format!r}")
        if self.timeout_s <= 0 or self.retries < 0:
            raise RetrievalError("timeout_s must be > 0 and retries >= 0")

    @classmethod
    def from_env(cls, **overrides: Any) -> OpenAIConfig:
        env = os.environ
        values: dict[str, Any] = {
            "base_url": env.get("TYPETELE_OPENAI_BASE_URL") or env.get("OPENAI_BASE_URL") or DEFAULT_BASE_URL,
            "model": env.get("TYPETELE_OPENAI_MODEL") or DEFAULT_MODEL,
            "api_key": env.get("OPENAI_API_KEY"),
        }
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)


def image_content(path: str | Path) -> dict[str, Any]:
    """An ``image_url`` message part with the file inlined as a data URL."""
    p = Path(path)
    if not p.is_file():
        raise RetrievalError(f"image {str(p)!r} does not exist")
    mime = mimetypes.guess_type(p.name)[0] or "image/png"
    if not mime.startswith("image/"):
        raise RetrievalError(f"{str(p)!r} is not an image (type {mime})")
    data = base64.b64encode(p.read_bytes()).decode("ascii")
    return {"type": "image_url", "image_url": {"url": f"data:{mime};base64,{data}"}}


def build_messages(
    library: TypeLibrary,
    command: str,
    *,
    objects: Sequence[str] | None = None,
    image: str | Path | None = None,
    json_output: bool = False,
) -> list[dict[str, Any]]:
    """The chat messages: the paper's system prompt with the library, the user command, the image."""
    user: Any = user_prompt(command, list(objects) if objects else None)
    if image is not None:
        user = [{"type": "text", "text": user}, image_content(image)]
    return [
        {"role": "system", "content": system_prompt(library, json_output=json_output)},
        {"role": "user", "content": user},
    ]


Transport = Callable[[str, dict[str, Any], dict[str, str], float], dict[str, Any]]


def urllib_transport(url: str, payload: dict[str, Any], headers: dict[str, str], timeout: float) -> dict[str, Any]:
    """POST ``payload`` as JSON and return the JSON answer; any failure is a :class:`BackendError`."""
    request = urllib.request.Request(url, data=json.dumps(payload).encode("utf-8"), headers=headers, method="POST")
    try:
        with urllib.request.urlopen(request, timeout=timeout) as response:
            body = response.read()
    except urllib.error.HTTPError as exc:
        detail = exc.read()[:300].decode("utf-8", "replace")
        raise BackendError(f"{url} answered HTTP {exc.code}: {detail}") from exc
    except (urllib.error.URLError, TimeoutError, OSError) as exc:
        raise BackendError(f"cannot reach {url}: {getattr(exc, 'reason', exc)}") from exc
    try:
        return json.loads(body)
    except json.JSONDecodeError as exc:
        raise BackendError(f"{url} answered something that is not JSON: {body[:200]!r}") from exc


class OpenAIRetriever:
    """Plans from an OpenAI-compatible endpoint; falls back to ``fallback`` (offline) on failure."""

    name = BACKEND

    def __init__(
        self,
        library: TypeLibrary | None = None,
        config: OpenAIConfig | None = None,
        *,
        fallback: Any = None,
        transport: Transport | None = None,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.library = library if library is not None else TypeLibrary.load()
        self.config = config if config is not None else OpenAIConfig.from_env()
        self.parser = AnswerParser(NameResolver(self.library))
        self.transport = transport or urllib_transport
        self._fallback = fallback
        self._sleep = sleep

    def load(self) -> OpenAIRetriever:
        return self

    @property
    def fallback(self) -> Any:
        if self._fallback is None:
            from typetele.retrieval.offline import OfflineRetriever

            self._fallback = OfflineRetriever(self.library)
        return self._fallback

    def ask(self, command: str, *, objects: Sequence[str] | None = None, image: str | Path | None = None) -> str:
        """The endpoint's raw answer text. Raises :class:`BackendError` after the last retry."""
        cfg = self.config
        json_output = cfg.response_format == "json"
        payload: dict[str, Any] = {
            "model": cfg.model,
            "messages": build_messages(self.library, command, objects=objects, image=image, json_output=json_output),
            "temperature": cfg.temperature,
            "max_tokens": cfg.max_tokens,
        }
        if json_output:
            payload["response_format"] = {
                "type": "json_schema",
                "json_schema": {"name": "plan", "schema": PLAN_JSON_SCHEMA},
            }
        headers = {"Content-Type": "application/json"}
        if cfg.api_key:
            headers["Authorization"] = f"Bearer {cfg.api_key}"
        url = cfg.base_url.rstrip("/") + "/chat/completions"
        last: Exception | None = None
        for attempt in range(cfg.retries + 1):
            try:
                answer = self.transport(url, payload, headers, cfg.timeout_s)
                return _content(answer)
            except BackendError as exc:
                last = exc
                if attempt < cfg.retries:
                    self._sleep(cfg.backoff_s * (2**attempt))
        raise BackendError(f"{last} (after {cfg.retries + 1} tries)")

    def plan_from_answer(self, command: str, answer: str) -> Plan:
        parsed = self.parser.parse(answer)
        return build_plan(command.strip(), BACKEND, parsed.steps, self.library, parsed.warnings)

    def retrieve(self, command: str, *, objects: Sequence[str] | None = None, image: str | Path | None = None) -> Plan:
        """A plan from the endpoint, or from the offline backend with a warning if that fails."""
        if not isinstance(command, str) or not command.strip():
            raise RetrievalError("the command is empty: say what the robot should do")
        try:
            return self.plan_from_answer(command, self.ask(command, objects=objects, image=image))
        except (BackendError, ParseError) as exc:
            warning = f"openai backend failed, answered by the offline backend instead: {exc}"
            plan = self.fallback.retrieve(command, objects=objects)
            return Plan(
                command=plan.command, backend=plan.backend, steps=plan.steps, warnings=(*plan.warnings, warning)
            )


def _content(answer: dict[str, Any]) -> str:
    try:
        message = answer["choices"][0]["message"]
    except (KeyError, IndexError, TypeError) as exc:
        raise BackendError(f"the answer has no choices[0].message: {json.dumps(answer)[:200]}") from exc
    content = message.get("content")
    if isinstance(content, list):  # content parts
        content = "".join(p.get("text", "") for p in content if isinstance(p, dict))
    if not isinstance(content, str) or not content.strip():
        raise BackendError("the answer's message has no text content")
    return content
