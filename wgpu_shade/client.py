"""A Python client of the HTTP service (``wgpu-shade serve``): it uploads the files a scene
names and returns an :class:`~wgpu_shade.image.Image`, so nobody hand-encodes ``vertices_b64``.

    from wgpu_shade.client import Client
    img = Client("http://127.0.0.1:8000").render("scene.json")   # or a dict, with base_dir=
    img.save("out.png")

What it uploads: every ``meshes[].file``, ``materials.*.diffuse_texture`` / ``alpha_texture``
and ``lights[].distribution.ies`` (relative to ``base_dir``, the scene file's folder by default),
and what those files name in turn: an OBJ's ``mtllib`` files and their texture maps, a ``.gltf``
file's external buffers and images (they keep their names: the OBJ or glTF says them).  Each
scene field is rewritten to its upload's plain name.  Needs httpx (the ``client`` extra)."""

from __future__ import annotations

import io
import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from .image import Image

FORMATS = ("png", "png16", "hdr", "depth", "eye_depth", "exr", "exr32", "jpeg", "webp")
_PLAIN = re.compile(r"[^A-Za-z0-9._-]")
_MTL_MAPS = ("map_kd", "map_d", "map_ka", "map_ks", "map_bump", "bump", "map_ns", "disp")


class ServiceError(RuntimeError):
    """The service's error reply: ``status``, ``error`` (its kind) and ``detail``."""

    def __init__(self, status: int, error: str, detail: str):
        super().__init__(f"{status} {error}: {detail}")
        self.status, self.error, self.detail = status, error, detail


def _plain(v: Any) -> Any:
    """numpy arrays (inline mesh rows) as lists."""
    if isinstance(v, (np.ndarray, np.generic)):
        return v.tolist()
    raise TypeError(f"cannot send a {type(v).__name__} in a scene")


def _load(scene: dict | str | Path, base_dir: str | Path | None) -> tuple[dict, Path]:
    if isinstance(scene, dict):
        return json.loads(json.dumps(scene, default=_plain)), Path(base_dir or ".")
    if isinstance(scene, str) and scene.lstrip().startswith("{"):
        return json.loads(scene), Path(base_dir or ".")
    path = Path(scene)
    return json.loads(path.read_text()), Path(base_dir or path.resolve().parent)


class _Uploads:
    """Files by upload name; each scene reference gets one plain name."""

    def __init__(self, base: Path):
        self.base, self.files, self.names = base, {}, {}

    def add(self, name: str) -> str:
        path = (self.base / name).resolve()
        if path in self.names:
            return self.names[path]
        plain = _PLAIN.sub("_", path.name).lstrip(".") or "file"
        stem, suffix, k = Path(plain).stem, Path(plain).suffix, 1
        while plain in self.files:
            k += 1
            plain = f"{stem}-{k}{suffix}"
        self.files[plain], self.names[path] = path.read_bytes(), plain
        self._companions(path)
        return plain

    def _beside(self, folder: Path, name: str) -> None:
        """A file an OBJ / MTL / glTF names: uploaded under that name when it is plain (the
        service looks it up beside the file), skipped otherwise or when missing."""
        if name and not _PLAIN.search(name) and name not in self.files:
            if (folder / name).is_file():
                self.files[name] = (folder / name).read_bytes()
                if name.lower().endswith(".mtl"):
                    self._companions(folder / name)

    def _companions(self, path: Path) -> None:
        suffix, folder = path.suffix.lower(), path.parent
        if suffix in (".obj", ".mtl"):
            for line in path.read_text(errors="replace").splitlines():
                words = line.split()
                if len(words) >= 2 and words[0].lower() in ("mtllib", *_MTL_MAPS):
                    self._beside(folder, words[-1])
        elif suffix == ".gltf":
            doc = json.loads(path.read_text())
            for item in doc.get("buffers", []) + doc.get("images", []):
                uri = item.get("uri", "")
                if not uri.startswith("data:"):
                    self._beside(folder, uri)


