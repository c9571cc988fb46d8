"""The service's HTTP surface against real ``wgpu-shade serve`` processes on 127.0.0.1: a client
that goes away during its upload (issue 13, item 7), the OpenAPI document against what the
service takes and the shape of every error reply (item 8), and the bearer token (item 14)."""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from wgpu_shade.service import ServiceConfig
from wgpu_shade.service.auth import TOKEN_ENV, is_loopback, required_token

from ..conftest import ADAPTER

SMALL = {"render": {"width": 16, "height": 16},
         "lights": [{"position": [1, 1, 2, 0]}],
         "meshes": [{"primitive": "sphere", "subdivisions": 1}]}
ROOT = Path(__file__).parents[2]


@dataclass
class Served:
    url: str
    host: str
    port: int
    log: Path

    def client(self, **kw) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=kw.pop("timeout", 60), **kw)

    def log_text(self) -> str:
        return self.log.read_text()


@contextmanager
def cli_server(tmp_path: Path, *args: str, env: dict[str, str] | None = None,
               ) -> Iterator[Served]:
    """``wgpu-shade serve`` in a subprocess on 127.0.0.1 (a free port), its output in a file."""
    log_path = tmp_path / f"server-{time.monotonic_ns()}.log"
    log = log_path.open("w+")
    full_env = {**os.environ, "WGPU_SHADE_ADAPTER": ADAPTER,
                "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT),
                                                            os.environ.get("PYTHONPATH")]))}
    full_env.pop(TOKEN_ENV, None)
    full_env.update(env or {})
    proc = subprocess.Popen([sys.executable, "-m", "wgpu_shade.cli", "serve", "--host",
                             "127.0.0.1", "--port", "0", "--no-access-log", *args],
                            stdout=log, stderr=log, env=full_env)
    try:
        deadline = time.monotonic() + 60
        while not (m := re.search(r"running on http://(127\.0\.0\.1):(\d+)", log_path.read_text())):
            assert proc.poll() is None, log_path.read_text()
            assert time.monotonic() < deadline, "server did not start"
            time.sleep(0.05)
        served = Served(f"http://{m[1]}:{m[2]}", m[1], int(m[2]), log_path)
        deadline = time.monotonic() + 60
        while True:
            try:
                if httpx.get(served.url + "/readyz", timeout=5).status_code == 200:
                    break
            except httpx.TransportError:  # --workers N: the port is bound before they start
                pass
            assert time.monotonic() < deadline, "server never became ready"
            time.sleep(0.05)
        yield served
    finally:
        proc.terminate()
        proc.wait(30)
        log.close()


def failures(c: httpx.Client, **headers: str) -> dict[str, float]:
    text = c.get("/metrics", headers=headers).text
    return {m[1]: float(m[2]) for m in re.finditer(
        r'^wgpu_shade_failures_total\{kind="(\w+)"\} (\S+)$', text, re.M)}


# -- item 7: a client that goes away during its upload ------------------------------------------

def _send_part_and_close(host: str, port: int, content_type: str) -> None:
    """The issue's request: Content-Length 405, 50 bytes of it sent, then the socket closed."""
    with socket.create_connection((host, port), timeout=10) as s:
        s.sendall(b"POST /render HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Wgpu-Shade: 1\r\n"
                  + f"Content-Type: {content_type}\r\n".encode()
                  + b"Content-Length: 405\r\n\r\n" + b'{"render": {"width": 16, ' + b" " * 25)
        time.sleep(0.2)


def test_disconnect_during_upload_is_cancelled_without_traceback(tmp_path):
    with cli_server(tmp_path) as srv, srv.client() as c:
        for n, ctype in enumerate(["application/json",
                                   "multipart/form-data; boundary=xyz"], start=1):
            _send_part_and_close(srv.host, srv.port, ctype)
            deadline = time.monotonic() + 10
            while sum(failures(c).values()) < n:
                assert time.monotonic() < deadline, failures(c)
                time.sleep(0.02)
            counts = failures(c)
            assert counts["cancelled"] == n and counts["internal_error"] == 0, counts
        assert c.post("/render", json=SMALL).status_code == 200  # still serving
        log = srv.log_text()
    assert "Traceback" not in log and "ClientDisconnect" not in log, log


# -- item 8: the OpenAPI document and error replies -----------------------------------------------

