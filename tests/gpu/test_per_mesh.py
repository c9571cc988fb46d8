"""Cost per mesh (issue 14): many meshes are prepared and drawn as arrays, with the pass state
set once where meshes share it; the image stays what one mesh holding the same triangles gives,
and a frame never reuses what an earlier frame of a changed scene had."""

from __future__ import annotations

import numpy as np

from wgpu_shade import Scene
from wgpu_shade.assets import prepare
from wgpu_shade.assets.geometry import build
from wgpu_shade.gpu.frame import GpuMesh, model_matrices
from wgpu_shade.gpu.uniforms import draw_record, draw_records
from wgpu_shade.plan import make_plan
from wgpu_shade.scene import Material, Mesh, transforms

SIZE = 128


def _offsets(n: int) -> np.ndarray:
    k = np.arange(n)
    grid = np.stack([k % 10, (k // 10) % 10, k // 100], 1).astype(np.float64)
    return 2.0 * (grid - 4.5)  # odd integers: every vertex exact in f32 either way


def _scene(meshes: list[dict], light_x: float = 6.0) -> dict:
    # an axis-aligned camera: the view and every cube's translation are exact in f32, so the
    # separate and merged forms compute the same eye-space positions to the bit
    return {"camera": {"eye": [0, 0, 60], "center": [0, 0, 0], "fovy": 30, "near": 1,
                       "far": 200},
            "render": {"width": SIZE, "height": SIZE, "shading": "phong", "cull": "back"},
            "lights": [{"position": [light_x, 8, 40, 1], "specular": [0.5, 0.5, 0.5]},
                       {"position": [-20, -5, 30, 1], "diffuse": [0.3, 0.4, 0.9]}],
            "materials": {"m": {"diffuse": [0.8, 0.5, 0.3], "specular": [0.6, 0.6, 0.6],
                                "shininess": 20}},
            "meshes": meshes}


def _separate(n: int) -> list[dict]:
    return [{"primitive": "cube", "size": 1.0, "material": "m",
             "transform": {"translate": [float(x) for x in o]}} for o in _offsets(n)]


def _merged(n: int) -> list[dict]:
    md = build(Mesh(primitive="cube", size=1.0))
    offs = _offsets(n)
    return [{"vertices": (md.positions[None] + offs[:, None]).reshape(-1, 3).tolist(),
             "normals": np.tile(md.normals, (n, 1)).tolist(),
             "faces": (md.faces[None] + 24 * np.arange(n)[:, None, None]).reshape(-1, 3).tolist(),
             "material": "m"}]


def test_1000_separate_cubes_render_as_the_merged_mesh(renderer):
    """1000 cube meshes and one mesh of the same 12,000 triangles: the same image, bit for bit
    (0 LSB), and a lit one.  (The merged mesh's centre is the grid's, each cube's its own: the
    axis-aligned camera keeps both forms' f32 arithmetic exact.)"""
    sep = renderer.render(_scene(_separate(1000)))
    one = renderer.render(_scene(_merged(1000)))
    assert sep.info["triangles"] == one.info["triangles"] == 12_000
    assert sep.info["draw_calls"] == one.info["draw_calls"] == 1  # one instanced draw
    lit = sep.color[..., :3].max(-1) > 40
    assert lit.mean() > 0.15, "the cubes cover a good part of the image"
    assert np.array_equal(sep.color, one.color), (
        f"{int((sep.color != one.color).any(-1).sum())} pixels differ")


def test_repeated_frames_follow_changed_inputs(renderer):
    """Frames of scenes that share every mesh's buffers but move, recolour or relight them:
    each frame is what a fresh look gives, none left over from the frame before."""
    base = _scene(_separate(100))
    first = renderer.render(base).color
    moved = _scene(_separate(100))
    moved["meshes"][55]["transform"]["translate"][1] += 1.0
    recoloured = _scene(_separate(100))
    recoloured["materials"]["m"]["diffuse"] = [0.2, 0.7, 0.3]
    relit = _scene(_separate(100), light_x=-6.0)
    for changed in (moved, recoloured, relit):
        img = renderer.render(changed).color
        assert (img != first).any(-1).sum() > 20, "the change shows"
        again = renderer.render(base).color  # and back: the first frame's image exactly
        assert np.array_equal(again, first)


def test_model_matrices_are_the_matrix_products():
    """The vectorised translations equal ``to_matrix() @ translation(centre)`` in every bit
    (signed zeros included), and the other transforms still take that path."""
    rng = np.random.default_rng(7)
    special = [0.0, -0.0, 1e-30, -3.7, 1e20]

    def v() -> float:
        return (float(rng.choice(special)) if rng.random() < 0.3
                else float(rng.normal() * 10.0 ** rng.integers(-5, 6)))

    meshes, gms = [], []
    for i in range(300):
        t = {"translate": [v(), v(), v()]}
        if i % 7 == 0:
            t["rotate"] = [30.0, 0, 1, 0]
        if i % 11 == 0:
            t["scale"] = 2.0
        meshes.append({"primitive": "cube", "transform": t})
        gms.append(GpuMesh([], None, 0, False, 12, 1.0, np.array([v(), v(), v()]), np.ones(3)))
    scene = Scene.parse({"meshes": meshes})
    got = model_matrices(scene, gms)
    want = [m.transform.to_matrix() @ transforms.translation(g.center)
            for m, g in zip(scene.meshes, gms, strict=True)]
    assert all(a.tobytes() == b.tobytes() for a, b in zip(got, want, strict=True))


def test_draw_records_are_the_one_at_a_time_ones():
    """uniforms.draw_records (all meshes at once) writes the bytes draw_record writes mesh by
    mesh."""
    rng = np.random.default_rng(3)
    scene = Scene.parse({"camera": {"eye": [3, 4, 5], "center": [0, 0.3, 0]},
                         "meshes": [{"primitive": "cube"}]})
    plan = make_plan(prepare(scene))
    models = []
    for _ in range(200):
        m = np.eye(4)
        m[:3, :3] = rng.normal(size=(3, 3))
        m[:3, 3] = rng.normal(size=3) * 100
        models.append(m)
    many = draw_records(plan, np.stack(models), np.zeros(200, np.int64),
                        np.zeros(200, np.int64), np.arange(200) * 7)
    row = plan.material_index[Material()]
    for i, m in enumerate(models):
        assert many[i].tobytes() == draw_record(plan, m, row, row, i, 7 * i).tobytes()


def _one_rect(frame, i: int) -> tuple[int, int, int, int]:
    """A mesh's window rectangle as Frame.screen_rect computed it mesh by mesh (before
    screen_rects): its bounding box's corners projected, one pixel of margin."""
    w, h = frame.target.width, frame.target.height
    gm = frame.meshes[i]
    corners = np.array([[sx * gm.half_size[0], sy * gm.half_size[1], sz * gm.half_size[2], 1]
                        for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    clip = (frame.plan.projection @ frame.plan.view @ frame.models[i] @ corners.T).T
    if (clip[:, 3] <= 1e-9).any():
        return 0, 0, w, h
    ndc = clip[:, :2] / clip[:, 3:]
    px = np.stack([(ndc[:, 0] + 1) * 0.5 * w, (1 - ndc[:, 1]) * 0.5 * h])
    lo, hi = np.minimum(px.min(1), [w, h]), np.maximum(px.max(1), 0)
    x0, y0 = (int(max(np.floor(v) - 1, 0)) for v in lo)
    x1, y1 = int(min(np.ceil(hi[0]) + 1, w)), int(min(np.ceil(hi[1]) + 1, h))
    return (x0, y0, max(x1 - x0, 0), max(y1 - y0, 0)) if x1 > x0 and y1 > y0 else (0, 0, 0, 0)


def test_screen_rects_are_each_meshs_rectangle(renderer):
    """Frame.screen_rects (every mesh at once: the chunked pass's estimate) gives each mesh the
    rectangle a mesh-by-mesh projection gives, on screen, off screen, partly out, behind and
    around the eye (at z = 60)."""
    rng = np.random.default_rng(5)
    where = [*rng.normal(0, 12, (40, 3)), (0, 0, 60), (0, 0, 59.4), (200, 0, 0), (0, 0, 90),
             (13, 0, 0), (0, -14, 5)]
    meshes = [{"primitive": "cube", "size": float(rng.uniform(0.5, 3)),
               "transform": {"translate": [float(c) for c in p]}} for p in where]
    scene = Scene.parse(_scene(meshes))
    prepared = prepare(scene)
    frame = renderer._frame(prepared, make_plan(prepared))
    rects = frame.screen_rects(list(range(len(meshes)))).tolist()
    want = [_one_rect(frame, i) for i in range(len(meshes))]
    assert [tuple(r) for r in rects] == want
    assert (0, 0, SIZE, SIZE) in want  # (behind the eye: the whole window)
    assert sum(0 < r[2] * r[3] < SIZE * SIZE for r in want) > 30


def test_transform_check_skips_only_what_surely_passes():
    """The Transform validator's shortcut (T · S with every scale within 1e±50 is not built)
    accepts and refuses exactly what building the matrix and testing its determinant does."""
    from wgpu_shade.scene.schema import Transform

    scales = [1.0, -2.5, 1e-50, 1e50, 1e-51, 1e51, 1e-100, 1e-120, 0.0, -0.0, 1e-160, 1e160,
              (1.0, 0.0, 1.0), (1e-100, 1e-100, 1e-100), (1e-150, 1e-150, 1.0), (1e40, 1e-45, 3.0),
              (1e200, 1e-200, 1e-100)]
    for scale in scales:
        for rotate in ((0.0, 0.0, 0.0, 1.0), (30.0, 1.0, 0.0, 0.0)):
            built = Transform.model_construct(matrix=None, translate=(1.0, 2.0, 3.0),
                                              rotate=rotate, scale=scale)
            with np.errstate(over="ignore"):  # (1e160³: an infinite determinant passes)
                want = abs(np.linalg.det(transforms.compose(built)[:3, :3])) >= 1e-300
                try:
                    Transform(translate=(1.0, 2.0, 3.0), rotate=rotate, scale=scale)
                    got = True
                except ValueError:
                    got = False
            assert got == want, (scale, rotate)
