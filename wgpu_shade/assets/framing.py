"""Defaults for a scene that says neither where to look from nor what lights it (a mesh file
dropped in as ``{"meshes": [{"file": "dragon.obj"}]}``): a camera fitted to the bounds of its
meshes, and in the standard profile a headlight.

The rule (:func:`wants`): only a scene with no ``camera`` key and no ``lights`` key gets them;
giving either keeps the other's plain default (camera at (0, 0, 5) looking at the origin; no
lights), so a scene that says anything of its view or lighting is rendered as written, never
reframed.  ``"lights": []`` gives a lights key too: no lights; a glTF file's own lights count as
lights (no headlight then); the gl profile keeps OpenGL's defaults (no light), though its
camera is fitted too.

The fitted camera (:func:`fitted_camera`): it looks at the centre c of the world-space box
around the meshes (:func:`bounds`), with +y up and fovy 45°, from the three-quarter direction
(azimuth 45°, elevation 30°: d = (cos 30° sin 45°, sin 30°, cos 30° cos 45°)), at the least
distance along d from which all eight corners of the box lie within the middle 90 % of the
frame (both ways, for the image's aspect ratio); near is half the distance to the nearest
corner, far twice the distance to the farthest (measured along the view axis).
The headlight (:data:`HEADLIGHT`) is the lecture's default light, white, directional along
the view axis, in camera space: it moves with the camera."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np

from ..scene import Camera, Light, Mesh, Scene, SceneError
from ..scene.paths import resolve
from . import geometry, meshfiles

FOVY = 45.0
FILL = 0.9  # the box's corners within the middle 90 % of the frame's width and height
AZIMUTH, ELEVATION = 45.0, 30.0  # degrees: the three-quarter view
BOX_CACHE_ENTRIES = 64  # mesh files whose boxes are kept (two 3-vectors each)
MAX_FRAMED = 1e30  # a box with a larger coordinate is refused: its camera would not be finite
HEADLIGHT = Light(position=(0.0, 0.0, 1.0, 0.0), space="camera")


def wants(scene: Scene) -> tuple[bool, bool]:
    """(fit the camera, add the headlight) for the scene as the user wrote it (before its files
    add lights): only when it names neither a camera nor lights."""
    given = scene.model_fields_set
    bare = bool(scene.meshes) and "camera" not in given and "lights" not in given
    return bare, bare and not scene.is_gl


def bounds(scene: Scene) -> tuple[np.ndarray, np.ndarray] | None:
    """(min, max) corners of the world-space box around every mesh's model-space box (exact
    for translations and scales; a rotated mesh's box is the box around its rotated box), or
    None without meshes."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for i, mesh in enumerate(scene.meshes):
        box = _model_box(mesh, scene.base_dir, f"meshes.{i}")
        if box is None:
            continue
        corners = np.array([[x, y, z, 1.0] for x in (box[0][0], box[1][0])
                            for y in (box[0][1], box[1][1]) for z in (box[0][2], box[1][2])])
        world = (corners @ mesh.transform.to_matrix().T)[:, :3]
        lo, hi = np.minimum(lo, world.min(0)), np.maximum(hi, world.max(0))
    return None if not np.all(np.isfinite(lo)) else (lo, hi)


