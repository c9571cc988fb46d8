"""Core frame-time benchmark: wgpu-shade against minimal hand-written wgpu pipelines (the
floors) and against the peers, pygfx and pyrender, all in one process, in alternating blocks
of frames.

The headline rows render ``benchmarks/floor_minimal.py``'s scene (512x512, icosphere(5) =
20,480 triangles, 4 point lights, per-fragment Phong with GL attenuation min(..., 1), render +
readback; cull none and back) with: ``floor_minimal`` itself, wgpu-shade (this checkout and, with
``--before REV``, an older commit's package in the same process), and the peers (settings:
``benchmarks/peer_pygfx.py``, ``benchmarks/peer_pyrender.py``).

The case rows render 512x512 under 4 point lights with Blinn-Phong: an icosphere of 20,480
triangles and the spot and teapot meshes, for shading flat / gouraud / phong and msaa 1 / 4.
"ours" is the wall time of ``Renderer.render`` (scene parse + render + readback into numpy).
The floor does per-fragment Blinn-Phong on the same triangles, as lean as floor_minimal: one
interleaved vertex buffer, the scene's lights and material written into the shader as
constants, one uniform (the matrices) written once, one pipeline, one draw, readback by
``queue.read_texture``; every ratio is ours / floor.

    PYTHONPATH=. python benchmarks/core.py --before a914f8e   # full run, writes docs/benchmarks/
    PYTHONPATH=. python benchmarks/core.py --quick            # smoke run, writes nothing
"""

from __future__ import annotations

import argparse
import csv
import gc
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
import wgpu

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks import floor_minimal, peer_pygfx, peer_pyrender  # noqa: E402
from benchmarks.common import (  # noqa: E402
    adapter_name,
    add_run_args,
    check_run_args,
    load_average,
    median_parts,
    pct,
    run_header,
)
from wgpu_shade import Renderer, Scene  # noqa: E402
from wgpu_shade.assets import geometry  # noqa: E402
from wgpu_shade.scene import transforms  # noqa: E402

MESH_DIR = ROOT / "examples" / "meshes"
SIZE = 512
PHONG_TARGET = 1.2  # per-fragment Phong: ours within this factor of the floor

LIGHTS = [  # world space, positional (w = 1)
    {"position": [-3, 3, 4, 1], "diffuse": [0.6, 0.5, 0.4], "specular": [0.6, 0.6, 0.6]},
    {"position": [3, 3, 4, 1], "diffuse": [0.3, 0.4, 0.6], "specular": [0.5, 0.5, 0.5]},
    {"position": [-3, -3, 4, 1], "diffuse": [0.3, 0.5, 0.3], "specular": [0.4, 0.4, 0.4]},
    {"position": [3, -2, 2, 1], "diffuse": [0.4, 0.3, 0.3], "specular": [0.5, 0.5, 0.5]},
]
MATERIAL = {"ambient": [0.2, 0.2, 0.2], "diffuse": [0.8, 0.6, 0.5],
            "specular": [0.7, 0.7, 0.7], "shininess": 32}


# -- scenes ---------------------------------------------------------------------------------
def fit_transform(path: Path, rotate: tuple[float, float, float, float]) -> dict:
    """translate / rotate / scale that centre the mesh's bounding box on the origin and put
    every vertex within the unit sphere, like the icosphere's."""
    v = np.asarray(trimesh.load(str(path), process=False, force="mesh").vertices, np.float64)
    scale = 1.0 / float(np.linalg.norm(v - (v.min(0) + v.max(0)) / 2, axis=1).max())
    w = scale * v @ transforms.rotation(rotate[0], rotate[1:])[:3, :3].T
    return {"translate": (-(w.min(0) + w.max(0)) / 2).tolist(), "rotate": list(rotate),
            "scale": scale}


def mesh_specs() -> dict[str, dict]:
    return {
        "icosphere": {"primitive": "sphere", "subdivisions": 5},
        "spot": {"file": str(MESH_DIR / "spot.obj"),
                 "transform": fit_transform(MESH_DIR / "spot.obj", (60, 0, 1, 0))},
        "teapot": {"file": str(MESH_DIR / "teapot.obj"),
                   "transform": fit_transform(MESH_DIR / "teapot.obj", (20, 1, 0, 0))},
    }


