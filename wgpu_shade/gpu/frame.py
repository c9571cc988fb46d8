"""One frame's state, handed from step to step and to the passes: the uploaded meshes, their
model matrices, how they split between the opaque and the transparency pass, the render target,
and the variants (hashable, made once a frame / a mesh) that pick the pipelines."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from itertools import chain

import numpy as np

from ..assets import MaterialPairs
from ..plan import Plan
from ..plan.structs import wgsl_constants
from ..scene import Scene, transforms

MAX_UNIFORM_MATERIALS = wgsl_constants()["MAX_MATERIALS"]  # wgsl/structs.wgsl


@dataclass(frozen=True)
class MeshVariant:
    """What of a mesh changes its pipeline."""

    vertex_colors: bool
    textured: bool  # drawn with the texture shaders (wgsl/texture_map.wgsl)
    cull: str  # this frame's face culling
    two_side: bool  # and two-sided lighting


@dataclass
class GpuMesh:
    buffers: list  # position, normal, color, [shade point], uv
    index: object | None  # uint32 index buffer, None for de-indexed (flat) meshes
    count: int  # indices or vertices to draw
    vertex_colors: bool
    n_triangles: int
    min_vertex_alpha: float
    center: np.ndarray  # model-space bounding-box centre; buffers hold positions relative to it
    half_size: np.ndarray  # model-space bounding-box half extents
    textured: bool = False  # drawn with the texture shaders (wgsl/texture_map.wgsl)
    variant: MeshVariant | None = None  # set each frame: adds the scene's cull and two-side


@dataclass(frozen=True)
class FrameVariant:
    """What of a frame's scene changes its mesh pipelines (uniforms change none)."""

    shading: str
    precision: str
    constants: tuple  # the plan's override constants, sorted
    samples: int
    fmt: str  # colour target format
    front_face: str
    depth_test: str
    depth_write: bool
    reversed_z: bool
    interpolation: str = "perspective"  # render.interpolation: picks the mesh module
    values: str = ""  # render.specialize = values: the module's key (plan.baked); "": none
    many_materials: bool = False  # more than a uniform array holds: a storage array
    shadowed: bool = False  # some light has a shadow map (plan.shadows)

    @classmethod
    def of(cls, scene: Scene, plan: Plan, fmt: str) -> FrameVariant:
        r = scene.render
        return cls(r.shading, r.precision, tuple(sorted(plan.constants.items())), r.msaa, fmt,
                   r.front_face, r.depth_test, r.depth_write, scene.reversed_z,
                   r.interpolation, plan.values.key if plan.values is not None else "",
                   len(plan.materials) > MAX_UNIFORM_MATERIALS, plan.shadows is not None)


@dataclass
class Target:
    """A colour + depth target of one size, format and sample count, with its readback buffers.
    ``state`` holds what the passes keep for this target (their own textures and buffers): it
    goes when the target is evicted."""

    key: tuple
    width: int
    height: int
    color: object
    msaa: object | None
    depth: object
    bpp: int  # bytes per pixel of the colour format
    row: int  # readback row pitch (256-byte aligned)
    read: object
    color_view: object
    msaa_view: object | None
    depth_view: object
    depth_row: int = 0
    depth_read: object | None = None
    state: dict = field(default_factory=dict)


