"""The ``openai`` backend: any OpenAI-compatible chat endpoint, with the paper's prompt.

Configuration: ``base_url`` (default ``TYPETELE_OPENAI_BASE_URL``, else ``OPENAI_BASE_URL``,
else ``https://api.openai.com/v1``), ``model`` (``TYPETELE_OPENAI_MODEL``, default ``gpt-4o``)
and the key from ``OPENAI_API_KEY`` (never passed on a command line). A request times out
after ``timeout_s`` (10 s), failures of the server or the network are retried with
back-off, and all tries together stop at ``deadline_s`` (13 s), so that the fallback plan
is there within 15 s of asking. When the endpoint fails or answers something that is not
a plan, the offline backend (loaded in the background while the endpoint is asked)
answers instead and the plan carries a warning saying why.

Answers are read tolerantly but not silently: a type name that is not exactly a type's
name or id (``thick_cylinder_grip``) is read as the closest id with a warning naming it,
and a step that gives one hand a two-hand type and the other hand another type gets the
two-hand type on both hands, with a warning.
"""

from __future__ import annotations

import base64
import contextlib
import http.client
import json
import mimetypes
import os
import threading
import time
import urllib.parse
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from typetele.library import TypeLibrary
from typetele.retrieval.errors import BackendError, RetrievalError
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
    timeout_s: float = 10.0
    deadline_s: float = 13.0  # all tries together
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
        if self.timeout_s <= 0 or self.deadline_s <= 0 or self.retries < 0:
            raise RetrievalError("timeout_s and deadline_s must be > 0 and retries >= 0")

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


class _Retryable(BackendError):
    """A failure worth another try: the network, a timeout, HTTP 429 or 5xx."""


def http_transport(url: str, payload: dict[str, Any], headers: dict[str, str], timeout: float) -> dict[str, Any]:
    """POST ``payload`` as JSON and return the JSON answer, all within ``timeout`` seconds (connecting,
    sending and every read: a server that answers slowly or trickles is cut off at the deadline).

    Raises:
        BackendError: any failure, naming the URL.
    """
    parts = urllib.parse.urlsplit(url)
    connection_type = http.client.HTTPSConnection if parts.scheme == "https" else http.client.HTTPConnection
    deadline = time.monotonic() + timeout
    path = (parts.path or "/") + (f"?{parts.query}" if parts.query else "")
    conn = connection_type(parts.hostname or "", parts.port, timeout=timeout)
    try:
        conn.request("POST", path, body=json.dumps(payload).encode("utf-8"), headers=headers)
        chunks: list[bytes] = []
        _set_timeout(conn, deadline, url)
        response = conn.getresponse()
        while True:
            _set_timeout(conn, deadline, url)
            chunk = response.read1(65536)
            if not chunk:
                break
            chunks.append(chunk)
        body = b"".join(chunks)
    except (TimeoutError, OSError, http.client.HTTPException) as exc:
        raise _Retryable(f"cannot reach {url}: {exc or type(exc).__name__}") from exc
    finally:
        conn.close()
    if response.status >= 400:
        detail = body[:300].decode("utf-8", "replace")
        error = _Retryable if response.status == 429 or response.status >= 500 else BackendError
        raise error(f"{url} answered HTTP {response.status}: {detail}")
    try:
        return json.loads(body)
    except json.JSONDecodeError as exc:
        raise BackendError(f"{url} answered something that is not JSON: {body[:200]!r}") from exc


