"""The minimal floor: ``shared/bench/floor_minimal.py``'s pipeline, shader and frame, unchanged
but for taking the device and the cull mode as arguments (so it runs in the process that times
wgpu-shade), and ``scene()``: the same scene as a wgpu-shade scene dict.

One hand-written wgpu pipeline, 512x512, icosphere(5) = 20,480 triangles, 4 white point lights,
per-fragment Phong (R·V, shininess 30) with GL attenuation min(1 / (1 + 0.05 d + 0.01 d²), 1),
one interleaved vertex buffer, the material's constants written into the shader, render +
readback (``queue.read_texture``)."""

from __future__ import annotations

import contextlib

import numpy as np
import trimesh
import wgpu

W = H = 512
EYE_Z = 4.0

WGSL = """
struct Light { pos: vec4<f32>, color: vec4<f32> };
struct U { mvp: mat4x4<f32>, view: mat4x4<f32>, lights: array<Light, 8> };
@group(0) @binding(0) var<uniform> u: U;
override NL: u32 = 4u;
struct VO { @builtin(position) p: vec4<f32>, @location(0) wp: vec3<f32>,
            @location(1) n: vec3<f32> };
@vertex fn vs(@location(0) pos: vec3<f32>, @location(1) nrm: vec3<f32>) -> VO {
  var o: VO; o.p = u.mvp * vec4(pos, 1.); o.wp = pos; o.n = nrm; return o; }
@fragment fn fs(v: VO) -> @location(0) vec4<f32> {
  let N = normalize(v.n); let eye = vec3(0., 0., 4.); let V = normalize(eye - v.wp);
  var c = vec3(0.2) * vec3(1., 0.5, 0.2);
  for (var i = 0u; i < NL; i++) {
    let d = u.lights[i].pos.xyz - v.wp; let L = normalize(d);
    let ndl = max(dot(N, L), 0.); let R = reflect(-L, N);
    let s = select(0., pow(max(dot(R, V), 0.), 30.), ndl > 0.);
    let att = min(1. / (1. + 0.05 * length(d) + 0.01 * dot(d, d)), 1.);
    c += att * u.lights[i].color.rgb * (vec3(1., 0.5, 0.2) * ndl + vec3(0.5) * s); }
  return vec4(c, 1.); }
"""


def light_positions() -> list[list[float]]:
    return [[3 * float(np.cos(i)), 3 * float(np.sin(i)), 3.0] for i in range(4)]


FORMAT = wgpu.TextureFormat.rgba8unorm


def uniform_data() -> np.ndarray:
    """struct U's floats: the mvp and view matrices (column-major), then the 8 lights."""
    view = np.eye(4, dtype=np.float32)
    view[2, 3] = -EYE_Z
    mvp = _persp(np.radians(45), 1, 0.1, 100) @ view
    lights = np.zeros((8, 8), np.float32)
    for i, p in enumerate(light_positions()):
        lights[i, :4] = [*p, 1]
        lights[i, 4:] = [1, 1, 1, 0]
    return np.concatenate([mvp.T.ravel(), view.T.ravel(), lights.ravel()]).astype(np.float32)


def pipeline(device: wgpu.GPUDevice, module, layout, cull: str):
    """floor_minimal.py's render pipeline of ``module`` (entry points vs, fs)."""
    return device.create_render_pipeline(
        layout=layout,
        vertex={"module": module, "entry_point": "vs", "buffers": [{"array_stride": 24,
                "attributes": [{"format": "float32x3", "offset": 0, "shader_location": 0},
                               {"format": "float32x3", "offset": 12, "shader_location": 1}]}]},
        fragment={"module": module, "entry_point": "fs", "targets": [{"format": FORMAT}]},
        primitive={"topology": "triangle-list", "cull_mode": cull},
        depth_stencil={"format": "depth32float", "depth_write_enabled": True,
                       "depth_compare": "less"})


