"""The Ray Serve router's retry (service/ray_serve.py ``forward``) on its own: a replica lost
once costs a second try, lost past the retries a JSON 503 with Retry-After; the reply's own
status, headers and body pass through.  (The whole path, with a real replica killed, is
tests/service/test_ray_serve.py.)"""

from __future__ import annotations

import asyncio
import json

import pytest
from ray.exceptions import ActorDiedError

from wgpu_shade.service.ray_serve import RETRIES, forward

pytestmark = pytest.mark.ray


def _replica(losses: int):
    """A replica's call that is lost ``losses`` times, then answers; and the calls it got."""
    calls = []

    async def call(method, target, headers, body):
        calls.append((method, target, body))
        if len(calls) <= losses:
            raise ActorDiedError()
        return 201, [("content-type", "image/png"), ("x-a", "1"), ("x-a", "2"),
                     ("content-length", "999")], b"png"

    return call, calls


def test_a_lost_replica_is_tried_again_and_the_reply_passes_through():
    call, calls = _replica(RETRIES)
    r = asyncio.run(forward(call, "POST", "/render?format=png", [("host", "h")], b"{}"))
    assert len(calls) == RETRIES + 1 and calls[-1] == ("POST", "/render?format=png", b"{}")
    assert r.status_code == 201 and r.body == b"png"
    assert r.headers.getlist("x-a") == ["1", "2"] and r.headers["content-length"] == "3"


def test_lost_past_the_retries_is_a_503():
    call, calls = _replica(RETRIES + 1)
    r = asyncio.run(forward(call, "POST", "/render", [], b"{}"))
    assert len(calls) == RETRIES + 1
    assert r.status_code == 503 and int(r.headers["retry-after"]) > 0
    assert json.loads(r.body)["error"] == "unavailable"
