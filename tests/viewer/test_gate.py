"""The console's token gate on real loopback sockets: a real HTTP server and a real WebSocket server behind it."""

from __future__ import annotations

import asyncio
import http.client
import http.server
import socket
import threading
import time

import pytest

from typetele.viewer.gate import MAX_HEAD_BYTES, TokenGate


class _Hello(http.server.BaseHTTPRequestHandler):
    def do_GET(self) -> None:
        body = f"hello {self.path}".encode()
        self.send_response(200)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args: object) -> None:
        pass


@pytest.fixture
def backend():
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Hello)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield server.server_address[1]
    server.shutdown()
    server.server_close()


@pytest.fixture
def gate(backend):
    gate = TokenGate(backend, token="s3cret-token", head_timeout_s=0.5)
    gate.start()
    yield gate
    gate.stop()


def _get(gate: TokenGate, path: str, headers: dict[str, str] | None = None) -> http.client.HTTPResponse:
    conn = http.client.HTTPConnection("127.0.0.1", gate.port, timeout=5)
    conn.request("GET", path, headers=headers or {})
    response = conn.getresponse()
    response.body = response.read()  # type: ignore[attr-defined]
    conn.close()
    return response


def _raw(gate: TokenGate, data: bytes, *, wait_s: float = 5.0) -> bytes:
    with socket.create_connection(("127.0.0.1", gate.port), timeout=wait_s) as sock:
        sock.sendall(data)
        chunks = []
        while chunk := sock.recv(65536):
            chunks.append(chunk)
    return b"".join(chunks)


def test_the_link_with_the_token_gets_through_and_sets_the_cookie(gate):
    response = _get(gate, "/?token=s3cret-token")
    assert response.status == 200 and response.body == b"hello /?token=s3cret-token"  # type: ignore[attr-defined]
    cookie = response.getheader("Set-Cookie")
    assert cookie is not None and "typetele_console=s3cret-token" in cookie and "HttpOnly" in cookie
    again = _get(gate, "/assets/app.js", {"Cookie": "other=1; typetele_console=s3cret-token"})
    assert again.status == 200 and again.body == b"hello /assets/app.js"  # type: ignore[attr-defined]
    assert again.getheader("Set-Cookie") is None, "a cookie request gets no new cookie"
    assert gate.url == f"http://127.0.0.1:{gate.port}/?token=s3cret-token"


@pytest.mark.parametrize("path, headers, why", [
    ("/", {}, "no token"),
    ("/?token=guess", {}, "wrong token"),
    ("/", {"Cookie": "typetele_console=guess"}, "wrong token"),
    ("/", {"Cookie": "garbage;;;===="}, "no token"),
])
def test_no_token_or_a_wrong_one_is_refused(gate, path, headers, why):
    response = _get(gate, path, headers)
    assert response.status == 403 and b"token" in response.body  # type: ignore[attr-defined]
    assert gate.refused[why] == 1 and gate.admitted == 0


def test_another_host_name_is_refused_even_with_the_token(gate):
    """DNS rebinding: a page on evil.example that resolves to 127.0.0.1 sends its own Host."""
    response = _get(gate, "/?token=s3cret-token", {"Host": f"evil.example:{gate.port}"})
    assert response.status == 403 and gate.refused["wrong host"] == 1
    assert _get(gate, "/?token=s3cret-token", {"Host": f"localhost:{gate.port}"}).status == 200


def test_hostile_clients_get_an_answer_and_the_gate_goes_on(gate):
    assert _raw(gate, b"\x16\x03\x01 not http at all\r\n\r\n").startswith(b"HTTP/1.1 400")
    huge = b"GET / HTTP/1.1\r\nX-Pad: " + b"a" * (MAX_HEAD_BYTES + 100) + b"\r\n\r\n"
    assert _raw(gate, huge).startswith(b"HTTP/1.1 431")
    start = time.monotonic()
    assert _raw(gate, b"GET / HTTP/1.1\r\nHost: 127.0.0.1") == b"", "a client that never ends its head is dropped"
    assert time.monotonic() - start < 4.0
    assert gate.refused["bad request"] == 1 and gate.refused["head too large"] == 1 and gate.refused["timeout"] == 1
    assert _get(gate, "/?token=s3cret-token").status == 200, "still serving"


def test_a_dead_backend_is_a_502_not_a_hang():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        free = probe.getsockname()[1]
    gate = TokenGate(free, token="t")
    gate.start()
    try:
        assert _get(gate, "/?token=t").status == 502
    finally:
        gate.stop()


def test_a_port_in_use_is_a_clear_error(backend):
    from typetele.viewer.gate import GateError

    with pytest.raises(GateError, match="--console-port"):
        TokenGate(backend, port=backend).start()


def test_a_websocket_passes_with_the_cookie_and_not_without():
    """The page's WebSocket has no query string; the cookie from the first answer lets it through."""
    from websockets.asyncio.server import serve
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    ready, stop, port = threading.Event(), threading.Event(), []

    async def echo(websocket):
        async for message in websocket:
            await websocket.send(f"echo {message}")

    async def main():
        async with serve(echo, "127.0.0.1", 0) as server:
            port.append(server.sockets[0].getsockname()[1])
            ready.set()
            while not stop.is_set():
                await asyncio.sleep(0.05)

    thread = threading.Thread(target=lambda: asyncio.run(main()), daemon=True)
    thread.start()
    assert ready.wait(5)
    gate = TokenGate(port[0], token="tok")
    gate.start()
    try:
        url = f"ws://127.0.0.1:{gate.port}/"
        with connect(url, additional_headers={"Cookie": "typetele_console=tok"}) as ws:
            for k in range(3):
                ws.send(f"frame {k}")
                assert ws.recv(timeout=5) == f"echo frame {k}"
        with pytest.raises(InvalidStatus) as info:
            connect(url)
        assert info.value.response.status_code == 403
    finally:
        gate.stop()
        stop.set()
        thread.join(5)
