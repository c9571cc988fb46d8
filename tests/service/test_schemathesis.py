"""schemathesis against a real ``wgpu-shade serve`` on 127.0.0.1, on the JSON body (issue 13,
item 11): every reply is checked against the service's own OpenAPI document (status codes,
content types, the Error schema, headers) and none is a 5xx.

Two bounded runs, 300 cases in all:

* 240 valid scenes from a Hypothesis strategy (cameras, every shading and specular model, MSAA,
  profiles, colour modes, lights of every kind, materials, primitives and inline meshes, fog,
  transparency), sent through schemathesis's ``Case`` and validated by all of its checks, the
  "valid data is accepted" one included: at least 95 % of them must render.
* 60 cases that schemathesis generates itself from the document, positive and negative, with
  every check but "valid data is accepted": the Scene schema cannot state all of the scene's
  rules (ranges such as spot_cutoff in [0, 90] or 180, pairs of fields, width * height), so a
  schema-valid body may still be a 422, which is documented.

The server runs with small limits, which the document states, so schemathesis's own bodies stay
cheap to render."""

from __future__ import annotations

import time
from collections import Counter

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis import GenerationMode
from schemathesis.specs.openapi.checks import positive_data_acceptance

from wgpu_shade import Scene

from .test_http import cli_server

VALID_CASES, SCHEMA_CASES, AUTH_CASES = 240, 60, 20  # 320 cases: under a minute
LIMITS = ("--max-pixels", str(48 * 48), "--max-lights", "8", "--max-meshes", "4",
          "--max-triangles", "20000", "--max-vertices", "20000", "--render-timeout-s", "20",
          "--queue-size", "4")


def floats(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False).map(lambda x: round(x, 4))


def vec(n: int, lo: float, hi: float) -> st.SearchStrategy[list[float]]:
    return st.lists(floats(lo, hi), min_size=n, max_size=n)


rgba = vec(4, 0, 1)
camera = st.fixed_dictionaries({}, optional={
    "projection": st.sampled_from(["perspective", "orthographic"]),
    "eye": st.sampled_from([[0, 0, 5], [3, 2, 4], [-2, 1.5, 3], [0, 4, 0.1]]),
    "fovy": floats(20, 90), "height": floats(1, 6)})
render = st.fixed_dictionaries(
    {"width": st.integers(4, 40), "height": st.integers(4, 40)}, optional={
        "shading": st.sampled_from(["flat", "gouraud", "phong"]),
        "specular": st.sampled_from(["phong", "blinn"]), "msaa": st.sampled_from([1, 4]),
        "profile": st.sampled_from(["standard", "gl"]), "background": rgba,
        "hdr": st.booleans(), "depth": st.booleans(),
        "cull": st.sampled_from(["none", "back", "front"]),
        "front_face": st.sampled_from(["ccw", "cw"]),
        "output": st.sampled_from(["linear", "srgb"]),
        "color": st.sampled_from(["rgb", "rgb", "spectral:8", "spectral:31"])})
light = st.fixed_dictionaries({"position": st.one_of(
    vec(3, -3, 3).map(lambda p: [*p, 0.0]),  # directional (not all zero: see valid())
    vec(3, -4, 4).map(lambda p: [*p, 1.0]))}, optional={  # positional
    "ambient": rgba, "diffuse": rgba, "specular": rgba,
    "spot_cutoff": st.one_of(st.just(180), floats(5, 90)),
    "spot_direction": st.sampled_from([[0, 0, -1], [0, -1, 0], [1, 0, -1]]),
    "spot_exponent": floats(0, 128), "constant_attenuation": floats(0.5, 2),
    "linear_attenuation": floats(0, 1), "quadratic_attenuation": floats(0, 1),
    "space": st.sampled_from(["world", "camera"])})
material = st.fixed_dictionaries({}, optional={
    "ambient": rgba, "diffuse": rgba, "specular": rgba, "emission": rgba,
    "shininess": floats(0, 128), "alpha": floats(0.2, 1)})
triangles = st.integers(1, 6).flatmap(lambda n: st.fixed_dictionaries({
    "vertices": st.lists(vec(3, -1.5, 1.5), min_size=3 * n, max_size=3 * n),
    "faces": st.just([[3 * i, 3 * i + 1, 3 * i + 2] for i in range(n)])}))
mesh = st.one_of(
    st.fixed_dictionaries({"primitive": st.sampled_from(["sphere", "cube", "plane", "torus"])},
                          optional={"subdivisions": st.integers(0, 3)}),
    triangles).flatmap(lambda m: st.fixed_dictionaries({k: st.just(v) for k, v in m.items()},
                                                      optional={
    "material": st.sampled_from(["a", "b"]) | material,
    "transform": st.fixed_dictionaries({}, optional={"translate": vec(3, -1, 1),
                                                    "scale": floats(0.3, 1.5)}),
    "normal_mode": st.sampled_from(["auto", "face_sum", "area", "angle"])}))
fog = st.one_of(st.none(), st.fixed_dictionaries({
    "mode": st.sampled_from(["linear", "exp", "exp2"]), "start": floats(0, 3),
    "end": floats(4, 12), "density": floats(0, 0.5), "color": rgba}))