def scene_dict(mesh: dict, shading: str, msaa: int, output: str) -> dict:
    return {
        "camera": {"eye": [0, 0, 3], "center": [0, 0, 0], "up": [0, 1, 0], "fovy": 45},
        "render": {"width": SIZE, "height": SIZE, "shading": shading, "specular": "blinn",
                   "msaa": msaa, "output": output},
        "lights": LIGHTS,
        "materials": {"m": MATERIAL},
        "meshes": [{**mesh, "material": "m"}],
    }


# -- the floor ------------------------------------------------------------------------------
# Per-fragment Blinn-Phong with GL attenuation: the scene's lights (eye space) and material are
# written into the shader as constants (floor_minimal does the same with its material), so the
# fragment stage reads no uniform but the interpolated position and normal.
FLOOR_WGSL = """
struct U { projection: mat4x4<f32>, modelview: mat4x4<f32>, normal_matrix: mat4x4<f32> }
@group(0) @binding(0) var<uniform> u: U;

struct VOut { @builtin(position) clip: vec4<f32>, @location(0) p: vec3<f32>,
              @location(1) n: vec3<f32> }

@vertex
fn vs(@location(0) pos: vec3<f32>, @location(1) nrm: vec3<f32>) -> VOut {
    let eye = u.modelview * vec4<f32>(pos, 1.0);
    return VOut(u.projection * eye, eye.xyz, (u.normal_matrix * vec4<f32>(nrm, 0.0)).xyz);
}

fn light(n: vec3<f32>, v: vec3<f32>, p: vec3<f32>, pos: vec3<f32>, la: vec3<f32>,
         ld: vec3<f32>, ls: vec3<f32>, k: vec3<f32>) -> vec3<f32> {
    let d = pos - p;
    let dist = length(d);
    let l = d / dist;
    let att = 1.0 / (k.x + (k.y + k.z * dist) * dist);
    let ndl = dot(n, l);
    let spec = select(0.0, pow(max(dot(n, normalize(l + v)), 0.0), SHININESS), ndl > 0.0);
    return att * (KA * la + max(ndl, 0.0) * KD * ld + spec * KS * ls);
}

@fragment
fn fs(f: VOut) -> @location(0) vec4<f32> {
    let n = normalize(f.n);
    let v = normalize(-f.p);
    var c = KE + KA * GLOBAL_AMBIENT;
LIGHTS
    return vec4<f32>(c, ALPHA);
}
"""


def _v3(x) -> str:
    return "vec3<f32>({:.9g}, {:.9g}, {:.9g})".format(*(float(c) for c in x[:3]))


def floor_wgsl(scene: Scene) -> str:
    """The floor's shader for a validated scene (one mesh, positional lights)."""
    view = transforms.view_matrix(scene.camera)
    mat = scene.material_of(scene.meshes[0].material)
    consts = {"KE": _v3(mat.emission), "KA": _v3(mat.ambient), "KD": _v3(mat.diffuse),
              "KS": _v3(mat.specular), "SHININESS": f"{float(mat.shininess):.9g}",
              "GLOBAL_AMBIENT": _v3(scene.light_model.ambient),
              "ALPHA": f"{float(mat.diffuse[3]):.9g}"}
    calls = []
    for i, lt in enumerate(scene.lights):
        pos = view @ np.asarray(lt.position, np.float64)
        att = (lt.constant_attenuation, lt.linear_attenuation, lt.quadratic_attenuation)
        calls.append(f"    c += light(n, v, f.p, {_v3(pos[:3] / pos[3])}, {_v3(lt.ambient)}, "
                     f"{_v3(scene.light_diffuse(i))}, {_v3(scene.light_specular(i))}, "
                     f"{_v3(att)});")
    src = FLOOR_WGSL.replace("LIGHTS", "\n".join(calls))
    for k, v in consts.items():
        src = src.replace(k, v)
    return src


def floor_uniform(scene: Scene) -> bytes:
    """The floor's matrices (projection, modelview, normal matrix) for a validated scene."""
    view = transforms.view_matrix(scene.camera)
    proj = transforms.projection_matrix(scene.camera, scene.render.width / scene.render.height)
    mv = view @ scene.meshes[0].transform.to_matrix()
    nm = np.eye(4)
    nm[:3, :3] = transforms.normal_matrix(mv)
    return np.concatenate([np.ravel(p.T) for p in (proj, mv, nm)]).astype(np.float32).tobytes()