def _set_timeout(conn: http.client.HTTPConnection, deadline: float, url: str) -> None:
    left = deadline - time.monotonic()
    if left <= 0:
        raise TimeoutError(f"no answer within the time limit from {url}")
    if conn.sock is not None:
        conn.sock.settimeout(left)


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
        self.transport = transport or http_transport
        self._fallback = fallback
        self._sleep = sleep
        self._loader: threading.Thread | None = None
        self._lock = threading.Lock()

    def load(self) -> OpenAIRetriever:
        """Load the offline fallback now, so that a failing endpoint is answered at once."""
        self._start_fallback()
        self._wait_fallback()
        return self

    @property
    def fallback(self) -> Any:
        with self._lock:
            if self._fallback is None:
                from typetele.retrieval.offline import OfflineRetriever

                self._fallback = OfflineRetriever(self.library)
            return self._fallback

    def _start_fallback(self) -> None:
        """Load the fallback in a thread of its own while the endpoint is asked (it ends by itself)."""
        with self._lock:
            if self._loader is not None:
                return
            self._loader = threading.Thread(target=self._load_fallback, name="typetele-fallback-load", daemon=True)
            self._loader.start()

    def _load_fallback(self) -> None:
        loader = getattr(self.fallback, "load", None)
        if loader is not None:
            with contextlib.suppress(RetrievalError):  # reported when the fallback is used
                loader()

    def _wait_fallback(self, timeout_s: float = 120.0) -> None:
        if self._loader is not None:
            self._loader.join(timeout_s)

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
        deadline = time.monotonic() + cfg.deadline_s
        last: Exception | None = None
        tries = 0
        for attempt in range(cfg.retries + 1):
            left = deadline - time.monotonic()
            if left <= 0.05:
                break
            tries += 1
            try:
                answer = self.transport(url, payload, headers, min(cfg.timeout_s, left))
                return _content(answer)
            except _Retryable as exc:
                last = exc
                pause = cfg.backoff_s * (2**attempt)
                if attempt < cfg.retries and deadline - time.monotonic() > pause:
                    self._sleep(pause)
            except BackendError as exc:  # a client error or an answer with no text: another try is no better
                last = exc
                break
        raise BackendError(f"{last} (after {tries} {'try' if tries == 1 else 'tries'})")

    def plan_from_answer(self, command: str, answer: str) -> Plan:
        """A checked plan from the endpoint's answer; warnings say what was read generously."""
        parsed = self.parser.parse(answer)
        steps, warnings = one_role_per_step(parsed.steps, self.library)
        return build_plan(command.strip(), BACKEND, steps, self.library, [*parsed.warnings, *warnings])

    def retrieve(self, command: str, *, objects: Sequence[str] | None = None, image: str | Path | None = None) -> Plan:
        """A plan from the endpoint, or from the offline backend with a warning if that fails."""
        if not isinstance(command, str) or not command.strip():
            raise RetrievalError("the command is empty: say what the robot should do")
        self._start_fallback()
        try:
            return self.plan_from_answer(command, self.ask(command, objects=objects, image=image))
        except RetrievalError as exc:  # the endpoint failed, or its answer is no plan
            warning = f"openai backend failed, answered by the offline backend instead: {exc}"
            self._wait_fallback()
            plan = self.fallback.retrieve(command, objects=objects)
            return Plan(
                command=plan.command, backend=plan.backend, steps=plan.steps, warnings=(*plan.warnings, warning)
            )


def one_role_per_step(
    steps: Sequence[tuple[str, str | None, str | None]], library: TypeLibrary
) -> tuple[list[tuple[str, str | None, str | None]], list[str]]:
    """Steps in which a two-hand type takes both hands: where an answer gives one hand a bimanual type
    and the other hand another type, the bimanual type goes on both hands and a warning says what was
    dropped."""
    out, warnings = [], []
    for number, (description, left, right) in enumerate(steps, start=1):
        kinds = {side: library.get(t) if t is not None else None for side, t in (("left", left), ("right", right))}
        bimanual = [(side, k.id) for side, k in kinds.items() if k is not None and k.bimanual]
        if bimanual and left != right:
            side, type_id = bimanual[0]
            other_side = "right" if side == "left" else "left"
            other = right if side == "left" else left
            if other is not None:
                warnings.append(
                    f"step {number}: the answer gave the {side} hand the two-hand type {type_id!r} and the "
                    f"{other_side} hand {other!r}; {type_id!r} takes both hands, {other!r} was dropped"
                )
            left = right = type_id
        out.append((description, left, right))
    return out, warnings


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