def test_openapi_describes_what_the_service_takes(tmp_path):
    with cli_server(tmp_path, "--max-lights", "5", "--max-triangles", "1000") as srv, \
            srv.client() as c:
        spec = c.get("/openapi.json").json()
        schemas = spec["components"]["schemas"]
        scene = schemas["Scene"]
        assert "base_dir" not in scene["properties"] and scene["additionalProperties"] is False
        r = c.post("/render", json={"base_dir": None, **SMALL})
        assert r.status_code == 422 and "base_dir" in r.json()["detail"], r.text
        # a JSON body names no files: meshes take no "file", materials no texture file
        assert "file" not in schemas["Mesh"]["properties"]
        assert schemas["Mesh"]["additionalProperties"] is False
        assert c.post("/render", json={"meshes": [{"primitive": "cube", "file": None}]}
                      ).status_code == 422
        for key in ("diffuse_texture", "alpha_texture"):
            assert schemas["Material"]["properties"][key] == {"type": "null", "default": None}
        # the configured limits, as the document states them
        assert scene["properties"]["lights"]["maxItems"] == 5
        faces = schemas["Mesh"]["properties"]["faces"]["anyOf"][0]
        assert faces["type"] == "array" and faces["maxItems"] == 1000
        camera_fovy = schemas["Camera"]["properties"]["fovy"]
        assert camera_fovy["maximum"] <= 1e9 and camera_fovy["minimum"] >= -1e9  # max_abs_number
        r = c.post("/render", json={**SMALL, "lights": SMALL["lights"] * 6})
        assert r.status_code == 422 and r.json()["limit"] == "max_lights"
        op = spec["paths"]["/render"]["post"]
        assert "max_lights = 5" in op["description"]
        # every error reply is the Error schema
        error = schemas["Error"]
        assert error["required"] == ["error", "detail"]
        for status in ("400", "413", "422", "500", "503", "504"):
            content = op["responses"][status]["content"]["application/json"]
            assert content["schema"] == {"$ref": "#/components/schemas/Error"}, status
        assert "HTTPValidationError" not in schemas


def test_every_error_reply_is_error_and_detail(tmp_path):
    with cli_server(tmp_path) as srv, srv.client() as c:
        r = c.post("/render", json=SMALL, params={"format": "tiff"})
        assert r.status_code == 422, r.text
        body = r.json()
        assert set(body) == {"error", "detail"} and body["error"] == "invalid_request", body
        assert "format" in body["detail"] and "'tiff'" in body["detail"]
        assert all(f in body["detail"] for f in ("png", "png16", "hdr", "depth"))
        assert failures(c)["invalid_request"] == 1
        r = c.get("/nowhere")
        assert r.status_code == 404 and r.json() == {"error": "not_found", "detail": "Not Found"}
        r = c.delete("/render")
        assert r.status_code == 405 and r.json()["error"] == "method_not_allowed"
        assert r.headers["allow"] == "POST"


# -- item 14: who may render --------------------------------------------------------------------

def test_loopback_or_not():
    for host in ("127.0.0.1", "127.0.0.2", "127.255.255.254", "::1", "localhost",
                 "[::1]"):
        assert is_loopback(host), host
    for host in ("0.0.0.0", "::", "", "192.168.1.7", "10.0.0.1", "2001:db8::1",
                 "no-such-host.invalid"):
        assert not is_loopback(host), host


def test_the_token_a_bound_host_requires():
    # loopback: open as today, unless a token is given
    assert required_token("127.0.0.1", None, no_auth=False) is None
    assert required_token("::1", "", no_auth=False) is None
    assert required_token("127.0.0.1", "s3cret", no_auth=False) == "s3cret"
    # not loopback: the given token, or a new random one (Jupyter's habit); --no-auth: open
    assert required_token("0.0.0.0", "s3cret", no_auth=False) == "s3cret"
    made = {required_token(h, None, no_auth=False) for h in ("0.0.0.0", "::", "10.1.2.3")}
    assert len(made) == 3 and all(t and len(t) >= 32 for t in made)
    assert required_token("0.0.0.0", None, no_auth=True) is None
    assert required_token("192.168.1.7", "", no_auth=True) is None
    with pytest.raises(ValueError, match="--no-auth"):
        required_token("0.0.0.0", "s3cret", no_auth=True)