class Floor:
    """One pipeline, one uniform written once, one interleaved vertex buffer, one indexed draw;
    every object reused across frames; readback by queue.read_texture (as floor_minimal)."""

    def __init__(self, device: wgpu.GPUDevice, scene: Scene, samples: int):
        assert len(scene.meshes) == 1 and all(lt.position[3] != 0 for lt in scene.lights)
        md = geometry.build(scene.meshes[0], scene.base_dir)
        U, T = wgpu.BufferUsage, wgpu.TextureUsage
        self.device, self.samples = device, samples
        self.w, self.h = scene.render.width, scene.render.height
        interleaved = np.hstack([md.positions, md.normals]).astype(np.float32)
        self.vb = device.create_buffer_with_data(data=interleaved.tobytes(), usage=U.VERTEX)
        self.idx = device.create_buffer_with_data(data=md.faces.astype(np.uint32).tobytes(),
                                                  usage=U.INDEX)
        self.count = md.faces.size
        self.ubuf = device.create_buffer_with_data(data=floor_uniform(scene), usage=U.UNIFORM)
        module = device.create_shader_module(code=floor_wgsl(scene))
        layout = [{"array_stride": 24, "attributes": [
            {"format": "float32x3", "offset": 0, "shader_location": 0},
            {"format": "float32x3", "offset": 12, "shader_location": 1}]}]
        self.pipeline = device.create_render_pipeline(
            layout="auto",
            vertex={"module": module, "entry_point": "vs", "buffers": layout},
            primitive={"topology": "triangle-list", "cull_mode": "none"},
            depth_stencil={"format": "depth32float", "depth_write_enabled": True,
                           "depth_compare": "less"},
            multisample={"count": samples},
            fragment={"module": module, "entry_point": "fs",
                      "targets": [{"format": "rgba8unorm"}]},
        )
        self.bind = device.create_bind_group(
            layout=self.pipeline.get_bind_group_layout(0),
            entries=[{"binding": 0, "resource": {"buffer": self.ubuf}}])
        size = (self.w, self.h, 1)
        self.color = device.create_texture(size=size, format="rgba8unorm",
                                           usage=T.RENDER_ATTACHMENT | T.COPY_SRC)
        self.color_view = self.color.create_view()
        self.msaa_view = None
        if samples > 1:
            self.msaa_view = device.create_texture(size=size, format="rgba8unorm",
                                                   usage=T.RENDER_ATTACHMENT,
                                                   sample_count=samples).create_view()
        self.depth_view = device.create_texture(size=size, format="depth32float",
                                                usage=T.RENDER_ATTACHMENT,
                                                sample_count=samples).create_view()

    def frame(self) -> tuple[np.ndarray, dict[str, float]]:
        t0 = time.perf_counter()
        enc = self.device.create_command_encoder()
        ms = self.samples > 1
        rp = enc.begin_render_pass(
            color_attachments=[{
                "view": self.msaa_view if ms else self.color_view,
                "resolve_target": self.color_view if ms else None,
                "clear_value": (0, 0, 0, 1), "load_op": "clear", "store_op": "store"}],
            depth_stencil_attachment={"view": self.depth_view, "depth_clear_value": 1.0,
                                      "depth_load_op": "clear", "depth_store_op": "store"})
        rp.set_pipeline(self.pipeline)
        rp.set_bind_group(0, self.bind)
        rp.set_vertex_buffer(0, self.vb)
        rp.set_index_buffer(self.idx, "uint32")
        rp.draw_indexed(self.count)
        rp.end()
        self.device.queue.submit([enc.finish()])
        t1 = time.perf_counter()
        data = self.device.queue.read_texture(
            {"texture": self.color, "origin": (0, 0, 0)},
            {"bytes_per_row": self.w * 4, "rows_per_image": self.h}, (self.w, self.h, 1))
        img = np.frombuffer(data, np.uint8).reshape(self.h, self.w, 4)
        t2 = time.perf_counter()
        return img, {"encode": 1e3 * (t1 - t0), "gpu_and_readback": 1e3 * (t2 - t1)}


