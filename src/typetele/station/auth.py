"""Who may connect to a robot station: a shared token, checked by ZeroMQ's own handshake (ZAP, RFC 27).

With a token, the station's sockets take the PLAIN mechanism and :class:`TokenAuthenticator`
answers ZeroMQ's authentication requests: a client whose password is not the token
never completes the handshake, so it can neither command the robot nor read its
streams. Without a token the sockets take no mechanism, which :func:`check_bind` allows
on loopback only. PLAIN authenticates but does not encrypt: off a trusted network, run
the link through an encrypted tunnel (SSH, WireGuard).
"""

from __future__ import annotations

import contextlib
import hmac
import threading
from collections import deque
from typing import Any

from typetele.station.errors import EndpointError
from typetele.station.transport import Endpoint

ZAP_ENDPOINT = "inproc://zeromq.zap.01"
ZAP_DOMAIN = b"typetele"
USERNAME = b"typetele"
MIN_TOKEN_CHARS = 8


def check_token(token: str | None) -> str | None:
    """``None`` or a usable token (printable ASCII, at least :data:`MIN_TOKEN_CHARS` characters)."""
    if token is None:
        return None
    if len(token) < MIN_TOKEN_CHARS or not token.isascii() or not token.isprintable() or " " in token:
        raise EndpointError(f"a link token must be at least {MIN_TOKEN_CHARS} printable ASCII characters without "
                            f"spaces (got {len(token)} characters); make one with: python -c "
                            "'import secrets; print(secrets.token_urlsafe(24))'")
    return token


def check_bind(endpoint: Endpoint, token: str | None) -> None:
    """Refuse to listen beyond loopback without a token."""
    if token is None and not endpoint.loopback:
        raise EndpointError(f"refusing to bind {endpoint.url()} without authentication: off loopback the robot "
                            "station needs --token TOKEN (or TYPETELE_LINK_TOKEN), and the operator the same token")


def server_sockets(sockets: list[Any], token: str | None) -> None:
    """Make ``sockets`` (before they bind) PLAIN servers in the :data:`ZAP_DOMAIN` when there is a token."""
    if token is None:
        return
    for sock in sockets:
        sock.zap_domain = ZAP_DOMAIN
        sock.plain_server = True


def client_socket(sock: Any, token: str | None) -> None:
    """Give a client socket (before it connects) the token's PLAIN credentials."""
    if token is not None:
        sock.plain_username = USERNAME
        sock.plain_password = token.encode()


class TokenAuthenticator:
    """A ZAP handler thread: accepts PLAIN handshakes whose password is the token, refuses the rest.

    Start it before the server sockets bind (libzmq refuses PLAIN handshakes when no
    handler answers). ``refused`` counts refusals; ``refusals`` keeps the newest peer
    addresses.

    Args:
        context: the server sockets' ``zmq.Context``.
        token: the shared secret.
    """

    def __init__(self, context: Any, token: str) -> None:
        self.context = context
        self._token = token.encode()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self.accepted = 0
        self.refused = 0
        self.refusals: deque[str] = deque(maxlen=16)

    def start(self) -> TokenAuthenticator:
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="station-zap", daemon=True)
        self._thread.start()
        self._ready.wait(5.0)
        if self._error is not None:
            raise EndpointError(f"cannot start the link's authentication handler: {self._error}")
        return self

    def stop(self, timeout: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    def _run(self) -> None:
        import zmq

        try:
            sock = self.context.socket(zmq.REP)
            sock.linger = 0
            sock.bind(ZAP_ENDPOINT)
        except Exception as exc:  # reported by start()
            self._error = exc
            self._ready.set()
            return
        self._ready.set()
        try:
            while not self._stop.is_set():
                if not sock.poll(50):
                    continue
                request = sock.recv_multipart()
                sock.send_multipart(self._answer(request))
        except zmq.ZMQError:  # the context was terminated under us: the station is closing
            pass
        finally:
            with contextlib.suppress(Exception):
                sock.close(0)

    def _answer(self, request: list[bytes]) -> list[bytes]:
        """ZAP reply frames: version, request id, status code, status text, user id, metadata."""
        if len(request) < 6 or request[0] != b"1.0":
            return [b"1.0", request[1] if len(request) > 1 else b"", b"500", b"bad ZAP request", b"", b""]
        request_id, address, mechanism, credentials = request[1], request[3], request[5], request[6:]
        ok = (mechanism == b"PLAIN" and len(credentials) == 2 and credentials[0] == USERNAME
              and hmac.compare_digest(credentials[1], self._token))
        if ok:
            self.accepted += 1
            return [b"1.0", request_id, b"200", b"OK", USERNAME, b""]
        self.refused += 1
        self.refusals.append(address.decode(errors="replace"))
        return [b"1.0", request_id, b"400", b"wrong token", b"", b""]