def _rewrite(data: dict, up: _Uploads) -> None:
    """Every file a scene names, replaced by its upload's name (in place)."""
    for mesh in data.get("meshes", []) or []:
        if isinstance(mesh, dict) and mesh.get("file"):
            mesh["file"] = up.add(mesh["file"])
    for material in (data.get("materials") or {}).values():
        for key in ("diffuse_texture", "alpha_texture"):
            if isinstance(material, dict) and material.get(key):
                material[key] = up.add(material[key])
    for light in data.get("lights", []) or []:
        dist = light.get("distribution") if isinstance(light, dict) else None
        if isinstance(dist, dict) and dist.get("ies"):
            dist["ies"] = up.add(dist["ies"])


def decode(content: bytes, fmt: str) -> dict[str, np.ndarray]:
    """A reply's arrays, as Image fields: ``color``, ``hdr`` or ``depth``."""
    if fmt in ("png", "jpeg", "webp"):
        from PIL import Image as PILImage

        return {"color": np.asarray(PILImage.open(io.BytesIO(content)).convert("RGBA"))}
    if fmt == "png16":
        import png as pypng

        w, h, rows, _ = pypng.Reader(bytes=content).asDirect()
        return {"png16": np.vstack([np.asarray(r, np.uint16) for r in rows]).reshape(h, w, 4)}
    if fmt in ("exr", "exr32"):
        import tempfile

        import OpenEXR

        with tempfile.NamedTemporaryFile(suffix=".exr") as f:
            f.write(content)
            f.flush()
            channels = OpenEXR.File(f.name).channels()
        out = {"hdr": np.asarray(channels["RGBA"].pixels, np.float32)}
        if "Z" in channels:
            out["eye_depth"] = np.asarray(channels["Z"].pixels, np.float32)
        return out
    array = np.load(io.BytesIO(content), allow_pickle=False)
    return {{"hdr": "hdr", "depth": "depth"}.get(fmt, fmt): array}


class Client:
    """``url``: the service's address; ``token``: its bearer token (off loopback);
    ``timeout``: seconds a request may take."""

    def __init__(self, url: str = "http://127.0.0.1:8000", token: str | None = None,
                 timeout: float = 120.0):
        import httpx

        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.http = httpx.Client(base_url=url, headers=headers, timeout=timeout)

    def close(self) -> None:
        self.http.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def request(self, scene: dict | str | Path, format: str = "png",
                base_dir: str | Path | None = None):
        """POST /render?format=: the scene with its files (multipart when it names any);
        returns the httpx response, raises :class:`ServiceError` for an error reply."""
        if format not in FORMATS:
            raise ValueError(f"format {format!r}: use one of {', '.join(FORMATS)}")
        data, base = _load(scene, base_dir)
        uploads = _Uploads(base)
        _rewrite(data, uploads)
        params = {"format": format}
        if uploads.files:
            files = [("files", (name, body)) for name, body in uploads.files.items()]
            r = self.http.post("/render", params=params, data={"scene": json.dumps(data)},
                               files=files)
        else:
            r = self.http.post("/render", params=params, json=data)
        if r.status_code != 200:
            try:
                body = r.json()
            except ValueError:
                body = {"error": "http_error", "detail": r.text[:200]}
            raise ServiceError(r.status_code, body.get("error", ""), body.get("detail", ""))
        return r

    def render_bytes(self, scene: dict | str | Path, format: str = "png",
                     base_dir: str | Path | None = None) -> bytes:
        """The reply's file in ``format`` (any of :data:`FORMATS`: exr, jpeg, ...)."""
        return self.request(scene, format, base_dir).content

    def render(self, scene: dict | str | Path, base_dir: str | Path | None = None) -> Image:
        """The scene rendered by the service as an Image: ``color`` from the PNG reply; when the
        scene asks for ``render.hdr`` / ``render.depth``, those too (one more render each).
        ``info``: the reply's shader variant, triangles and times."""
        data, _ = _load(scene, base_dir)
        r = self.request(scene, "png", base_dir)
        img = Image(decode(r.content, "png")["color"], info={
            "variant": r.headers.get("x-shader-variant"),
            "triangles": int(r.headers.get("x-triangles") or 0),
            "ms": {"render": float(r.headers.get("x-render-time-ms") or 0),
                   "queue": float(r.headers.get("x-queue-time-ms") or 0)}})
        render = data.get("render") or {}
        for key in ("hdr", "depth"):
            if render.get(key):
                setattr(img, key, decode(self.render_bytes(scene, key, base_dir), key)[key])
        return img