# -- measurement ----------------------------------------------------------------------------
@dataclass
class Case:
    mesh: str
    shading: str
    msaa: int
    output: str = "linear"


@dataclass
class Row:
    case: Case
    triangles: int
    ours: list[float]  # wall ms per frame
    floor: list[float]
    ours_cpu: list[float]  # process CPU ms per frame
    floor_cpu: list[float]
    ours_parts: dict[str, float]  # medians of Image.info["ms"]
    floor_parts: dict[str, float]
    diff: float | None  # mean |ours - floor| in 8-bit units (phong only: same equation)

    @property
    def ratio(self) -> float:
        return statistics.median(self.ours) / statistics.median(self.floor)

    @property
    def cpu_ratio(self) -> float:
        return statistics.median(self.ours_cpu) / statistics.median(self.floor_cpu)


# renders one frame: its colour and its timings in ms by part
RenderOnce = Callable[[], tuple[np.ndarray, dict[str, float]]]


def timed(fn: RenderOnce, n: int, wall: list[float], cpu: list[float],
          parts: list[dict]) -> np.ndarray:
    """Run ``n`` frames, appending wall ms and process CPU ms (all threads, lavapipe's
    included: less sensitive than wall time to other processes on the machine)."""
    img = None
    for _ in range(n):
        c, t = time.process_time(), time.perf_counter()
        img, p = fn()
        wall.append(1e3 * (time.perf_counter() - t))
        cpu.append(1e3 * (time.process_time() - c))
        parts.append(p)
    return np.array(img)  # a copy: Image.color can alias the renderer's readback buffer


def run_case(renderer: Renderer, floor: Floor, spec: dict, case: Case, frames: int,
             warmup: int, block: int) -> Row:
    scene = scene_dict(spec, case.shading, case.msaa, case.output)

    def ours() -> tuple[np.ndarray, dict[str, float]]:
        im = renderer.render(scene)  # the dict, as a caller would pass it
        return im.color, im.info["ms"]

    for fn in (ours, floor.frame):
        timed(fn, warmup, [], [], [])
    times: dict[str, list[float]] = {"ours": [], "floor": []}
    cpu: dict[str, list[float]] = {"ours": [], "floor": []}
    parts: dict[str, list[dict]] = {"ours": [], "floor": []}
    imgs: dict[str, np.ndarray] = {}
    done, k = 0, 0
    while done < frames:  # alternating blocks, the order flipped each round (ABBA)
        n = min(block, frames - done)
        order = [("ours", ours), ("floor", floor.frame)]
        for name, fn in order if k % 2 == 0 else order[::-1]:
            gc.collect()
            imgs[name] = timed(fn, n, times[name], cpu[name], parts[name])
        done, k = done + n, k + 1
    fimg = imgs["floor"][..., :3]
    if fimg.mean() < 20 or (fimg.max(-1) > 0).mean() < 0.15:  # the floor must do real work
        raise RuntimeError(f"floor image looks empty (mean {fimg.mean():.1f}) for {case}")
    diff = None
    if case.shading == "phong" and case.output == "linear":
        diff = float(np.abs(imgs["ours"].astype(np.int16) - imgs["floor"]).mean())
    tris = renderer.render(scene).info["triangles"]
    return Row(case, tris, times["ours"], times["floor"], cpu["ours"], cpu["floor"],
               median_parts(parts["ours"]), median_parts(parts["floor"]), diff)


# -- the headline: floor_minimal's scene; ours, ours before, the peers-----------------------
@dataclass
class Headline:
    name: str
    baseline: str  # the floor's name: the column every ratio divides by
    wall: dict[str, list[float]]  # contender -> ms per frame
    cpu: dict[str, list[float]]  # contender -> process CPU ms per frame

    def med(self, who: str, cpu: bool = False) -> float:
        return statistics.median((self.cpu if cpu else self.wall)[who])

    def ratio(self, who: str, cpu: bool = False) -> float:
        return self.med(who, cpu) / self.med(self.baseline, cpu)


