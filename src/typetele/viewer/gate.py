"""A token gate in front of a loopback web server (the console's viser server has no auth hook).

The gate listens on its own port and lets a connection through to the backend only
when the first request on it carries the session's token: ``?token=...`` in the URL
(the link the session prints) or the cookie the gate sets on that first answer (the
page's WebSocket and later requests carry it; the WebSocket URL has no query).
Everything else gets ``403`` and is closed. The ``Host`` header must name the
loopback address and the gate's port, so a page on another site cannot reach the
console through DNS rebinding. Bytes are forwarded unchanged in both directions,
WebSocket frames included; only the backend's first response head gains a
``Set-Cookie`` line when the token came in the URL.

Hostile clients: a request head over :data:`MAX_HEAD_BYTES` gets ``431``, one that
is not HTTP gets ``400``, and a client that sends nothing whole within
``head_timeout_s`` is dropped; each is counted in :attr:`TokenGate.refused`.
"""

from __future__ import annotations

import asyncio
import hmac
import secrets
import threading
from collections import Counter
from http.cookies import CookieError, SimpleCookie
from urllib.parse import parse_qs, urlsplit

from typetele.errors import TypeteleError

MAX_HEAD_BYTES = 16_384
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")


class GateError(TypeteleError):
    """The gate could not listen, or its backend is unreachable."""


def new_token() -> str:
    """A fresh URL-safe token (128 bits)."""
    return secrets.token_urlsafe(16)


def _response(status: int, reason: str, body: str) -> bytes:
    data = body.encode()
    head = (f"HTTP/1.1 {status} {reason}\r\nContent-Type: text/plain; charset=utf-8\r\n"
            f"Content-Length: {len(data)}\r\nConnection: close\r\nCache-Control: no-store\r\n\r\n")
    return head.encode() + data


