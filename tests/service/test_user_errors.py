"""Errors that are the user's, not the server's (issue 13, items 5, 6, 9, 10): malformed glTF
lights, limits after a file's lights and materials are expanded, error texts that name the field
and the upload (never a server path or a Python module), and OBJ face indices out of range.

The library is checked directly (a SceneError naming the field, real lavapipe renders) and the
service through a real uvicorn server on 127.0.0.1 with a real HTTP client."""

from __future__ import annotations

import copy
import io
import json
import re
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image as PILImage

from wgpu_shade import Scene, SceneError
from wgpu_shade.service import ServiceConfig

from ..conftest import ADAPTER  # noqa: F401  (the server's renderer uses the test adapter)
from .test_service import ThreadServer, device_resets, multipart

DATA = Path(__file__).parents[1] / "data"
GLTF = json.loads((DATA / "khr_lights.gltf").read_text())
SMALL = {"render": {"width": 24, "height": 24},
         "lights": [{"position": [1, 1, 2, 0], "diffuse": [1, 0.8, 0.6]}]}
# what an error text must never carry: the upload folder, the temp directory, a module name
LEAKS = re.compile(r"wgpu-shade-|" + re.escape(tempfile.gettempdir()) + r"/|No module named|"
                   r"charset_normalizer|resolver root|Traceback")


def _doc(mutate) -> bytes:
    doc = copy.deepcopy(GLTF)
    mutate(doc)
    return json.dumps(doc).encode()


def _set_light(k: int, key: str, value):
    return lambda d: d["extensions"]["KHR_lights_punctual"]["lights"][k].__setitem__(key, value)


# the exact repros of item 5, with the field each error must name
KHR_REPROS = {
    "intensity-null": (_set_light(0, "intensity", None), "intensity"),
    "spot-5": (_set_light(1, "spot", 5), "spot"),
    "intensity-list": (_set_light(0, "intensity", [1, 2]), "intensity"),
    "range-far": (_set_light(0, "range", "far"), "range"),  # already a 422 before
}


@pytest.fixture(scope="module")
def server():
    from wgpu_shade import Renderer

    cfg = ServiceConfig(max_pixels=64 * 64, max_meshes=4, max_upload_bytes=4 << 20)
    with ThreadServer(cfg, lambda: Renderer(adapter=ADAPTER)) as s:
        yield s


@pytest.fixture(scope="module")
def client(server):
    with server.client() as c:
        yield c


# -- item 5: malformed KHR lights ------------------------------------------------------------

@pytest.mark.parametrize("case", KHR_REPROS)
def test_malformed_khr_light_is_a_scene_error(renderer, tmp_path, case):
    mutate, field = KHR_REPROS[case]
    (tmp_path / "lights.gltf").write_bytes(_doc(mutate))
    scene = Scene.parse({**SMALL, "meshes": [{"file": "lights.gltf"}]}, base_dir=tmp_path)
    with pytest.raises(SceneError, match=rf"meshes\.0\.file.*lights\.gltf.*{field}") as e:
        renderer.render(scene)
    assert "light" in str(e.value)
    assert renderer.render(SMALL | {"meshes": [{"primitive": "plane"}]}).color.any()


@pytest.mark.parametrize("case", KHR_REPROS)
def test_malformed_khr_light_is_a_422_without_a_device_reset(client, case):
    mutate, field = KHR_REPROS[case]
    before = device_resets(client)
    r = client.post("/render", **multipart({**SMALL, "meshes": [{"file": "lights.gltf"}]},
                                            {"lights.gltf": _doc(mutate)}))
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert "meshes.0.file" in detail and "lights.gltf" in detail and field in detail, detail
    assert not LEAKS.search(detail), detail
    assert device_resets(client) == before


# mutations of tests/data/khr_lights.gltf: a JSON slot (any depth, the buffer included) set to
# another type, null, a list, an object, or deleted
ODD_VALUES = st.sampled_from([None, True, 0, -1, 2, 7, 1e300, -0.5, "far", "", [], [1, 2],
                              [0.0, 0.0, 0.0], [[1]], {}, {"light": 0}, {"x": None}])


def _slots(v, out, depth=0):
    items = v.items() if isinstance(v, dict) else enumerate(v) if isinstance(v, list) else ()
    for k, x in items:
        out.append((v, k))
        if depth < 6:
            _slots(x, out, depth + 1)
    return out


_KHR = ("extensions", "nodes", "scene", "scenes")  # where the lights and their nodes are