def interleaved(fns: dict[str, Callable[[], object]], frames: int, warmup: int,
                block: int) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """Wall and CPU ms per frame of each function, in blocks of ``block`` frames, the order of
    the functions reversed every other round."""
    for fn in fns.values():
        for _ in range(warmup):
            fn()
    wall: dict[str, list[float]] = {k: [] for k in fns}
    cpu: dict[str, list[float]] = {k: [] for k in fns}
    items, done, k = list(fns.items()), 0, 0
    while done < frames:
        n = min(block, frames - done)
        for name, fn in items if k % 2 == 0 else items[::-1]:
            gc.collect()
            for _ in range(n):
                c, t = time.process_time(), time.perf_counter()
                fn()
                wall[name].append(1e3 * (time.perf_counter() - t))
                cpu[name].append(1e3 * (time.process_time() - c))
        done, k = done + n, k + 1
    return wall, cpu


def headline(renderer: Renderer, before, frames: int, warmup: int, block: int,
             peers: bool = True) -> list[Headline]:
    """floor_minimal's scene (cull none, back) and the core icosphere Phong case, each with its
    floor, ours, ours before (when given) and the peers (those installed, when ``peers``)."""
    rows = []
    specs = [(f"floor_minimal scene, cull {c}", "floor_minimal", floor_minimal.scene(c),
              floor_minimal.FloorMinimal(renderer.device, c).frame) for c in ("none", "back")]
    core = scene_dict(mesh_specs()["icosphere"], "phong", 1, "linear")
    specs.append(("core icosphere(5), Blinn–Phong", "core floor", core,
                  Floor(renderer.device, Scene.parse(core), 1).frame))
    for name, baseline, scene, floor in specs:
        values = {**scene, "render": {**scene["render"], "specialize": "values"}}
        fns: dict[str, Callable[[], object]] = {
            baseline: floor, "ours": lambda scene=scene: renderer.render(scene),
            "ours values": lambda values=values: renderer.render(values)}
        if before is not None:
            fns["ours before"] = lambda scene=scene: before.render(scene)
        for peer, module in PEERS.items():
            if peers and module.available():
                fns[peer] = module.frame_for(scene)
        wall, cpu = interleaved(fns, frames, warmup, block)
        row = Headline(name, baseline, wall, cpu)
        print(f"{name:38s} " + "  ".join(f"{k} {row.med(k):.2f} ms" for k in fns),
              file=sys.stderr)
        rows.append(row)
    return rows


PEERS = {"pygfx": peer_pygfx, "pyrender": peer_pyrender}  # each: available, frame_for, settings
HEADLINE_WHO = ("ours before", "ours", "ours values", *PEERS)
# ours values: the same scene with render.specialize = values (its colours compiled in)


def headline_markdown(rows: list[Headline]) -> list[str]:
    """One table: each contender's ms, and its ratio to the floor (wall, CPU); then each peer's
    time over ours and over ours values."""
    who = [w for w in HEADLINE_WHO if any(w in r.wall for r in rows)]
    peers = [p for p in PEERS if p in who]
    ours = [w for w in who if w not in PEERS]
    pairs = [(p, w) for p in peers for w in ("ours", "ours values") if w in who]
    out = ["| scene | floor | floor ms | " + " | ".join(f"{w} ms" for w in who) + " | "
           + " | ".join(f"{w} / floor (wall, CPU)" for w in ours)
           + "".join(f" | {p} / {w} (wall, CPU)" for p, w in pairs) + " |",
           "|---|---|---:|" + "---:|" * (len(who) + len(ours) + len(pairs))]
    for r in rows:
        cells = [r.name, r.baseline, f"{r.med(r.baseline):.2f}"]
        cells += [f"{r.med(w):.2f}" if w in r.wall else "–" for w in who]
        cells += [f"**{r.ratio(w):.2f}×**, {r.ratio(w, True):.2f}×" if w in r.wall else "–"
                  for w in ours]
        cells += [f"{r.med(p) / r.med(w):.2f}×, {r.med(p, True) / r.med(w, True):.2f}×"
                  if p in r.wall and w in r.wall else "–" for p, w in pairs]
        out.append("| " + " | ".join(cells) + " |")
    return out


def headline_csv(rows: list[Headline]) -> list[dict[str, object]]:
    return [{"scene": r.name, "contender": who, "wall_median_ms": f"{r.med(who):.3f}",
             "cpu_median_ms": f"{r.med(who, True):.3f}", "ratio_to_floor": f"{r.ratio(who):.3f}",
             "frames": len(r.wall[who])} for r in rows for who in r.wall]