@dataclass
class Frame:
    """One render's state, handed to the passes."""

    scene: Scene
    plan: Plan
    meshes: list[GpuMesh]
    models: np.ndarray  # (meshes, 4, 4): each mesh's model matrix of its uploaded positions
    opaque: list[int]  # mesh indices drawn in the opaque pass
    transparent: list[int]  # mesh indices left to the transparency pass
    blended: list[int]  # mesh indices the opaque pass alpha-blends (transparency = sorted)
    target: Target
    fmt: str
    samples: int
    variant: FrameVariant
    info: dict = field(default_factory=dict)
    textures: list = field(default_factory=list)  # per mesh: its texture bind group or None
    depth_target: Target | None = None  # where the depth is read from (1-sample under MSAA)
    pairs: MaterialPairs | None = None  # the meshes' material references (assets.prepared)

    @functools.cached_property
    def _kinds(self) -> tuple[np.ndarray, list[GpuMesh]]:
        """Each mesh as an index into the frame's distinct GpuMesh objects (a thousand copies
        of one primitive share one), and those objects."""
        seen: dict = {}
        kinds = [seen.setdefault(id(gm), len(seen)) for gm in self.meshes]
        distinct = {id(gm): gm for gm in self.meshes}  # (in order of first appearance)
        return np.array(kinds, np.intp), list(distinct.values())

    def per_mesh(self, field: str, dtype=np.float64) -> np.ndarray:
        """A GpuMesh field of every mesh, one row a mesh (read once a distinct GpuMesh)."""
        kinds, distinct = self._kinds
        rows = np.array([getattr(gm, field) for gm in distinct], dtype)
        return rows[kinds] if len(distinct) else rows

    def triangles(self) -> np.ndarray:
        """Each mesh's triangle count, int64."""
        return self.per_mesh("n_triangles", np.int64)

    def transparent_rect(self) -> tuple[int, int, int, int]:
        """The window rectangle (x, y, w, h) holding every transparent mesh: the full-screen
        composites need run only there."""
        return self.screen_rect(self.transparent)

    def screen_rect(self, which: list[int]) -> tuple[int, int, int, int]:
        """The window rectangle (x, y, w, h) holding the meshes ``which`` (their bounding
        boxes; the whole window if one reaches behind the eye)."""
        if not which:
            return 0, 0, 0, 0
        return tuple(self._rects(self._clip_corners(which).reshape(1, -1, 4))[0].tolist())

    def screen_rects(self, which: list[int]) -> np.ndarray:
        """``screen_rect([i])`` for each mesh i of ``which`` at once: (n, 4) int64."""
        if not which:
            return np.zeros((0, 4), np.int64)
        return self._rects(self._clip_corners(which))

    def _clip_corners(self, which: list[int]) -> np.ndarray:
        """Each mesh's 8 bounding-box corners in clip space, (n, 8, 4), all at once (a Python
        loop costs ~1 ms at 64 meshes)."""
        signs = np.array([[sx, sy, sz, 0] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        half = np.ones((len(which), 4))
        half[:, :3] = self.per_mesh("half_size").reshape(-1, 3)[which]
        corners = signs[None] * half[:, None] + np.array([0, 0, 0, 1.0])  # (n, 8, 4)
        models = self.models[which]  # (n, 4, 4)
        return ((self.plan.projection @ self.plan.view @ models) @ corners.transpose(0, 2, 1)
                ).transpose(0, 2, 1)

    def _rects(self, clip: np.ndarray) -> np.ndarray:
        """The window rectangle of each group of clip-space points ``clip`` (n, k, 4), (n, 4)
        int64: one pixel of margin, clamped to the window, (0, 0, 0, 0) when off screen, the
        whole window where a point is at or behind the eye (no tight bound)."""
        w, h = self.target.width, self.target.height
        behind = (clip[..., 3] <= 1e-9).any(1)
        with np.errstate(divide="ignore", invalid="ignore"):  # (behind: replaced below)
            ndc = clip[..., :2] / clip[..., 3:]
        px = np.stack([(ndc[..., 0] + 1) * 0.5 * w, (1 - ndc[..., 1]) * 0.5 * h], 1)  # (n,2,k)
        lo, hi = np.minimum(px.min(2), [w, h]), np.maximum(px.max(2), 0)
        x0y0 = np.maximum(np.floor(lo) - 1, 0)
        x1y1 = np.minimum(np.ceil(hi) + 1, [w, h])
        on = ~behind & (x1y1 > x0y0).all(1)
        x0y0, x1y1 = np.where(on[:, None], x0y0, 0), np.where(on[:, None], x1y1, 0)
        out = np.concatenate([x0y0, x1y1 - x0y0], 1).astype(np.int64)
        out[behind] = (0, 0, w, h)
        return out

    @property
    def far_depth(self) -> float:
        """The depth clear value: the far plane's window depth."""
        return 0.0 if self.scene.reversed_z else 1.0

    @property
    def near_depth(self) -> float:
        return 1.0 - self.far_depth


def back_to_front(plan: Plan, models: np.ndarray, which: list[int]) -> list[int]:
    """Mesh indices ``which`` sorted farthest first by the eye depth of their bounding-box
    centres."""
    return sorted(which, key=lambda i: (plan.view @ models[i])[2, 3])  # more negative: farther


_UNIT = (1.0, 1.0, 1.0)


def _plain_translation(t) -> bool:
    """A Transform that is a translation only (no matrix, no rotation, unit scale; the scale
    is a number or a tuple once parsed, and anything else takes the general path)."""
    s = t.scale
    return t.matrix is None and t.rotate[0] == 0 and (s == 1 or s == _UNIT)


def model_matrices(scene: Scene, meshes: list[GpuMesh]) -> np.ndarray:
    """Each mesh's model matrix of its uploaded (centred) positions, ``transform.to_matrix()
    @ translation(centre)``, as an (n, 4, 4) float64 array.  The meshes whose transform only
    translates (most of a scene of many objects) are done in one numpy step: that product's
    translation column is ``(t + 0.0) + centre`` (its one non-zero sum, the identity block
    exact), the same bits as the matrix product gives."""
    n = len(meshes)
    out = np.empty((n, 4, 4))
    tfs = [m.transform for m in scene.meshes]
    plain = np.fromiter((_plain_translation(t) for t in tfs), bool, n)
    idx = np.flatnonzero(plain)
    if len(idx):
        pick = idx.tolist()  # (indexing lists by numpy integers is slower)
        t = np.fromiter(chain.from_iterable(tfs[i].translate for i in pick), np.float64,
                        3 * len(pick)).reshape(-1, 3)
        c = np.array([meshes[i].center for i in pick], np.float64).reshape(-1, 3)
        out[idx] = np.eye(4)
        out[idx, :3, 3] = (t + 0.0) + c
    for i in np.flatnonzero(~plain).tolist():
        out[i] = tfs[i].to_matrix() @ transforms.translation(meshes[i].center)
    return out