@st.composite
def mutated_gltf(draw) -> bytes:
    doc = copy.deepcopy(GLTF)
    for _ in range(draw(st.integers(1, 3))):
        slots = _slots(doc, [])
        near = [(c, k) for c, k in slots if any(
            c is doc.get(t) or _inside(doc.get(t), c) for t in _KHR)]
        container, key = draw(st.sampled_from(near if draw(st.integers(0, 3)) else slots))
        if isinstance(container, dict) and draw(st.integers(0, 4)) == 0:
            del container[key]
        else:
            container[key] = copy.deepcopy(draw(ODD_VALUES))
    return json.dumps(doc).encode()


def _inside(root, target) -> bool:
    stack = [root]
    while stack:
        v = stack.pop()
        if v is target:
            return True
        if isinstance(v, dict):
            stack += list(v.values())
        elif isinstance(v, list):
            stack += v
    return False


@settings(max_examples=100, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=mutated_gltf())
def test_mutated_khr_gltf_library_raises_only_scene_errors(renderer, data):
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "lights.gltf").write_bytes(data)
        try:
            renderer.render(Scene.parse({**SMALL, "meshes": [{"file": "lights.gltf"}]},
                                        base_dir=tmp))
        except SceneError as e:
            assert "meshes.0" in str(e) and tmp not in str(e), str(e)


@settings(max_examples=100, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=mutated_gltf())
def test_mutated_khr_gltf_service_no_5xx_no_device_reset(client, data):
    before = device_resets(client)
    r = client.post("/render", **multipart({**SMALL, "meshes": [{"file": "lights.gltf"}]},
                                            {"lights.gltf": data}))
    assert r.status_code in (200, 422), (r.status_code, r.text)
    if r.status_code == 422:
        assert "meshes.0" in r.json()["detail"] and not LEAKS.search(r.json()["detail"]), r.text
    assert device_resets(client) == before


# -- item 6: the limits count a file's lights and materials -----------------------------------

def _many_lights(n: int) -> bytes:
    def add(d):
        d["nodes"] += [{"translation": [0.01 * i, 0, 1],
                        "extensions": {"KHR_lights_punctual": {"light": 0}}} for i in range(n)]
        d["scenes"][0]["nodes"] += list(range(5, 5 + n))
    return _doc(add)


def test_file_lights_count_against_max_lights(client, renderer, tmp_path):
    """The issue's repro: 100 point lights in the glTF, max_lights = 64 (the default)."""
    assert ServiceConfig().max_lights == 64
    r = client.post("/render", **multipart({**SMALL, "meshes": [{"file": "many.gltf"}]},
                                            {"many.gltf": _many_lights(100)}))
    assert r.status_code == 422, (r.status_code, r.headers.get("x-shader-variant"))
    body = r.json()
    assert body["error"] == "limit_exceeded" and body["limit"] == "max_lights", body
    assert body["value"] == 1 + 3 + 100 and body["max"] == 64
    assert "file" in body["detail"], body
    # within the limit it renders, as the library does
    files = {"some.gltf": _many_lights(10)}
    scene = {**SMALL, "meshes": [{"file": "some.gltf"}]}
    r = client.post("/render", **multipart(scene, files))
    assert r.status_code == 200 and "-L14-" in r.headers["x-shader-variant"]
    (tmp_path / "some.gltf").write_bytes(files["some.gltf"])
    want = renderer.render(Scene.parse(scene, base_dir=tmp_path)).color
    assert np.array_equal(np.asarray(PILImage.open(io.BytesIO(r.content))), want)


def _obj_with_materials(n: int) -> tuple[bytes, bytes]:
    obj, mtl = ["mtllib parts.mtl"], []
    for i in range(n):
        obj += [f"v {i} 0 0", f"v {i + 1} 0 0", f"v {i} 1 0", f"usemtl m{i}",
                f"f {3 * i + 1} {3 * i + 2} {3 * i + 3}"]
        mtl += [f"newmtl m{i}", f"Kd {i / n} 0.5 0.5"]
    return "\n".join(obj).encode() + b"\n", "\n".join(mtl).encode() + b"\n"


def test_file_materials_count_against_max_meshes(client):
    """An OBJ with 5 MTL materials becomes 5 meshes: over max_meshes = 4 of this server."""
    obj, mtl = _obj_with_materials(5)
    r = client.post("/render", **multipart({**SMALL, "meshes": [{"file": "parts.obj"}]},
                                            {"parts.obj": obj, "parts.mtl": mtl}))
    assert r.status_code == 422 and r.json()["limit"] == "max_meshes", r.text
    assert r.json()["value"] == 5
    obj, mtl = _obj_with_materials(4)
    r = client.post("/render", **multipart({**SMALL, "meshes": [{"file": "parts.obj"}]},
                                            {"parts.obj": obj, "parts.mtl": mtl}))
    assert r.status_code == 200, r.text


# -- item 9: error texts name the field and the upload, never a server path or a module ------

IES_BAD = b"IESNA:LM-63-2002\nTILT=NONE\n1 2 3\n"
TRI_OBJ = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"