def scene(cull: str) -> dict:
    """The same scene for wgpu-shade: camera at (0, 0, 4), fovy 45, near 0.1, far 100; ambient
    0.2 x (1, 0.5, 0.2); white lights; Phong specular (R·V), local viewer; linear output on
    white."""
    return {
        "camera": {"eye": [0, 0, EYE_Z], "center": [0, 0, 0], "up": [0, 1, 0], "fovy": 45,
                   "near": 0.1, "far": 100},
        "render": {"width": W, "height": H, "shading": "phong", "specular": "phong",
                   "output": "linear", "cull": cull, "background": [1, 1, 1, 1]},
        "light_model": {"ambient": [0.2, 0.2, 0.2, 1], "local_viewer": True},
        "lights": [{"position": [*p, 1], "diffuse": [1, 1, 1, 1], "specular": [1, 1, 1, 1],
                    "constant_attenuation": 1, "linear_attenuation": 0.05,
                    "quadratic_attenuation": 0.01, "attenuation": "clamped"}
                   for p in light_positions()],
        "materials": {"m": {"ambient": [1, 0.5, 0.2, 1], "diffuse": [1, 0.5, 0.2, 1],
                            "specular": [0.5, 0.5, 0.5, 1], "shininess": 30}},
        "meshes": [{"primitive": "sphere", "subdivisions": 5, "material": "m"}],
    }


def _persp(fovy, aspect, near, far):
    t = 1 / np.tan(fovy / 2)
    return np.array([[t / aspect, 0, 0, 0], [0, t, 0, 0],
                     [0, 0, far / (near - far), near * far / (near - far)], [0, 0, -1, 0]],
                    np.float32)


class FloorMinimal:
    """floor_minimal.py's objects, made once; ``frame()`` is its frame (an RGBA uint8 image)."""

    def __init__(self, device: wgpu.GPUDevice, cull: str = "back", code: str = WGSL,
                 layout="auto", uniforms: np.ndarray | None = None) -> None:
        """``code``, ``layout``, ``uniforms``: floor_minimal's shader, its layout and its
        uniform data unless given (benchmarks/uniform_sources.py varies them)."""
        self.device = device
        m = trimesh.creation.icosphere(subdivisions=5)
        v = m.vertices.astype(np.float32)
        f = m.faces.astype(np.uint32)
        n = (v / np.linalg.norm(v, axis=1, keepdims=True)).astype(np.float32)
        self.count = len(f) * 3
        self.vb = device.create_buffer_with_data(
            data=np.hstack([v, n]).astype(np.float32).tobytes(), usage=wgpu.BufferUsage.VERTEX)
        self.ib = device.create_buffer_with_data(data=f.tobytes(), usage=wgpu.BufferUsage.INDEX)
        data = uniform_data() if uniforms is None else uniforms
        ub = device.create_buffer_with_data(data=data.tobytes(), usage=wgpu.BufferUsage.UNIFORM)
        sh = device.create_shader_module(code=code)
        self.tex = device.create_texture(
            size=(W, H, 1), format=FORMAT,
            usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC)
        self.dep = device.create_texture(size=(W, H, 1), format=wgpu.TextureFormat.depth32float,
                                         usage=wgpu.TextureUsage.RENDER_ATTACHMENT)
        self.pl = pipeline(device, sh, layout, cull)
        self.bg = device.create_bind_group(layout=self.pl.get_bind_group_layout(0),
                                           entries=[{"binding": 0, "resource": {"buffer": ub}}])

    def encode(self, enc, around=None) -> None:
        """floor_minimal.py's render pass into ``enc``; ``around(rp)``, a context manager, is
        entered just around the draw, its pipeline bound (benchmarks/frame_stats.py puts its
        query there, benchmarks/uniform_sources.py its immediates)."""
        rp = enc.begin_render_pass(
            color_attachments=[{"view": self.tex.create_view(), "load_op": "clear",
                                "store_op": "store", "clear_value": (1, 1, 1, 1)}],
            depth_stencil_attachment={"view": self.dep.create_view(), "depth_load_op": "clear",
                                      "depth_store_op": "store", "depth_clear_value": 1.0})
        rp.set_pipeline(self.pl)
        rp.set_bind_group(0, self.bg)
        with around(rp) if around else contextlib.nullcontext():
            rp.set_vertex_buffer(0, self.vb)
            rp.set_index_buffer(self.ib, "uint32")
            rp.draw_indexed(self.count)
        rp.end()

    def frame(self) -> np.ndarray:
        dev = self.device
        enc = dev.create_command_encoder()
        self.encode(enc)
        dev.queue.submit([enc.finish()])
        data = dev.queue.read_texture({"texture": self.tex, "origin": (0, 0, 0)},
                                      {"bytes_per_row": W * 4, "rows_per_image": H}, (W, H, 1))
        return np.frombuffer(data, np.uint8).reshape(H, W, 4)
