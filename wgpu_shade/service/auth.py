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
HOSTS_ENV = "WGPU_SHADE_ALLOWED_HOSTS"  # the Host names an open server answers (serve sets it)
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


CSRF_HEADER = "X-Wgpu-Shade"  # the client and the explorer send it: a browser page of another
# origin cannot without a CORS preflight, which this server never grants
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
_GUARDED = ("POST",)  # the one state-changing method a "simple" cross-origin request has


def _header(scope: Scope, name: bytes) -> str:
    for key, value in scope.get("headers", ()):
        if key.lower() == name:
            return value.decode("latin-1")
    return ""


def _host_name(host: str) -> str:
    """A Host header's name, its port cut (``[::1]:8000`` -> ``::1``)."""
    host = host.strip().lower()
    if host.startswith("["):
        return host[1:host.find("]")] if "]" in host else host
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


def _loopback_literal(name: str) -> bool:
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def refusal(scope: Scope, allowed_hosts: tuple[str, ...] | None) -> tuple[int, str] | None:
    """Why an open server (no token) refuses a request, or None: a Host that is not its own
    (a DNS-rebinding page names its own domain, resolved to 127.0.0.1), or a state-changing
    request a page of another origin could send without a preflight ("simple" requests:
    text/plain, form posts; JSON and a custom header need one)."""
    if allowed_hosts is not None:
        name = _host_name(_header(scope, b"host"))
        if name not in allowed_hosts and not _loopback_literal(name):
            return 421, (f"Host {name!r} is not this server's (a server on loopback answers "
                         f"{', '.join(allowed_hosts)} only)")
    if scope.get("method") in _GUARDED:
        kind = _header(scope, b"content-type").split(";")[0].strip().lower()
        if kind != "application/json" and _header(scope, CSRF_HEADER.lower().encode()) != "1":
            return 415, (f"send the body as Content-Type: application/json, or add the header "
                         f"'{CSRF_HEADER}: 1' (multipart uploads): a page of another site "
                         f"cannot, so it cannot drive this server (got {kind or 'no type'!r})")
    return None


class SameOrigin:
    """ASGI middleware of an open server (no token): :func:`refusal` as an error reply."""

    def __init__(self, app: ASGIApp, allowed_hosts: tuple[str, ...] | None = None) -> None:
        self.app, self.allowed_hosts = app, allowed_hosts

    async def __call__(self, scope: Scope, receive: Callable, send: Callable) -> None:
        why = refusal(scope, self.allowed_hosts) if scope["type"] == "http" else None
        if why is None:
            await self.app(scope, receive, send)
            return
        status, detail = why
        body = json.dumps({"error": "invalid_request", "detail": detail}).encode()
        await send({"type": "http.response.start", "status": status, "headers": [
            (b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})
