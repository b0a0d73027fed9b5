"""Who may connect to a robot station, and privacy on the wire: ZeroMQ CURVE keys made from a shared token.

With a token, both ends derive two CURVE key pairs from it (:func:`link_keys`, scrypt):
the station's, whose secret half its sockets hold, and the operator's, which
:class:`TokenAuthenticator` (ZeroMQ's ZAP handler, RFC 27) is the only client key it
accepts. So a client without the token can neither complete the handshake (it cannot
know the station's public key, nor hold the operator's secret one) nor read a byte:
CURVE (RFC 26) encrypts and authenticates every frame, commands and streams alike,
and the token itself never travels. Without a token the sockets take no mechanism,
which :func:`check_bind` allows on loopback only.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import hmac
import threading
from collections import deque
from dataclasses import dataclass
from typing import Any

from typetele.station.errors import EndpointError
from typetele.station.transport import Endpoint

ZAP_ENDPOINT = "inproc://zeromq.zap.01"
ZAP_DOMAIN = b"typetele"
USERNAME = b"typetele"
MIN_TOKEN_CHARS = 8
KEY_SALT = b"typetele link v1 "  # + "station" / "operator": one key pair each
SCRYPT_COST = 2**14  # scrypt's N: about 30 ms per key on one core, against guessing a short token offline


@dataclass(frozen=True)
class LinkKeys:
    """The CURVE keys of a token: each a 40-character Z85 string (ZeroMQ's own encoding)."""

    station_public: bytes
    station_secret: bytes
    operator_public: bytes
    operator_secret: bytes


def _secret(token: str, role: bytes) -> bytes:
    import zmq.utils.z85 as z85

    raw = hashlib.scrypt(token.encode(), salt=KEY_SALT + role, n=SCRYPT_COST, r=8, p=1, dklen=32)
    return z85.encode(raw)


@functools.lru_cache(maxsize=8)
def link_keys(token: str) -> LinkKeys:
    """The station's and the operator's CURVE key pairs made from ``token`` (the same on every machine)."""
    import zmq

    station, operator = _secret(token, b"station"), _secret(token, b"operator")
    return LinkKeys(zmq.curve_public(station), station, zmq.curve_public(operator), operator)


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
    """Make ``sockets`` (before they bind) CURVE servers in the :data:`ZAP_DOMAIN` when there is a token."""
    if token is None:
        return
    keys = link_keys(token)
    for sock in sockets:
        sock.zap_domain = ZAP_DOMAIN
        sock.curve_server = True
        sock.curve_secretkey = keys.station_secret


def client_socket(sock: Any, token: str | None) -> None:
    """Give a client socket (before it connects) the token's CURVE keys: the station's public, the operator's."""
    if token is not None:
        keys = link_keys(token)
        sock.curve_serverkey = keys.station_public
        sock.curve_publickey = keys.operator_public
        sock.curve_secretkey = keys.operator_secret


class TokenAuthenticator:
    """A ZAP handler thread: accepts CURVE handshakes of the token's operator key, refuses the rest.

    Start it before the server sockets bind (libzmq refuses handshakes in a ZAP domain when
    no handler answers). ``refused`` counts refusals; ``refusals`` keeps the newest peer
    addresses.

    Args:
        context: the server sockets' ``zmq.Context``.
        token: the shared secret.
    """

    def __init__(self, context: Any, token: str) -> None:
        import zmq.utils.z85 as z85

        self.context = context
        self._operator_key = z85.decode(link_keys(token).operator_public)  # ZAP gives the key as 32 bytes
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
        ok = (mechanism == b"CURVE" and len(credentials) == 1
              and hmac.compare_digest(credentials[0], self._operator_key))
        if ok:
            self.accepted += 1
            return [b"1.0", request_id, b"200", b"OK", USERNAME, b""]
        self.refused += 1
        self.refusals.append(address.decode(errors="replace"))
        return [b"1.0", request_id, b"400", b"not the operator key of the token", b"", b""]