# -- output ---------------------------------------------------------------------------------
def summary(r: Row) -> dict[str, object]:
    """One CSV row: the case, then wall / CPU statistics in ms, then the breakdowns."""
    med = statistics.median
    o, f = r.ours, r.floor
    nums = {
        "ours_median_ms": med(o), "ours_p10_ms": pct(o, 10), "ours_p90_ms": pct(o, 90),
        "ours_min_ms": min(o), "ours_max_ms": max(o),
        "floor_median_ms": med(f), "floor_p10_ms": pct(f, 10), "floor_p90_ms": pct(f, 90),
        "ratio": r.ratio,
        "ours_cpu_median_ms": med(r.ours_cpu), "floor_cpu_median_ms": med(r.floor_cpu),
        "cpu_ratio": r.cpu_ratio,
        **{f"ours_{k}_ms": v for k, v in r.ours_parts.items() if k != "total"},
        **{f"floor_{k}_ms": v for k, v in r.floor_parts.items()},
    }
    c = r.case
    return {"mesh": c.mesh, "triangles": r.triangles, "shading": c.shading, "msaa": c.msaa,
            "output": c.output, **{k: f"{v:.3f}" for k, v in nums.items()},
            "mean_abs_diff_8bit": "" if r.diff is None else f"{r.diff:.3f}", "frames": len(o)}


NOTE = (
    "ms per frame at 512×512, 4 point lights, Blinn–Phong. *ours*: wall time of "
    "`Renderer.render` (scene dict in, numpy image out). *floor*: per-fragment Blinn–Phong "
    "whatever the row's shading, on the row's mesh and msaa. *ratio*: ours / floor medians; "
    "*cpu ratio*: the same for process CPU time per frame (all threads, lavapipe's included; "
    "less sensitive to other load on the machine). *prep / enc / gpu+read*: medians of "
    "`Image.info[\"ms\"]`; the floor's *enc* is encode + submit, its *gpu+read* wait + readback. "
    "*Δ*: mean |ours − floor| in 8-bit units where both evaluate the same equation."
)
COLUMNS = [  # markdown header, cell
    ("mesh", lambda r, s: s["mesh"]),
    ("tris", lambda r, s: f"{r.triangles:,}"),
    ("shading", lambda r, s: s["shading"]),
    ("msaa", lambda r, s: s["msaa"]),
    ("out", lambda r, s: s["output"]),
    ("ours median", lambda r, s: f"{statistics.median(r.ours):.2f}"),
    ("ours p10–p90", lambda r, s: f"{pct(r.ours, 10):.2f}–{pct(r.ours, 90):.2f}"),
    ("floor median", lambda r, s: f"{statistics.median(r.floor):.2f}"),
    ("floor p10–p90", lambda r, s: f"{pct(r.floor, 10):.2f}–{pct(r.floor, 90):.2f}"),
    ("ratio", lambda r, s: f"**{r.ratio:.2f}×**"),
    ("cpu ratio", lambda r, s: f"{r.cpu_ratio:.2f}×"),
    ("prep", lambda r, s: f"{r.ours_parts['prepare']:.2f}"),
    ("enc", lambda r, s: f"{r.ours_parts['encode']:.2f}"),
    ("gpu+read", lambda r, s: f"{r.ours_parts['gpu_and_readback']:.2f}"),
    ("floor enc", lambda r, s: f"{r.floor_parts['encode']:.2f}"),
    ("floor gpu+read", lambda r, s: f"{r.floor_parts['gpu_and_readback']:.2f}"),
    ("Δ", lambda r, s: "–" if r.diff is None else f"{r.diff:.2f}"),
]
LEFT = {"mesh", "shading", "out"}


HEADLINE_NOTE = (
    "ms per frame (medians, wall time; CPU: process CPU time, all threads, less sensitive to "
    "the other processes on the machine), one process, contenders in alternating blocks. "
    "*floor_minimal*: `benchmarks/floor_minimal.py` (the hand-written pipeline of the issue). "
    "*core floor*: this benchmark's floor (below). *ours before*: the `--before` commit's "
    "package, imported beside this one. {peers}"
)