@st.composite
def scenes(draw) -> dict:
    scene = {"camera": draw(camera), "render": draw(render),
             "lights": draw(st.lists(light, max_size=4)),
             "materials": {"a": draw(material), "b": draw(material)},
             "meshes": draw(st.lists(mesh, min_size=1, max_size=3))}
    if (f := draw(fog)) is not None:
        scene["fog"] = f
    for li in scene["lights"]:
        if li["position"][3] == 0 and not any(li["position"][:3]):
            li["position"][2] = 1.0  # a direction needs a length
    return scene


@schemathesis.check
def error_and_detail(ctx, response, case) -> bool | None:
    """Every error reply is the documented ``{"error": kind, "detail": text, ...}``."""
    if response.status_code < 400:
        return None
    body = response.json()
    assert isinstance(body, dict) and isinstance(body.get("error"), str) \
        and isinstance(body.get("detail"), str), f"not {{error, detail}}: {response.text[:300]}"
    return True


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """The server, and its document with /render's JSON body only (multipart bodies are
    tests/service/test_service.py's: they need files that a schema cannot make)."""
    with cli_server(tmp_path_factory.mktemp("schemathesis"), *LIMITS) as srv:
        doc = httpx.get(srv.url + "/openapi.json", timeout=30).json()
        content = doc["paths"]["/render"]["post"]["requestBody"]["content"]
        assert set(content) == {"application/json", "multipart/form-data"}
        del content["multipart/form-data"]
        yield srv, schemathesis.openapi.from_dict(doc)


def test_the_strategy_makes_valid_scenes():
    @settings(max_examples=200, deadline=None, database=None, derandomize=True)
    @given(scenes())
    def check(scene):
        Scene.parse(scene)

    check()


def test_valid_scenes_render_and_conform(served):
    srv, schema = served
    op = schema["/render"]["POST"]
    statuses: Counter[int] = Counter()
    refused: list[str] = []
    t0 = time.monotonic()

    @settings(max_examples=VALID_CASES, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(scene=scenes(), fmt=st.sampled_from(["png", "png", "png16", "hdr", "depth"]))
    def check(scene, fmt):
        case = op.Case(body=scene, media_type="application/json", query={"format": fmt})
        # every check, "valid data is accepted" too
        r = case.call_and_validate(base_url=srv.url, additional_checks=[error_and_detail])
        statuses[r.status_code] += 1
        if r.status_code != 200:
            refused.append(r.text)

    check()
    elapsed = time.monotonic() - t0
    total = sum(statuses.values())
    print(f"valid scenes: {dict(statuses)} in {elapsed:.1f} s")
    assert total == VALID_CASES, statuses
    assert statuses[200] >= 0.95 * total, (statuses, refused[:5])
    assert elapsed < 120, f"{total} cases took {elapsed:.0f} s"


@pytest.mark.parametrize("mode", [GenerationMode.POSITIVE, GenerationMode.NEGATIVE])
def test_generated_json_bodies_conform(served, mode):
    srv, schema = served
    op = schema["/render"]["POST"]
    statuses: Counter[int] = Counter()

    @settings(max_examples=SCHEMA_CASES // 2, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(case=op.as_strategy(mode))
    def check(case):
        assert case.media_type == "application/json"
        r = case.call_and_validate(base_url=srv.url, additional_checks=[error_and_detail],
                                   excluded_checks=[positive_data_acceptance])
        statuses[r.status_code] += 1

    t0 = time.monotonic()
    check()
    print(f"schemathesis {mode.value}: {dict(statuses)} in {time.monotonic() - t0:.1f} s")
    assert sum(statuses.values()) == SCHEMA_CASES // 2, statuses
    assert all(s < 500 for s in statuses), statuses
    assert time.monotonic() - t0 < 60, statuses


def test_with_a_token_every_check_sees_the_401s(tmp_path):
    """A server with a token: its document names the bearer scheme, and schemathesis's auth
    checks (the reply without the token, or with a wrong one, must be a 401) run on each case."""
    token = "schemathesis-token-0123456789"
    auth = {"Authorization": f"Bearer {token}"}
    with cli_server(tmp_path, *LIMITS, "--token", token) as srv:
        doc = httpx.get(srv.url + "/openapi.json", headers=auth, timeout=30).json()
        del doc["paths"]["/render"]["post"]["requestBody"]["content"]["multipart/form-data"]
        op = schemathesis.openapi.from_dict(doc)["/render"]["POST"]
        statuses: Counter[int] = Counter()

        @settings(max_examples=AUTH_CASES, deadline=None, database=None, derandomize=True,
                  suppress_health_check=list(HealthCheck))
        @given(scene=scenes())
        def check(scene):
            case = op.Case(body=scene, media_type="application/json")
            r = case.call_and_validate(base_url=srv.url, headers=auth,
                                       additional_checks=[error_and_detail])
            statuses[r.status_code] += 1

        check()
        assert statuses == {200: AUTH_CASES}, statuses
        r = httpx.post(srv.url + "/render", json={}, timeout=30)
        assert r.status_code == 401
