"""Who may use the service (Jupyter's habit): a server bound to a loopback address is open, as
before; bound to any other address it needs a bearer token, ``serve --token`` or
``WGPU_SHADE_TOKEN``, or a random one that ``serve`` makes and prints, unless ``--no-auth`` is
given.  A token given on loopback turns the check on there too.  With a token, every path but
the probes (``/healthz``, ``/readyz``) and the explorer's static page (``/``) answers 401
without ``Authorization: Bearer <token>``;
the comparison takes the same time whatever the token sent (digests, ``hmac.compare_digest``)."""

from __future__ import annotations

import hashlib
import hmac
import ipaddress
import json
import secrets
import socket
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

TOKEN_ENV = "WGPU_SHADE_TOKEN"
OPEN_PATHS = frozenset({"/healthz", "/readyz"})  # probes: they render nothing and cost nothing
# the explorer's page (static HTML, no data): its requests carry the token (explorer.py)
OPEN_PATHS = OPEN_PATHS | {"/"}
TOKEN_BYTES = 32  # of a token serve makes (secrets.token_urlsafe: 43 characters)

Scope = MutableMapping[str, Any]
ASGIApp = Callable[[Scope, Callable, Callable], Awaitable[None]]


def is_loopback(host: str) -> bool:
    """Whether every address ``host`` binds to is a loopback one (127.0.0.0/8, ::1).  The
    wildcards (0.0.0.0, ::, "") and names that do not resolve are not."""
    host = host.strip()
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    if not host:
        return False
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        pass
    try:  # a name: only ever resolved, never connected to
        infos = socket.getaddrinfo(host, None, proto=socket.IPPROTO_TCP)
    except (OSError, UnicodeError):
        return False
    addresses = {info[4][0].split("%")[0] for info in infos}
    return bool(addresses) and all(ipaddress.ip_address(a).is_loopback for a in addresses)


def required_token(host: str, token: str | None, no_auth: bool) -> str | None:
    """The token a server bound to ``host`` requires, or None when it is open: ``token`` when
    given (on any address), none on loopback, else a new random one; ``no_auth``: none."""
    if no_auth:
        if token:
            raise ValueError("give a token (--token, WGPU_SHADE_TOKEN) or --no-auth, not both")
        return None
    if token:
        return token
    return None if is_loopback(host) else secrets.token_urlsafe(TOKEN_BYTES)


def _digest(value: bytes) -> bytes:
    return hashlib.sha256(value).digest()


class BearerAuth:
    """ASGI middleware: 401 ``{"error": "unauthorized", ...}`` for a request without the token
    (``on_refused(path)`` is told of each), except on :data:`OPEN_PATHS`."""

    def __init__(self, app: ASGIApp, token: str,
                 on_refused: Callable[[str], None] | None = None) -> None:
        self.app = app
        self._want = _digest(token.encode())
        self._on_refused = on_refused

    def allowed(self, scope: Scope) -> bool:
        if scope.get("path") in OPEN_PATHS:
            return True
        header = b""
        for name, value in scope.get("headers", ()):
            if name.lower() == b"authorization":
                header = value
                break
        scheme, _, sent = header.partition(b" ")
        # compared whatever the scheme, so that a wrong scheme takes as long as a wrong token
        same = hmac.compare_digest(_digest(sent.strip()), self._want)
        return same and scheme.lower() == b"bearer"

    async def __call__(self, scope: Scope, receive: Callable, send: Callable) -> None:
        if scope["type"] != "http" or self.allowed(scope):
            await self.app(scope, receive, send)
            return
        if self._on_refused is not None:
            self._on_refused(scope.get("path", ""))
        body = json.dumps({"error": "unauthorized", "detail": (
            "this server needs a token: send the header 'Authorization: Bearer <token>' with "
            "the token of wgpu-shade serve --token or WGPU_SHADE_TOKEN")}).encode()
        await send({"type": "http.response.start", "status": 401, "headers": [
            (b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
            (b"www-authenticate", b"Bearer")]})
        await send({"type": "http.response.body", "body": body})