def markdown(rows: list[Row], meta: dict[str, str], heads: list[Headline] | None = None) -> str:
    out = ["# Core benchmark: frame time against a minimal wgpu pipeline", ""]
    out += [f"- {k}: {v}" for k, v in meta.items()]
    if heads:
        peers = " ".join(f"*{p}*: {m.settings() if m.available() else 'not installed'}."
                         for p, m in PEERS.items())
        out += ["", "## Headline: the floor, ours before and after, the peers", "",
                HEADLINE_NOTE.format(peers=peers), ""]
        out += headline_markdown(heads)
        out += ["", "## Every case against the core floor", ""]
    out += ["", NOTE, ""]
    out.append("| " + " | ".join(h for h, _ in COLUMNS) + " |")
    out.append("|" + "|".join("---" if h in LEFT else "---:" for h, _ in COLUMNS) + "|")
    for r in rows:
        s = summary(r)
        out.append("| " + " | ".join(str(cell(r, s)) for _, cell in COLUMNS) + " |")
    target = [r for r in rows if r.case == Case("icosphere", "phong", 1)]
    if target:
        t = target[0]
        verdict = "met" if t.ratio <= PHONG_TARGET else "not met"
        out += ["", f"Target (icosphere, per-fragment Phong, msaa 1, within {PHONG_TARGET}× of "
                f"the floor): **{verdict}** ({t.ratio:.2f}× wall, {t.cpu_ratio:.2f}× CPU)."]
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_args(ap, frames=40)
    ap.add_argument("--block", type=int, default=5, help="frames per alternating block")
    ap.add_argument("--before", default=None,
                    help="also time this commit's package on the headline rows (e.g. a914f8e)")
    ap.add_argument("--no-peers", action="store_true", help="leave out pygfx and pyrender")
    ap.add_argument("--headline-only", action="store_true", help="only the headline rows")
    args = ap.parse_args(argv)
    out_dir = check_run_args(ap, args, quick_frames=5)

    renderer = Renderer()
    load0 = load_average()
    with tempfile.TemporaryDirectory() as tmp:
        before = None
        if args.before:
            from benchmarks.before_after import import_commit
            before = import_commit(args.before, Path(tmp)).Renderer()
        heads = headline(renderer, before, args.frames, args.warmup, args.block,
                         peers=not args.no_peers)
    rows = [] if args.headline_only else case_rows(renderer, args)
    meta = run_header(adapter_name(renderer.info), load=(load0, load_average()),
                      frames=f"{args.frames} timed + {args.warmup} warm-up per case, "
                             f"alternating blocks of {args.block}",
                      **({"before": args.before} if args.before else {}))
    md = markdown(rows, meta, heads)
    print(md)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "core.md").write_text(md)
        for name, table in (("core.csv", [summary(r) for r in rows]),
                            ("core_headline.csv", headline_csv(heads))):
            if table:
                with open(out_dir / name, "w", newline="") as fh:
                    w = csv.DictWriter(fh, fieldnames=list(table[0]))
                    w.writeheader()
                    w.writerows(table)
        print(f"wrote {out_dir / 'core.md'} and its csv files", file=sys.stderr)


def case_rows(renderer: Renderer, args: argparse.Namespace) -> list[Row]:
    specs = mesh_specs()
    cases = [Case(m, s, a) for m in specs for s in ("flat", "gouraud", "phong") for a in (1, 4)]
    cases.append(Case("icosphere", "phong", 1, "srgb"))  # the standard profile's default output
    floors: dict[tuple[str, int], Floor] = {}
    rows = []
    for case in cases:
        key = (case.mesh, case.msaa)
        if key not in floors:
            scene = Scene.parse(scene_dict(specs[case.mesh], "phong", case.msaa, "linear"))
            floors[key] = Floor(renderer.device, scene, case.msaa)
        row = run_case(renderer, floors[key], specs[case.mesh], case, args.frames, args.warmup,
                       args.block)
        print(f"{case.mesh:9} {case.shading:7} msaa {case.msaa} {case.output:6} "
              f"ours {statistics.median(row.ours):7.2f} ms  floor "
              f"{statistics.median(row.floor):7.2f} ms  {row.ratio:.2f}x", file=sys.stderr)
        rows.append(row)
    return rows


if __name__ == "__main__":
    main()