class TokenGate:
    """Forwards authorised connections from ``host:port`` to ``backend_host:backend_port``; see the module docstring.

    Args:
        backend_port: the loopback port of the server behind the gate.
        token: the session's token (default: a fresh one).
        host: interface to listen on (loopback by default).
        port: port to listen on; 0 picks a free one (see :attr:`port` after :meth:`start`).
        head_timeout_s: how long a client may take to send its first request head, s.
    """

    def __init__(self, backend_port: int, *, token: str | None = None, host: str = "127.0.0.1", port: int = 0,
                 backend_host: str = "127.0.0.1", head_timeout_s: float = 10.0) -> None:
        self.backend = (backend_host, backend_port)
        self.token = token or new_token()
        self.host, self.requested_port = host, port
        self.head_timeout_s = head_timeout_s
        self.port: int | None = None
        self.cookie_name = "typetele_console"
        self.refused: Counter[str] = Counter()
        self.admitted = 0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._open: set[asyncio.StreamWriter] = set()
        self._tasks: set[asyncio.Task[None]] = set()

    @property
    def url(self) -> str:
        """The link to open: the gate's address with the token."""
        return f"http://{self.host}:{self.port}/?token={self.token}"

    # ------------------------------------------------------------------ lifecycle
    def start(self, timeout_s: float = 5.0) -> None:
        """Listen; returns once the port is bound (:attr:`port` is set)."""
        if self._thread is not None:
            return
        self._thread = threading.Thread(target=self._run, name="typetele-console-gate", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout_s) or self._error is not None:
            self.stop()
            raise GateError(f"the console cannot listen on {self.host}:{self.requested_port}: "
                            f"{self._error or 'timed out'}; pick another port with --console-port")

    def stop(self, timeout_s: float = 2.0) -> None:
        loop, stop = self._loop, self._stop
        if loop is not None and stop is not None and loop.is_running():
            loop.call_soon_threadsafe(stop.set)
        if self._thread is not None:
            self._thread.join(timeout_s)
            self._thread = None

    def _run(self) -> None:
        try:
            asyncio.run(self._serve())
        except BaseException as exc:  # reported by start()
            self._error = exc
            self._ready.set()

    async def _serve(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        server = await asyncio.start_server(self._client, self.host, self.requested_port, limit=MAX_HEAD_BYTES * 2)
        self.port = server.sockets[0].getsockname()[1]
        self._ready.set()
        async with server:
            await self._stop.wait()
            server.close()
            for writer in list(self._open):  # end open connections so their tasks finish, not get cancelled
                writer.close()
            if self._tasks:
                await asyncio.wait(list(self._tasks), timeout=1.0)

    # ------------------------------------------------------------------ one client
    def authorise(self, head: bytes) -> tuple[bool, str, bool]:
        """Check one request head: ``(allowed, why not, token came in the URL)``."""
        try:
            text = head.decode("latin-1")
            request_line, *header_lines = text.split("\r\n")
            method, target, version = request_line.split(" ")
        except ValueError:
            return False, "bad request", False
        if not version.startswith("HTTP/") or not method.isalpha():
            return False, "bad request", False
        headers: dict[str, str] = {}
        for line in header_lines:
            if ":" in line:
                name, _, value = line.partition(":")
                headers[name.strip().lower()] = value.strip()
        allowed_hosts = {f"{name}:{self.port}" for name in (*LOOPBACK_NAMES, self.host)}
        if headers.get("host", "").lower() not in allowed_hosts:
            return False, "wrong host", False
        query = parse_qs(urlsplit(target).query).get("token", [])
        if query and hmac.compare_digest(query[0].encode(), self.token.encode()):
            return True, "", True
        cookie_value = None
        if "cookie" in headers:
            try:
                jar = SimpleCookie(headers["cookie"])
            except CookieError:
                jar = SimpleCookie()
            morsel = jar.get(self.cookie_name)
            cookie_value = morsel.value if morsel is not None else None
        if cookie_value is not None and hmac.compare_digest(cookie_value.encode(), self.token.encode()):
            return True, "", False
        return False, "no token" if not query and cookie_value is None else "wrong token", False

    async def _read_head(self, reader: asyncio.StreamReader) -> bytes | str:
        try:
            return await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), self.head_timeout_s)
        except asyncio.LimitOverrunError:
            return "head too large"
        except asyncio.IncompleteReadError as exc:
            return "head too large" if len(exc.partial) >= MAX_HEAD_BYTES else "closed early"
        except TimeoutError:
            return "timeout"

    async def _client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        if task is not None:
            self._tasks.add(task)
        self._open.add(writer)
        try:
            head = await self._read_head(reader)
            if isinstance(head, bytes) and len(head) > MAX_HEAD_BYTES:
                head = "head too large"
            if isinstance(head, str):
                self.refused[head] += 1
                if head == "head too large":
                    writer.write(_response(431, "Request Header Fields Too Large", "request head too large\n"))
                return
            allowed, why, from_url = self.authorise(head)
            if not allowed:
                self.refused[why] += 1
                if why == "bad request":
                    writer.write(_response(400, "Bad Request", "not an HTTP request\n"))
                else:
                    writer.write(_response(403, "Forbidden", "this console needs the link with its token, as the "
                                                            "session printed it\n"))
                return
            self.admitted += 1
            await self._forward(head, reader, writer, set_cookie=from_url)
        except (ConnectionError, OSError):
            pass
        finally:
            self._open.discard(writer)
            try:
                await writer.drain()
                writer.close()
                await writer.wait_closed()
            except (ConnectionError, OSError):
                pass
            if task is not None:
                self._tasks.discard(task)

    async def _forward(self, head: bytes, reader: asyncio.StreamReader, writer: asyncio.StreamWriter, *,
                       set_cookie: bool) -> None:
        try:
            up_reader, up_writer = await asyncio.open_connection(*self.backend)
        except OSError:
            writer.write(_response(502, "Bad Gateway", "the console's server is not running\n"))
            return
        self._open.add(up_writer)
        up_writer.write(head)
        cookie = (f"Set-Cookie: {self.cookie_name}={self.token}; Path=/; HttpOnly; SameSite=Strict\r\n"
                  .encode() if set_cookie else None)

        async def downstream() -> None:
            if cookie is not None:
                first = await up_reader.readuntil(b"\r\n\r\n")
                writer.write(first[:-2] + cookie + b"\r\n")
            while data := await up_reader.read(65536):
                writer.write(data)
                await writer.drain()

        async def upstream() -> None:
            while data := await reader.read(65536):
                up_writer.write(data)
                await up_writer.drain()

        tasks = [asyncio.ensure_future(downstream()), asyncio.ensure_future(upstream())]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        except (ConnectionError, OSError, asyncio.IncompleteReadError):
            pass
        finally:
            for task in tasks:
                task.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)
            self._open.discard(up_writer)
            up_writer.close()
