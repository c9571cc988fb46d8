"""One frame's state, handed from step to step and to the passes: the uploaded meshes, their
model matrices, how they split between the opaque and the transparency pass, the render target,
and the variants (hashable, made once a frame / a mesh) that pick the pipelines."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..plan import Plan
from ..scene import Scene, transforms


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

    @classmethod
    def of(cls, scene: Scene, plan: Plan, fmt: str) -> FrameVariant:
        r = scene.render
        return cls(r.shading, r.precision, tuple(sorted(plan.constants.items())), r.msaa, fmt,
                   r.front_face, r.depth_test, r.depth_write, scene.reversed_z,
                   r.interpolation, plan.values.key if plan.values is not None else "")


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
    models: list[np.ndarray]  # per mesh: model matrix of its uploaded (centred) positions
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

    def transparent_rect(self) -> tuple[int, int, int, int]:
        """The window rectangle (x, y, w, h) holding every transparent mesh: the full-screen
        composites need run only there."""
        return self.screen_rect(self.transparent)

    def screen_rect(self, which: list[int]) -> tuple[int, int, int, int]:
        """The window rectangle (x, y, w, h) holding the meshes ``which`` (their bounding
        boxes; the whole window if one reaches behind the eye)."""
        w, h = self.target.width, self.target.height
        if not which:
            return 0, 0, 0, 0
        # every mesh's 8 bounding-box corners at once (a Python loop costs ~1 ms at 64 meshes)
        signs = np.array([[sx, sy, sz, 0] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        half = np.array([[*self.meshes[i].half_size, 1.0] for i in which])
        corners = signs[None] * half[:, None] + np.array([0, 0, 0, 1.0])  # (n, 8, 4)
        models = np.stack([self.models[i] for i in which])  # (n, 4, 4)
        clip = ((self.plan.projection @ self.plan.view @ models) @ corners.transpose(0, 2, 1)
                ).transpose(0, 2, 1).reshape(-1, 4)
        if (clip[:, 3] <= 1e-9).any():  # a corner at or behind the eye: no tight bound
            return 0, 0, w, h
        ndc = clip[:, :2] / clip[:, 3:]
        px = np.stack([(ndc[:, 0] + 1) * 0.5 * w, (1 - ndc[:, 1]) * 0.5 * h])
        lo, hi = np.minimum(px.min(1), [w, h]), np.maximum(px.max(1), 0)
        x0, y0 = (int(max(np.floor(v) - 1, 0)) for v in lo)
        x1, y1 = int(min(np.ceil(hi[0]) + 1, w)), int(min(np.ceil(hi[1]) + 1, h))
        return (x0, y0, max(x1 - x0, 0), max(y1 - y0, 0)) if x1 > x0 and y1 > y0 else (0, 0, 0, 0)

    @property
    def far_depth(self) -> float:
        """The depth clear value: the far plane's window depth."""
        return 0.0 if self.scene.reversed_z else 1.0

    @property
    def near_depth(self) -> float:
        return 1.0 - self.far_depth


def back_to_front(plan: Plan, models: list[np.ndarray], which: list[int]) -> list[int]:
    """Mesh indices ``which`` sorted farthest first by the eye depth of their bounding-box
    centres."""
    return sorted(which, key=lambda i: (plan.view @ models[i])[2, 3])  # more negative: farther


def _plain_translation(t) -> bool:
    """A Transform that is a translation only (no matrix, no rotation, unit scale)."""
    s = t.scale
    return (t.matrix is None and t.rotate[0] == 0
            and (s == 1 if isinstance(s, int | float) else all(x == 1 for x in s)))


def model_matrices(scene: Scene, meshes: list[GpuMesh]) -> list[np.ndarray]:
    """Each mesh's model matrix of its uploaded (centred) positions, ``transform.to_matrix()
    @ translation(centre)``.  The meshes whose transform only translates (most of a scene of
    many objects) are done in one numpy step: that product's translation column is
    ``(t + 0.0) + centre`` (its one non-zero sum, the identity block exact), the same bits
    as the matrix product gives."""
    n = len(meshes)
    out: list = [None] * n
    plain = [i for i, m in enumerate(scene.meshes) if _plain_translation(m.transform)]
    if plain:
        t = np.array([scene.meshes[i].transform.translate for i in plain], np.float64)
        c = np.array([meshes[i].center for i in plain], np.float64)
        stack = np.tile(np.eye(4), (len(plain), 1, 1))
        stack[:, :3, 3] = (t + 0.0) + c
        for k, i in enumerate(plain):
            out[i] = stack[k]
    for i, m in enumerate(scene.meshes):
        if out[i] is None:
            out[i] = m.transform.to_matrix() @ transforms.translation(meshes[i].center)
    return out