def _check_auth(srv: Served, token: str) -> None:
    good = {"Authorization": f"Bearer {token}"}
    with srv.client() as c:
        assert c.get("/healthz").json() == {"status": "ok"}  # open
        # a probe: open without the token (503, not 401, while a second worker still warms up)
        assert c.get("/readyz").status_code in (200, 503)
        for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": token},
                        {"Authorization": f"Basic {token}"},
                        {"Authorization": f"Bearer {token}x"}):
            r = c.post("/render", json=SMALL, headers=headers)
            assert r.status_code == 401, (headers, r.text)
            assert r.json()["error"] == "unauthorized" and token not in r.text
            assert r.headers["www-authenticate"] == "Bearer"
            assert c.get("/metrics", headers=headers).status_code == 401
            assert c.get("/openapi.json", headers=headers).status_code == 401
        r = c.post("/render", json=SMALL, headers=good)
        assert r.status_code == 200 and r.headers["content-type"] == "image/png"
        assert c.post("/render", json=SMALL,
                      headers={"authorization": f"bearer {token}"}).status_code == 200
        m = failures(c, **good)
        assert m["unauthorized"] == 5, m
        spec = c.get("/openapi.json", headers=good).json()
        assert spec["components"]["securitySchemes"] == {
            "bearer": {"type": "http", "scheme": "bearer"}}
        assert spec["paths"]["/render"]["post"]["security"] == [{"bearer": []}]
        assert "401" in spec["paths"]["/render"]["post"]["responses"]
        assert "security" not in spec["paths"]["/healthz"]["get"]
    assert token not in srv.log_text()


def test_token_by_flag_or_environment(tmp_path):
    """A token forces auth on, on loopback too: what a non-loopback bind gets."""
    with cli_server(tmp_path, "--token", "flag-token-0123456789") as srv:
        _check_auth(srv, "flag-token-0123456789")
    with cli_server(tmp_path, env={TOKEN_ENV: "env-token-0123456789"}) as srv:
        _check_auth(srv, "env-token-0123456789")
    with cli_server(tmp_path, "--workers", "2", "--token", "two-workers-0123456789") as srv:
        _check_auth(srv, "two-workers-0123456789")


def test_loopback_stays_open(tmp_path):
    with cli_server(tmp_path) as srv, srv.client() as c:
        assert c.post("/render", json=SMALL).status_code == 200
        assert c.get("/metrics").status_code == 200
        assert "securitySchemes" not in c.get("/openapi.json").json()["components"]
    # --no-auth beats the environment's token
    with cli_server(tmp_path, "--no-auth", env={TOKEN_ENV: "env-token-0123456789"}) as srv, \
            srv.client() as c:
        assert c.post("/render", json=SMALL).status_code == 200


def test_token_and_no_auth_conflict(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-m", "wgpu_shade.cli", "serve", "--host", "127.0.0.1",
                        "--port", "0", "--token", "abc", "--no-auth"], env=env,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--no-auth" in r.stderr, r.stderr


@contextmanager
def thread_server(app) -> Iterator[str]:
    """``app`` served by uvicorn in a thread of this process, on 127.0.0.1."""
    import threading

    import uvicorn

    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        deadline = time.monotonic() + 60
        while not server.started:
            assert thread.is_alive() and time.monotonic() < deadline, "server did not start"
            time.sleep(0.02)
        yield f"http://127.0.0.1:{server.servers[0].sockets[0].getsockname()[1]}"
    finally:
        server.should_exit = True
        thread.join(30)


def test_non_loopback_bind_gets_a_token(monkeypatch, capsys):
    """What ``serve --host 0.0.0.0`` does, without binding it: the app it would hand uvicorn
    needs the token that serve prints; that app is then served here on 127.0.0.1."""
    from wgpu_shade.service import server

    made: dict = {}
    monkeypatch.delenv(TOKEN_ENV, raising=False)
    monkeypatch.setattr(server, "_run", lambda app, kw: made.update(app=app, kw=kw))
    server.serve("0.0.0.0", 0, config=ServiceConfig(), renderer_factory=lambda: None)
    token = made["app"].state.token
    assert token and made["kw"]["host"] == "0.0.0.0"
    assert f"Authorization: Bearer {token}" in capsys.readouterr().err
    with thread_server(made["app"]) as url, httpx.Client(base_url=url) as c:
        assert c.get("/healthz").status_code == 200
        assert c.get("/metrics").status_code == 401
        assert c.post("/render", json=SMALL).status_code == 401
        assert c.get("/metrics", headers={"Authorization": f"Bearer {token}"}).status_code == 200
    made.clear()  # a token given: that one, not printed
    server.serve("::", 0, config=ServiceConfig(), token="given-0123456789",
                 renderer_factory=lambda: None)
    assert made["app"].state.token == "given-0123456789"
    assert "given-0123456789" not in capsys.readouterr().err
    made.clear()  # --no-auth: open, with a warning
    server.serve("0.0.0.0", 0, config=ServiceConfig(), no_auth=True, renderer_factory=lambda: None)
    assert made["app"].state.token is None
    with thread_server(made["app"]) as url, httpx.Client(base_url=url) as c:
        assert c.get("/metrics").status_code == 200
    made.clear()  # loopback: open
    server.serve("127.0.0.1", 0, config=ServiceConfig(), renderer_factory=lambda: None)
    assert made["app"].state.token is None