def _ies_scene(name: str) -> dict:
    return {**SMALL, "lights": [{"position": [0, 0, 3, 1], "spot_direction": [0, 0, -1],
                                 "distribution": {"ies": name}}],
            "meshes": [{"primitive": "plane"}]}


def _escaping_gltf() -> bytes:
    doc = copy.deepcopy(GLTF)
    doc["buffers"][0]["uri"] = "../../../../../../etc/passwd.bin"
    return json.dumps(doc).encode()


LEAK_CASES = {
    # name: (scene, files, what the detail must name)
    "ies-too-short": (_ies_scene("bad.ies"), {"bad.ies": IES_BAD},
                      ["lights.0.distribution.ies", "bad.ies", "too short"]),
    "ies-nan-count": (_ies_scene("nan.ies"),
                      {"nan.ies": b"TILT=NONE\n1 1000 1 nan 1 1 1 0 0 0 1 1 100\n0 90 0 5 5\n"},
                      ["lights.0.distribution.ies", "nan.ies"]),
    "gltf-buffer-escapes": ({**SMALL, "meshes": [{"file": "esc.gltf", "file_lights": False}]},
                            {"esc.gltf": _escaping_gltf()}, ["meshes.0", "esc.gltf"]),
    "stl-not-utf8": ({**SMALL, "meshes": [{"file": "bad.stl"}]},
                     {"bad.stl": b"solid \xff\xfe\xfa\nfacet normal nonsense\n"},
                     ["meshes.0", "bad.stl"]),
    "mtl-texture-missing": (
        {**SMALL, "meshes": [{"file": "t.obj"}]},
        {"t.obj": b"mtllib t.mtl\nusemtl a\n" + TRI_OBJ + b"f 1/1 2/2 3/3\n",
         "t.mtl": b"newmtl a\nKd 1 1 1\nmap_Kd gone.png\n"}, ["diffuse_texture", "gone.png"]),
    "mtl-texture-not-an-image": (
        {**SMALL, "meshes": [{"file": "t.obj"}]},
        {"t.obj": b"mtllib t.mtl\nusemtl a\n" + TRI_OBJ + b"f 1/1 2/2 3/3\n",
         "t.mtl": b"newmtl a\nKd 1 1 1\nmap_Kd junk.png\n", "junk.png": b"not a png"},
        ["diffuse_texture", "junk.png"]),
    "scene-texture-not-an-image": (
        {**SMALL, "materials": {"m": {"diffuse_texture": "junk.png"}},
         "meshes": [{"primitive": "plane", "material": "m"}]},
        {"junk.png": b"not a png"}, ["materials.m.diffuse_texture", "junk.png"]),
}


@pytest.fixture
def no_charset_normalizer(monkeypatch):
    """This process as an install without charset_normalizer (an optional dependency of
    trimesh's text decoding): importing it fails, as it did on the server of the issue."""
    monkeypatch.setitem(sys.modules, "charset_normalizer", None)


@pytest.mark.parametrize("case", LEAK_CASES)
def test_error_texts_name_the_upload_not_the_server(client, no_charset_normalizer, case):
    scene, files, names = LEAK_CASES[case]
    before = device_resets(client)
    r = client.post("/render", **multipart(scene, files))
    assert r.status_code == 422, (r.status_code, r.text)
    detail = r.json()["detail"]
    assert not LEAKS.search(detail), detail
    for name in names:
        assert name in detail, (name, detail)
    assert device_resets(client) == before


def test_library_texts_name_the_file_as_given(tmp_path, no_charset_normalizer, renderer):
    """The library says the same, with the names relative to the scene's folder."""
    for case in LEAK_CASES:
        scene, files, names = LEAK_CASES[case]
        d = tmp_path / case
        d.mkdir()
        for n, data in files.items():
            (d / n).write_bytes(data)
        with pytest.raises(SceneError) as e:
            renderer.render(Scene.parse(scene, base_dir=d))
        assert str(d) not in str(e.value) and not LEAKS.search(str(e.value)), str(e.value)
        for name in names:
            assert name in str(e.value), (case, name, str(e.value))


# -- item 10: OBJ face indices ----------------------------------------------------------------

OBJ_INDICES = {
    # face line (the 7th line of the file), what the error says
    "f 0 1 2": "index 0",
    "f 1 2 4": "index 4",
    "f -4 -2 -1": "index -4",
    "f 1 2 3 9": "index 9",
    "f 1/4 2/2 3/3": "index 4",  # a texture coordinate
    "f 1//2 2//1 3//7": "index 7",  # a normal (2 vn lines)
}


