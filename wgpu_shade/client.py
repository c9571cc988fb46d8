"""A Python client of the HTTP service (``wgpu-shade serve``): it uploads the files a scene
names and returns an :class:`~wgpu_shade.image.Image`, so nobody hand-encodes ``vertices_b64``.

    from wgpu_shade.client import Client
    img = Client("http://127.0.0.1:8000").render("scene.json")   # or a dict, with base_dir=
    img.save("out.png")

What it uploads: every ``meshes[].file``, ``materials.*.diffuse_texture`` / ``alpha_texture``
and ``lights[].distribution.ies`` (relative to ``base_dir``, the scene file's folder by default),
and what those files name in turn: an OBJ's ``mtllib`` files and their texture maps, a ``.gltf``
file's external buffers and images (they keep their names: the OBJ or glTF says them).  Each
scene field is rewritten to its upload's plain name.  Needs httpx (the ``client`` extra).

Like the service, the client keeps uploads in a sandbox: every file, and every file those name,
must resolve (symlinks followed) inside ``root`` (``base_dir`` by default), else ``ValueError``
naming the scene field before anything is sent; a scene naming ``../meshes/x.png`` needs
``root=`` the folder above.  Every failed request is a :class:`ServiceError`: an error reply
(any non-2xx, whatever its body), a reply that cannot be decoded (``bad_reply``) and no
complete reply within ``timeout`` (status 0, ``timeout``)."""

from __future__ import annotations

import json
import re
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import encode
from .image import Image
from .scene import sources

if TYPE_CHECKING:
    import httpx

_PLAIN = re.compile(r"[^A-Za-z0-9._-]")
_MTL_MAPS = ("map_kd", "map_d", "map_ka", "map_ks", "map_bump", "bump", "map_ns", "disp")


class ServiceError(RuntimeError):
    """A failed request: ``status`` (the reply's; 0 when none came), ``error`` (its kind: the
    service's, ``http_error`` for a non-2xx reply that is not the service's JSON error,
    ``bad_reply`` for a 2xx reply that cannot be decoded, ``timeout``) and ``detail``."""

    def __init__(self, status: int, error: str, detail: str):
        super().__init__(f"{status} {error}: {detail}")
        self.status, self.error, self.detail = status, error, detail


def _plain(v: Any) -> Any:
    """numpy arrays (inline mesh rows) as lists."""
    if isinstance(v, (np.ndarray, np.generic)):
        return v.tolist()
    raise TypeError(f"cannot send a {type(v).__name__} in a scene")


def _load(scene: Any, base_dir: str | Path | None) -> tuple[dict, Path]:
    """The scene as plain JSON data, and the folder its files are read from; ``scene`` is
    anything Scene.parse takes (scene.sources), a Scene as its fields."""
    if hasattr(scene, "model_dump"):
        base_dir = base_dir or scene.base_dir
        scene = scene.model_dump(mode="json", exclude={"base_dir"}, exclude_none=True)
    data, folder = sources.scene_data(scene)
    if isinstance(data, str):
        try:
            data = json.loads(data)
        except json.JSONDecodeError as e:
            raise ValueError(f"scene is not valid JSON: {e}") from None
    return json.loads(json.dumps(data, default=_plain)), Path(base_dir or folder or ".")


