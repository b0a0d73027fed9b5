"""Who may open the Quest WebSocket: the page's own origin, holding this session's token.

Policy (enforced by :class:`~typetele.devices.quest.QuestWristInput` during the handshake):

* **Token.** Every WebSocket connection must carry the session token, as the
  ``token`` query parameter of ``/ws`` (what the served page does: it reads the token
  from its own URL) or, failing that, in a first ``{"type": "hello", "version": 1,
  "token": ...}`` message. The token is generated per session
  (:func:`new_token`, 128 random bits) unless one is configured. A server bound to
  a non-loopback interface needs a configured token, so that exposing the arms to a
  network is always a deliberate choice.
* **Origin.** A browser always sends ``Origin``; it must be the page's own, that is
  the scheme, host and port the WebSocket itself was reached at (its ``Host``
  header); on a loopback bind the host names ``localhost``, ``127.0.0.0/8`` and
  ``::1`` are one host, and the ``Host`` must be one of them (no DNS rebinding). A
  request without ``Origin`` comes from a non-browser client, which the token alone
  admits. ``Origin: null`` (sandboxed frames, ``file:`` pages) is refused.
* **One driver.** One client drives at a time; the server refuses others while it is
  connected (see the server).

The page itself (``/``, ``app.js``, ``protocol.json``) is served to anyone: it holds
no secret, the token lives only in the URL the server prints.
"""

from __future__ import annotations

import hmac
import ipaddress
import secrets
from urllib.parse import parse_qs, urlsplit

from typetele.devices.errors import DeviceError

TOKEN_PARAM = "token"
_DEFAULT_PORTS = {"http": 80, "https": 443, "ws": 80, "wss": 443}


class QuestAccessError(DeviceError):
    """The Quest server's access configuration is unsafe or invalid (e.g. a LAN bind without a token)."""


def new_token() -> str:
    """A fresh session token: 16 random bytes, URL-safe base64 (22 characters)."""
    return secrets.token_urlsafe(16)


def is_loopback_host(host: str | None) -> bool:
    """True for ``localhost``, ``127.0.0.0/8`` and ``::1``; False for all interfaces (``""``, ``0.0.0.0``)."""
    if not host:
        return False
    name = host.strip("[]").lower()
    if name == "localhost" or name.endswith(".localhost"):
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def session_token(host: str, token: str | None) -> str | None:
    """The token a server bound at ``host`` uses: ``token`` if given, else a new one on loopback.

    Returns ``None`` for a non-loopback host without a configured token (the server refuses to
    start then, see :func:`require_token`).

    Raises:
        QuestAccessError: ``token`` is not a string.
    """
    if token is not None and not isinstance(token, str):
        raise QuestAccessError(f"Quest token must be a string, got {type(token).__name__}")
    if token:
        return token
    return new_token() if is_loopback_host(host) else None


def require_token(host: str, token: str | None) -> str:
    """``token``, or a clear refusal to bind a non-loopback ``host`` without one."""
    if not token:
        raise QuestAccessError(
            f"Quest server: refusing to bind {host or 'all interfaces'!r} (not loopback) without a token; "
            "pass QuestConfig(token=...) (e.g. secrets.token_urlsafe()) or bind 127.0.0.1 and use adb reverse")
    return token


def token_matches(expected: str, given: object) -> bool:
    """Constant-time comparison of a presented token with the session's."""
    if not isinstance(given, str) or not given:
        return False
    return hmac.compare_digest(expected.encode("utf-8", "surrogatepass"), given.encode("utf-8", "surrogatepass"))


def query_token(target: str) -> str | None:
    """The ``token`` query parameter of a request target such as ``/ws?token=abc``; ``None`` when absent."""
    query = target.partition("?")[2]
    values = parse_qs(query, keep_blank_values=True).get(TOKEN_PARAM)
    return values[0] if values else None


def _host_port(authority: str, scheme: str) -> tuple[str, int] | None:
    """``(host, port)`` of ``host[:port]`` (IPv6 in brackets), the port defaulting by scheme."""
    try:
        parts = urlsplit(f"//{authority}")
        host, port = parts.hostname, parts.port
    except ValueError:
        return None
    if not host:
        return None
    return host.lower(), port if port is not None else _DEFAULT_PORTS[scheme]


def origin_refusal(origin: str | None, host_header: str | None, *, scheme: str, loopback: bool) -> str | None:
    """Why a handshake's ``Origin`` is not the page's own, or ``None`` when it is (or is absent).

    Args:
        origin: the ``Origin`` header, ``None`` when the client sent none.
        host_header: the ``Host`` header the client reached this server at.
        scheme: ``"http"`` or ``"https"``: how this server serves its page.
        loopback: the server is bound to a loopback interface.
    """
    if origin is None:
        return None
    if host_header is None:
        return "no Host header"
    here = _host_port(host_header, scheme)
    if here is None:
        return f"unparsable Host {host_header!r}"
    if loopback and not is_loopback_host(here[0]):
        return f"Host {host_header!r} is not a loopback name"
    try:
        parts = urlsplit(origin.strip())
    except ValueError:
        return f"unparsable Origin {origin!r}"
    if parts.scheme != scheme or parts.path not in ("", "/") or parts.query or parts.username:
        return f"Origin {origin!r} is not this page's ({scheme}://{host_header})"
    there = _host_port(parts.netloc, scheme)
    if there is None or there[1] != here[1]:
        return f"Origin {origin!r} is not this page's ({scheme}://{host_header})"
    same_host = there[0] == here[0] or (loopback and is_loopback_host(there[0]))
    return None if same_host else f"Origin {origin!r} is not this page's ({scheme}://{host_header})"