@pytest.mark.parametrize("face", OBJ_INDICES)
def test_obj_index_out_of_range_names_file_and_line(tmp_path, renderer, face):
    text = TRI_OBJ + b"vn 0 0 1\nvn 0 0 1\n# the face\n" + face.encode() + b"\n"
    (tmp_path / "bad.obj").write_bytes(text)
    scene = Scene.parse({**SMALL, "meshes": [{"file": "bad.obj"}]}, base_dir=tmp_path)
    with pytest.raises(SceneError, match=rf"meshes\.0.*bad\.obj line 10.*{OBJ_INDICES[face]}"):
        renderer.render(scene)


def test_obj_indices_in_range_still_render(tmp_path, renderer):
    """Negative indices, forward references and both kinds mixed stay accepted."""
    text = (b"f 1 2 3\n" + TRI_OBJ + b"f -3 -2 -1\nf 1/1 2/2 3/3\nv 0 0 1\nf -4 2 -1\n")
    (tmp_path / "ok.obj").write_bytes(text)
    img = renderer.render(Scene.parse({**SMALL, "meshes": [{"file": "ok.obj"}]},
                                      base_dir=tmp_path))
    assert img.info["triangles"] == 4


def test_obj_index_0_is_a_422(client):
    r = client.post("/render", **multipart({**SMALL, "meshes": [{"file": "zero.obj"}]},
                                            {"zero.obj": TRI_OBJ + b"f 0 1 2\n"}))
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert "meshes.0" in detail and "zero.obj line 7" in detail and "index 0" in detail, detail


# -- item 5, textures: an embedded image that does not decode --------------------------------

def _textured_gltf(broken: bool) -> bytes:
    """A box with an embedded 16×16 PNG as baseColorTexture; ``broken``: the PNG's second half
    zeroed (its header still reads)."""
    import base64

    import trimesh
    from PIL import Image

    box = trimesh.creation.box()
    rng = np.random.default_rng(1)
    image = Image.fromarray(rng.integers(0, 255, (16, 16, 3), dtype=np.uint8))
    box.visual = trimesh.visual.TextureVisuals(
        uv=rng.random((len(box.vertices), 2)),
        material=trimesh.visual.material.PBRMaterial(baseColorTexture=image))
    doc = json.loads(trimesh.exchange.gltf.export_gltf(trimesh.Scene(box),
                                                       embed_buffers=True)["model.gltf"])
    if broken:
        view = doc["bufferViews"][doc["images"][0]["bufferView"]]
        buf = doc["buffers"][view["buffer"]]
        data = bytearray(base64.b64decode(buf["uri"].split(",", 1)[1]))
        start, n = view.get("byteOffset", 0), view["byteLength"]
        data[start + n // 2:start + n] = bytes(n - n // 2)
        buf["uri"] = "data:application/octet-stream;base64," + base64.b64encode(data).decode()
    return json.dumps(doc).encode()


def test_broken_embedded_texture_is_a_scene_error(tmp_path, renderer):
    (tmp_path / "ok.gltf").write_bytes(_textured_gltf(False))
    (tmp_path / "broken.gltf").write_bytes(_textured_gltf(True))
    renderer.render(Scene.parse({**SMALL, "meshes": [{"file": "ok.gltf"}]}, base_dir=tmp_path))
    with pytest.raises(SceneError, match=r"diffuse_texture.*broken\.gltf") as e:
        renderer.render(Scene.parse({**SMALL, "meshes": [{"file": "broken.gltf"}]},
                                    base_dir=tmp_path))
    assert str(tmp_path) not in str(e.value)


def test_broken_embedded_texture_is_a_422_without_a_device_reset(client):
    before = device_resets(client)
    r = client.post("/render", **multipart({**SMALL, "meshes": [{"file": "broken.gltf"}]},
                                            {"broken.gltf": _textured_gltf(True)}))
    assert r.status_code == 422, r.text
    assert "broken.gltf" in r.json()["detail"] and not LEAKS.search(r.json()["detail"])
    assert device_resets(client) == before
    r = client.post("/render", **multipart({**SMALL, "meshes": [{"file": "ok.gltf"}]},
                                            {"ok.gltf": _textured_gltf(False)}))
    assert r.status_code == 200, r.text


def test_scrub_cuts_whole_folder_paths_only():
    from wgpu_shade.scene.paths import scrub, shown

    up = "/tmp/wgpu-shade-ab12"
    assert scrub(f"cannot identify image file '{up}/x.png'", up) == \
        "cannot identify image file 'x.png'"
    assert scrub(f"/var{up}/a and {up}/b and {up} and {up}cd", up) == \
        f"/var{up}/a and b and . and {up}cd"
    assert shown(f"{up}/t.gltf#geometry_0", up) == "t.gltf#geometry_0"
    assert shown("scenes/tex.png", "scenes") == "scenes/tex.png"  # relative: as given