class _Uploads:
    """Files by upload name; each scene reference gets one plain name.  Every file lies inside
    ``root`` (resolved): a scene must not send what its author did not mean to share."""

    def __init__(self, base: Path, root: str | Path | None = None):
        self.base, self.files, self.names = base, {}, {}
        self.root = Path(root or base).resolve()

    def _inside(self, path: Path, where: str, name: str) -> Path:
        """``path`` resolved if it stays in the root; the error names the field and the name as
        written, never a resolved path (it may be a symlink's target)."""
        full = path.resolve()
        if not full.is_relative_to(self.root):
            raise ValueError(f"{where}: {name!r} leaves the upload root (the scene's folder "
                             "unless root= is given): refused, nothing was sent")
        return full

    def add(self, name: str, where: str) -> str:
        path = self._inside(self.base / name, where, name)
        if path in self.names:
            return self.names[path]
        plain = _PLAIN.sub("_", path.name).lstrip(".") or "file"
        stem, suffix, k = Path(plain).stem, Path(plain).suffix, 1
        while plain in self.files:
            k += 1
            plain = f"{stem}-{k}{suffix}"
        self.files[plain], self.names[path] = path.read_bytes(), plain
        self._companions(path, where)
        return plain

    def _beside(self, src: Path, name: str, where: str) -> None:
        """A file the OBJ / MTL / glTF ``src`` names: uploaded under that name when it is plain
        (the service looks it up beside ``src``), skipped otherwise or when missing."""
        folder = src.parent
        if name and not _PLAIN.search(name) and name not in self.files:
            if (folder / name).is_file():
                path = self._inside(folder / name, f"{where}, in {src.name}", name)
                self.files[name] = path.read_bytes()
                if name.lower().endswith(".mtl"):
                    self._companions(path, where)

    def _companions(self, path: Path, where: str) -> None:
        suffix = path.suffix.lower()
        if suffix in (".obj", ".mtl"):
            for line in path.read_text(errors="replace").splitlines():
                words = line.split()
                if len(words) >= 2 and words[0].lower() in ("mtllib", *_MTL_MAPS):
                    self._beside(path, words[-1], where)
        elif suffix == ".gltf":
            doc = json.loads(path.read_text())
            for item in doc.get("buffers", []) + doc.get("images", []):
                uri = item.get("uri", "")
                if not uri.startswith("data:"):
                    self._beside(path, uri, where)


def _rewrite(data: dict, up: _Uploads) -> None:
    """Every file a scene names, replaced by its upload's name (in place)."""
    for i, mesh in enumerate(data.get("meshes", []) or []):
        if isinstance(mesh, dict) and mesh.get("file"):
            mesh["file"] = up.add(mesh["file"], f"meshes.{i}.file")
    for m, material in (data.get("materials") or {}).items():
        for key in ("diffuse_texture", "alpha_texture"):
            if isinstance(material, dict) and material.get(key):
                material[key] = up.add(material[key], f"materials.{m}.{key}")
    for i, light in enumerate(data.get("lights", []) or []):
        dist = light.get("distribution") if isinstance(light, dict) else None
        if isinstance(dist, dict) and dist.get("ies"):
            dist["ies"] = up.add(dist["ies"], f"lights.{i}.distribution.ies")


def formats() -> tuple[str, ...]:
    """The formats the service offers: those of :data:`wgpu_shade.encode.FORMATS` it serves,
    read now (a format registered later is asked for and decoded as the built-in ones)."""
    return encode.served()


def decode(content: bytes, fmt: str) -> dict[str, np.ndarray]:
    """A reply's arrays, as Image fields: ``color``, ``hdr`` or ``depth``; ``ValueError`` when
    ``content`` is not a ``fmt`` file (ImportError when the library that reads it is missing).
    The format's own decoder (:func:`wgpu_shade.encode.decode`), so every reader agrees."""
    return encode.decode(content, fmt)


def _error(r: httpx.Response) -> ServiceError:
    """A non-2xx reply as a ServiceError whatever its body: the service's {"error", "detail"}
    object, else ``http_error`` with the body's start (a proxy's page, a list, nothing)."""
    try:
        body = r.json()
    except ValueError:  # not JSON, or not UTF-8
        body = None
    if isinstance(body, dict) and ("error" in body or "detail" in body):
        detail = body.get("detail", "")
        return ServiceError(r.status_code, str(body.get("error") or "http_error"),
                            detail if isinstance(detail, str) else json.dumps(detail))
    return ServiceError(r.status_code, "http_error",
                        r.text.strip()[:200] or r.reason_phrase or "empty reply")


