"""Defaults for a scene that says neither where to look from nor what lights it (a mesh file
dropped in as ``{"meshes": [{"file": "dragon.obj"}]}``): a camera fitted to the bounds of its
meshes, and in the standard profile a headlight.

The rule (:func:`wants`): only a scene with no ``camera`` key and no ``lights`` key gets them;
giving either keeps the other's plain default (camera at (0, 0, 5) looking at the origin; no
lights), so a scene that says anything of its view or lighting is rendered as written, never
reframed.  ``"lights": []`` gives a lights key too: no lights; a glTF file's own lights count as
lights (no headlight then); the gl profile keeps OpenGL's defaults (no light), though its
camera is fitted too.

The fitted camera (:func:`fitted_camera`): it looks from the three-quarter direction (azimuth
45°, elevation 30°: d = (cos 30° sin 45°, sin 30°, cos 30° cos 45°)), with +y up and fovy 45°,
at the middle of the meshes' silhouette, from the least distance along d at which every vertex
(:func:`model_points`: all of them, or for a large mesh a subsample with its extremes) lies
within the middle 90 % of the frame (both ways, for the image's aspect ratio): the silhouette,
not its bounding box, fills the frame along the limiting axis.  near is half the distance to
the nearest vertex, far twice the distance to the farthest (along the view axis).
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
BOX_CACHE_ENTRIES = 64  # mesh files whose framing points are kept (at most 4148 each, 100 KiB)
MAX_POINTS = 4096  # a mesh's vertices stand for it in framing up to this many (model_points)
CENTRING_STEPS = 3  # fit, look at the silhouette's middle, fit again: converged to < 0.1 %
# the 26 directions of model_points' extremes (unnormalised: the box's faces, edges, corners)
DIRECTIONS = np.array([(x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1)
                       if (x, y, z) != (0, 0, 0)], np.float64)
MAX_FRAMED = 1e30  # a box with a larger coordinate is refused: its camera would not be finite
HEADLIGHT = Light(position=(0.0, 0.0, 1.0, 0.0), space="camera")


def wants(scene: Scene) -> tuple[bool, bool]:
    """(fit the camera, add the headlight) for the scene as the user wrote it (before its files
    add lights): only when it names neither a camera nor lights."""
    given = scene.model_fields_set
    bare = bool(scene.meshes) and "camera" not in given and "lights" not in given
    return bare, bare and not scene.is_gl


def points(scene: Scene) -> np.ndarray | None:
    """World-space points whose hull is the meshes' (:func:`model_points` of each mesh under
    its transform), or None without meshes."""
    found = []
    for i, mesh in enumerate(scene.meshes):
        pts = _model_points(mesh, scene.base_dir, f"meshes.{i}")
        if pts is not None:
            m = mesh.transform.to_matrix()
            found.append(pts @ m[:3, :3].T + m[:3, 3])
    return np.concatenate(found) if found else None


def bounds(scene: Scene) -> tuple[np.ndarray, np.ndarray] | None:
    """(min, max) corners of the world-space box around the meshes, or None without meshes."""
    pts = points(scene)
    return None if pts is None else (pts.min(0), pts.max(0))


def model_points(pos: np.ndarray) -> np.ndarray | None:
    """Points standing for a mesh's vertices in framing: all of them up to MAX_POINTS, else an
    even subsample plus the extreme vertex along each of 26 directions (the box's faces, edges
    and corners), so the silhouette's extent is kept within a few percent."""
    pos = np.asarray(pos, np.float64).reshape(-1, 3)
    if len(pos) <= MAX_POINTS:
        return pos if len(pos) else None
    extremes = np.unique(np.concatenate([(pos @ DIRECTIONS.T).argmax(0),
                                         (pos @ DIRECTIONS.T).argmin(0)]))
    return np.concatenate([pos[:: len(pos) // MAX_POINTS + 1], pos[extremes]])


@functools.lru_cache(maxsize=BOX_CACHE_ENTRIES)
def _file_points(path: str, mtime_ns: int, size: int) -> np.ndarray | None:
    """A mesh file's :func:`model_points`, from its parts as loaded (no normals made: for a
    large file that is most of building it); kept by name, modification time and size."""
    found = meshfiles.parts(meshfiles.load(Path(path)))
    return model_points(np.concatenate([np.asarray(p.vertices, np.float64) for p in found]))


def _model_points(mesh: Mesh, base_dir: str | None, where: str) -> np.ndarray | None:
    if mesh.vertices is not None:
        return model_points(mesh.vertices)
    if mesh.file is not None:
        path = resolve(mesh.file, base_dir, f"{where}.file")
        try:
            st = path.stat()
            return _file_points(str(path), st.st_mtime_ns, st.st_size)
        except Exception:  # let build say what is wrong with the file, as the renderers do
            pass
    return model_points(geometry.build(mesh, base_dir, where).positions)


def up_axis(scene: Scene, pts: np.ndarray) -> str:
    """The scene's ``up``; left out, z for a scene of STL files resting on z = 0 (its lowest
    point within 1 % of its size of the plane) and not on y = 0, else y."""
    if scene.up is not None:
        return scene.up
    stl = scene.meshes and all(str(m.file or "").lower().endswith(".stl") for m in scene.meshes)
    lo, hi = pts.min(0), pts.max(0)
    tol = 0.01 * float(np.linalg.norm(hi - lo))
    return "z" if stl and abs(lo[2]) <= tol and abs(lo[1]) > tol else "y"


def fitted_camera(pts: np.ndarray, aspect: float, up_axis: str = "y") -> Camera:
    """The three-quarter view of the points ``pts`` (see the module docstring), +y or +z up."""
    az, el = math.radians(AZIMUTH), math.radians(ELEVATION)
    d = np.array([math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az)])
    world_up = np.array([0.0, 1.0, 0.0])
    if up_axis == "z":  # the same view turned so that +y's role is +z's: (x, y, z) -> (x, -z, y)
        d, world_up = np.array([d[0], -d[2], d[1]]), np.array([0.0, 0.0, 1.0])
    right = np.cross(-d, world_up)
    right /= np.linalg.norm(right)
    up = np.cross(right, -d)
    c = (pts.min(0) + pts.max(0)) / 2
    tan_y = math.tan(math.radians(FOVY) / 2) * FILL
    for step in range(CENTRING_STEPS + 1):  # fit; look at the silhouette's middle; fit again
        rel = pts - c
        x, y, z = rel @ right, rel @ up, rel @ d
        dist = float(np.max(z + np.maximum(np.abs(x) / (aspect * tan_y), np.abs(y) / tan_y)))
        if dist <= float(np.max(z)):  # no size: a unit distance
            return _camera(c, d, float(np.max(z)) + 1.0, z, world_up)
        if step < CENTRING_STEPS:
            u, v = x / (dist - z), y / (dist - z)  # where they land: tangents of the view angle
            c = c + dist * ((u.max() + u.min()) / 2 * right + (v.max() + v.min()) / 2 * up)
    return _camera(c, d, dist, z, world_up)


def _camera(c: np.ndarray, d: np.ndarray, dist: float, z: np.ndarray,
            world_up: np.ndarray) -> Camera:
    depth = dist - z
    return Camera(eye=tuple((c + dist * d).tolist()), center=tuple(c.tolist()),
                  up=tuple(world_up.tolist()), fovy=FOVY, near=float(depth.min()) / 2,
                  far=2 * float(depth.max()))


def defaults(written: Scene, prepared: Scene) -> dict:
    """The fields :func:`apply` sets on ``prepared``: ``camera`` and ``lights``, where
    :func:`wants` says so for ``written`` (the scene before preparation)."""
    fit, light = wants(written)
    out: dict = {}
    pts = points(prepared) if fit else None
    if pts is not None and not np.all(np.isfinite(pts)):
        pts = None  # NaN or inf: the mesh's build names the vertex (no camera is fitted)
    if pts is not None:
        aspect = prepared.render.width / prepared.render.height
        if not np.all(np.abs(pts) < MAX_FRAMED):  # (a camera fitted to it would not be finite)
            box = (np.min(pts, 0).tolist(), np.max(pts, 0).tolist())
            raise SceneError(f"meshes: their box {box[0]} .. {box[1]} is too large to fit a "
                             f"camera to (coordinates up to {MAX_FRAMED:g}); give a camera")
        out["camera"] = fitted_camera(pts, aspect, up_axis(written, pts))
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