def _box(pos: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    return (pos.min(0), pos.max(0)) if len(pos) else None


@functools.lru_cache(maxsize=BOX_CACHE_ENTRIES)
def _file_box(path: str, mtime_ns: int, size: int) -> tuple[np.ndarray, np.ndarray] | None:
    """A mesh file's model-space box, from its parts as loaded (no normals made: for a large
    file that is most of building it); kept by name, modification time and size."""
    found = meshfiles.parts(meshfiles.load(Path(path)))
    return _box(np.concatenate([np.asarray(p.vertices, np.float64) for p in found]))


def _model_box(mesh: Mesh, base_dir: str | None, where: str):
    if mesh.vertices is not None:
        return _box(np.asarray(mesh.vertices, np.float64))
    if mesh.file is not None:
        path = resolve(mesh.file, base_dir, f"{where}.file")
        try:
            st = path.stat()
            return _file_box(str(path), st.st_mtime_ns, st.st_size)
        except Exception:  # let build say what is wrong with the file, as the renderers do
            pass
    return _box(geometry.build(mesh, base_dir, where).positions)


def fitted_camera(lo: np.ndarray, hi: np.ndarray, aspect: float) -> Camera:
    """The three-quarter view of the box [lo, hi] (see the module docstring)."""
    c = (lo + hi) / 2
    az, el = math.radians(AZIMUTH), math.radians(ELEVATION)
    d = np.array([math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az)])
    right = np.cross(-d, (0.0, 1.0, 0.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, -d)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])]) - c
    x, y, z = np.abs(corners @ right), np.abs(corners @ up), corners @ d
    tan_y = math.tan(math.radians(FOVY) / 2) * FILL
    dist = float(np.max(z + np.maximum(x / (aspect * tan_y), y / tan_y)))
    if dist <= float(np.max(z)):  # a box of no size: a unit distance
        dist = float(np.max(z)) + 1.0
    depth = dist - z  # each corner's distance in front of the eye
    return Camera(eye=tuple((c + dist * d).tolist()), center=tuple(c.tolist()),
                  up=(0.0, 1.0, 0.0), fovy=FOVY, near=float(depth.min()) / 2,
                  far=2 * float(depth.max()))


def defaults(written: Scene, prepared: Scene) -> dict:
    """The fields :func:`apply` sets on ``prepared``: ``camera`` and ``lights``, where
    :func:`wants` says so for ``written`` (the scene before preparation)."""
    fit, light = wants(written)
    out: dict = {}
    if fit and (box := bounds(prepared)) is not None:
        aspect = prepared.render.width / prepared.render.height
        with np.errstate(all="ignore"):
            fine = np.all(np.isfinite(box)) and np.all(np.abs(box) < MAX_FRAMED)
        if not fine:  # (a camera fitted to it would not be finite)
            raise SceneError(f"meshes: their box {box[0].tolist()} .. {box[1].tolist()} is too "
                             f"large to fit a camera to (coordinates up to {MAX_FRAMED:g}); "
                             f"give a camera")
        out["camera"] = fitted_camera(*box, aspect)
    if light and not prepared.lights:  # a glTF file's lights light it already
        out["lights"] = [HEADLIGHT]
    if fog_spans(written) and (box := bounds(prepared)) is not None:
        start, end = depth_range(*box, out.get("camera", prepared.camera))
        out["fog"] = prepared.fog.model_copy(update={"start": start, "end": end})
    return out


def fog_spans(written: Scene) -> bool:
    """A linear fog given without start and end, in the standard profile: it spans the
    meshes' depth range (OpenGL's start 0, end 1 would fog a scene a unit away to its colour;
    the gl profile keeps them)."""
    fog = written.fog
    return (fog is not None and fog.mode == "linear" and not written.is_gl
            and not {"start", "end"} & fog.model_fields_set)


def depth_range(lo: np.ndarray, hi: np.ndarray, camera: Camera) -> tuple[float, float]:
    """The eye depths (along the view axis) of the nearest and the farthest corner of the box
    [lo, hi], the nearest at least 0; a box of no depth gets a unit range."""
    eye = np.asarray(camera.eye, np.float64)
    ahead = np.asarray(camera.center, np.float64) - eye
    ahead /= np.linalg.norm(ahead)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    depth = (corners - eye) @ ahead
    start = max(float(depth.min()), 0.0)
    end = float(depth.max())
    return start, end if end > start else start + 1.0


def added(written: Scene, prepared: Scene) -> dict:
    """What :func:`apply` added to ``prepared`` (its camera, headlight and fog range), for
    ``written``."""
    fit, _ = wants(written)
    out: dict = {"camera": prepared.camera} if fit else {}
    if any(light is HEADLIGHT for light in prepared.lights):
        out["lights"] = [HEADLIGHT]
    if fog_spans(written):
        out["fog"] = prepared.fog
    return out


def apply(written: Scene, prepared: Scene) -> Scene:
    """``prepared`` with the fitted camera and the headlight, when ``written`` wants them."""
    update = defaults(written, prepared)
    return prepared.model_copy(update=update) if update else prepared