class Client:
    """``url``: the service's address; ``token``: its bearer token (off loopback);
    ``timeout``: seconds each request may take in all, upload, render and reply together
    (past it: ``ServiceError(0, "timeout", ...)``)."""

    def __init__(self, url: str = "http://127.0.0.1:8000", token: str | None = None,
                 timeout: float = 120.0):
        import httpx

        # X-Wgpu-Shade: a header a browser's cross-site form cannot send (the CSRF guard)
        headers = {"X-Wgpu-Shade": "1"} | ({"Authorization": f"Bearer {token}"} if token else {})
        self.http = httpx.Client(base_url=url, headers=headers, timeout=timeout)
        self.timeout = timeout

    def close(self) -> None:
        self.http.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def _post(self, **kw: Any) -> httpx.Response:
        """POST /render with its whole reply read within ``timeout``: httpx's timeout bounds
        each connect, write and read, not the request, so a server dripping its reply would
        hold the caller for ever.  A daemon thread does the I/O; once the caller stops waiting
        it stops at its next chunk (or read timeout) and closes the connection."""
        import httpx

        done, gone, box = threading.Event(), threading.Event(), []

        def work() -> None:
            try:
                with self.http.stream("POST", "/render", **kw) as r:
                    chunks = []
                    for chunk in r.iter_raw():
                        if gone.is_set():
                            return
                        chunks.append(chunk)
                box.append(httpx.Response(r.status_code, headers=r.headers, request=r.request,
                                          content=b"".join(chunks), extensions=r.extensions))
            except BaseException as e:  # re-raised in the caller's thread
                box.append(e)
            finally:
                done.set()

        threading.Thread(target=work, name="wgpu-shade-client", daemon=True).start()
        try:
            done.wait(self.timeout)
        finally:
            gone.set()
        if not box or isinstance(box[0], httpx.TimeoutException):
            raise ServiceError(0, "timeout", f"no complete reply within {self.timeout:g} s")
        if isinstance(box[0], BaseException):
            raise box[0]
        return box[0]

    def request(self, scene: Any, format: str = "png",
                base_dir: str | Path | None = None, *, root: str | Path | None = None):
        """POST /render?format=: the scene with its files (multipart when it names any);
        returns the httpx response (read whole), raises :class:`ServiceError` for a non-2xx
        reply or none within ``timeout``, ``ValueError`` for a file outside ``root``
        (default ``base_dir``: the scene file's folder)."""
        if format not in (names := formats()):
            raise ValueError(f"format {format!r}: use one of {', '.join(names)}")
        data, base = _load(scene, base_dir)
        uploads = _Uploads(base, root)
        _rewrite(data, uploads)
        params = {"format": format}
        if uploads.files:
            files = [("files", (name, body)) for name, body in uploads.files.items()]
            r = self._post(params=params, data={"scene": json.dumps(data)}, files=files)
        else:
            r = self._post(params=params, json=data)
        if not r.is_success:
            raise _error(r)
        return r

    def render_bytes(self, scene: Any, format: str = "png",
                     base_dir: str | Path | None = None, *,
                     root: str | Path | None = None) -> bytes:
        """The reply's file in ``format`` (any of :func:`formats`: exr, jpeg, ...)."""
        return self.request(scene, format, base_dir, root=root).content

    def render(self, scene: Any, base_dir: str | Path | None = None, *,
               root: str | Path | None = None) -> Image:
        """The scene rendered by the service as an Image: ``color`` from the PNG reply; when the
        scene asks for ``render.hdr`` / ``render.depth``, those too (one more render each).
        ``info``: the reply's shader variant, triangles and times.  A reply that is not the
        format asked for raises ``ServiceError(status, "bad_reply", ...)``."""
        data, _ = _load(scene, base_dir)
        r = self.request(scene, "png", base_dir, root=root)
        img = Image(_decoded(r, "png")["color"], info={
            "variant": r.headers.get("x-shader-variant"),
            "triangles": int(r.headers.get("x-triangles") or 0),
            "ms": {"render": float(r.headers.get("x-render-time-ms") or 0),
                   "queue": float(r.headers.get("x-queue-time-ms") or 0)}})
        render = data.get("render") or {}
        for key in ("hdr", "depth"):
            if render.get(key):
                reply = self.request(scene, key, base_dir, root=root)
                setattr(img, key, _decoded(reply, key)[key])
        return img


def _decoded(r: httpx.Response, fmt: str) -> dict[str, np.ndarray]:
    """``decode`` of a reply; a body that is not a ``fmt`` file (a proxy's page, say) is the
    service's failure, so a ServiceError."""
    try:
        return decode(r.content, fmt)
    except ValueError as e:
        kind = r.headers.get("content-type", "no content-type")
        raise ServiceError(r.status_code, "bad_reply", f"the reply's body ({len(r.content)} "
                           f"bytes, {kind}) could not be decoded as {fmt}") from e
