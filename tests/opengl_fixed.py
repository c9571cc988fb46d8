"""Render a ``gl``-profile Scene with real fixed-function OpenGL: Mesa's OSMesa (software GL,
compatibility profile) through PyOpenGL.  The tests use it as an oracle that shares nothing with
wgpu_shade but the triangle arrays from ``wgpu_shade.assets.geometry.build``: camera, transforms,
normal matrix, light positions and spot directions, lighting, clamping, fog, flat/smooth shading
and rasterisation are all OpenGL's own.

Only what fixed-function GL has is accepted (Blinn specular, ``gl`` attenuation, linear output,
clamped colours, linear/exp/exp2 fog, flat/Gouraud shading, at most 8 lights, shininess and spot
exponent <= 128, no ``alpha`` override, no MSAA); anything else raises NotImplementedError.

Needs the Debian package ``libosmesa6`` and the pip package ``pyopengl``."""

from __future__ import annotations

import math
import os

import numpy as np

from wgpu_shade import Scene
from wgpu_shade.assets import geometry

# PyOpenGL picks its platform when OpenGL is first imported; OSMesa needs no display.
os.environ["PYOPENGL_PLATFORM"] = "osmesa"

try:
    from OpenGL import GL, arrays, osmesa

    IMPORT_ERROR: Exception | None = None
except Exception as e:  # ImportError, or PyOpenGL failing to load libOSMesa.so
    GL = arrays = osmesa = None
    IMPORT_ERROR = e


class OSMesaMissing(RuntimeError):
    pass


def available() -> None:
    """Raise OSMesaMissing (with the install hint) if OSMesa through PyOpenGL cannot be used."""
    if IMPORT_ERROR is not None:
        raise OSMesaMissing(f"OSMesa not found: apt-get install libosmesa6 "
                            f"(and pip install pyopengl) [{IMPORT_ERROR!r}]")
    from OpenGL import platform

    if type(platform.PLATFORM).__name__ != "OSMesaPlatform":
        raise OSMesaMissing("OSMesa not found: PyOpenGL was imported with another platform "
                            f"({type(platform.PLATFORM).__name__}); set PYOPENGL_PLATFORM=osmesa")
    try:  # PyOpenGL resolves functions lazily: only a call shows that libOSMesa works
        ctx = osmesa.OSMesaCreateContextExt(osmesa.OSMESA_RGBA, 24, 0, 0, None)
    except Exception as e:
        raise OSMesaMissing(f"OSMesa not found: apt-get install libosmesa6 [{e!r}]") from None
    if not ctx:
        raise OSMesaMissing("OSMesa not found: apt-get install libosmesa6 "
                            "[OSMesaCreateContextExt returned NULL]")
    osmesa.OSMesaDestroyContext(ctx)


def _look_at(eye, center, up) -> np.ndarray:
    """gluLookAt, written out from its manual page (GLU need not be installed)."""
    eye, center, up = (np.asarray(v, float) for v in (eye, center, up))
    f = (center - eye) / np.linalg.norm(center - eye)
    s = np.cross(f, up / np.linalg.norm(up))
    u = np.cross(s / np.linalg.norm(s), f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s / np.linalg.norm(s), u, -f
    t = np.eye(4)
    t[:3, 3] = -eye
    return m @ t


def _check(scene: Scene) -> None:
    r = scene.render
    bad = []
    if r.shading not in ("flat", "gouraud"):
        bad.append(f"shading {r.shading}")
    if r.specular != "blinn":
        bad.append("Phong (R.V)^n specular")
    if scene.output != "linear":
        bad.append(f"{scene.output} output")
    if not scene.clamp_color:
        bad.append("unclamped colours")
    if r.msaa != 1:
        bad.append("MSAA")
    if scene.fog_mode == "depth_cue":
        bad.append("depth_cue fog")
    if len(scene.lights) > 8:
        bad.append("more than 8 lights")
    for i, light in enumerate(scene.lights):
        if light.attenuation != "gl" and not light.directional:
            bad.append(f"lights.{i}.attenuation {light.attenuation}")
        if light.spot_exponent > 128:
            bad.append(f"lights.{i}.spot_exponent > 128")
    mats = [scene.material_of(m) for mesh in scene.meshes
            for m in (mesh.material, mesh.back_material)]
    if any(m.alpha is not None for m in mats):
        bad.append("material alpha")
    if any(m.shininess > 128 for m in mats):
        bad.append("shininess > 128")
    if bad:
        raise NotImplementedError("not fixed-function OpenGL: " + ", ".join(bad))


_DEPTH_FUNC = {"less": "GL_LESS", "less-equal": "GL_LEQUAL", "greater": "GL_GREATER",
               "greater-equal": "GL_GEQUAL", "equal": "GL_EQUAL", "not-equal": "GL_NOTEQUAL",
               "always": "GL_ALWAYS", "never": "GL_NEVER"}


def _material(face, m) -> None:
    GL.glMaterialfv(face, GL.GL_AMBIENT, m.ambient)
    GL.glMaterialfv(face, GL.GL_DIFFUSE, m.diffuse)
    GL.glMaterialfv(face, GL.GL_SPECULAR, m.specular)
    GL.glMaterialfv(face, GL.GL_EMISSION, m.emission)
    GL.glMaterialf(face, GL.GL_SHININESS, m.shininess)


def _draw(scene: Scene) -> None:
    r, cam = scene.render, scene.camera
    GL.glViewport(0, 0, r.width, r.height)
    GL.glClearColor(*scene.background)
    GL.glClearDepth(1.0)
    GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
    GL.glDisable(GL.GL_DITHER)  # on by default in GL; the GPU path never dithers
    GL.glEnable(GL.GL_DEPTH_TEST)
    GL.glDepthFunc(getattr(GL, _DEPTH_FUNC[r.depth_test]))
    GL.glDepthMask(GL.GL_TRUE if r.depth_write else GL.GL_FALSE)
    GL.glFrontFace(GL.GL_CCW if r.front_face == "ccw" else GL.GL_CW)
    if r.cull == "none":
        GL.glDisable(GL.GL_CULL_FACE)
    else:
        GL.glEnable(GL.GL_CULL_FACE)
        GL.glCullFace(GL.GL_BACK if r.cull == "back" else GL.GL_FRONT)
    GL.glShadeModel(GL.GL_FLAT if r.shading == "flat" else GL.GL_SMOOTH)
    # wgpu_shade always renormalises the eye-space normal before lighting; GL does so only
    # with GL_NORMALIZE (matters for scaled transforms).
    GL.glEnable(GL.GL_NORMALIZE)

    # projection: gluPerspective is glFrustum with these bounds; window depth = (z_ndc + 1) / 2
    aspect = r.width / r.height
    GL.glMatrixMode(GL.GL_PROJECTION)
    GL.glLoadIdentity()
    if cam.projection == "perspective":
        top = cam.near * math.tan(math.radians(cam.fovy) / 2)
        GL.glFrustum(-top * aspect, top * aspect, -top, top, cam.near, cam.far)
    elif cam.left is not None:
        GL.glOrtho(cam.left, cam.right, cam.bottom, cam.top, cam.near, cam.far)
    else:
        h = cam.height / 2
        GL.glOrtho(-h * aspect, h * aspect, -h, h, cam.near, cam.far)
    GL.glMatrixMode(GL.GL_MODELVIEW)
    view = _look_at(cam.eye, cam.center, cam.up)

    # lighting: every parameter of every light set explicitly (GL's own defaults not relied on)
    GL.glEnable(GL.GL_LIGHTING)
    GL.glLightModelfv(GL.GL_LIGHT_MODEL_AMBIENT, scene.light_model.ambient)
    GL.glLightModeli(GL.GL_LIGHT_MODEL_LOCAL_VIEWER, int(scene.local_viewer))
    GL.glLightModeli(GL.GL_LIGHT_MODEL_TWO_SIDE, int(scene.light_model.two_side))
    GL.glLightModeli(GL.GL_LIGHT_MODEL_COLOR_CONTROL, GL.GL_SINGLE_COLOR)
    for i in range(8):
        GL.glDisable(GL.GL_LIGHT0 + i)
    for i, light in enumerate(scene.lights):
        gi = GL.GL_LIGHT0 + i
        GL.glEnable(gi)
        GL.glLightfv(gi, GL.GL_AMBIENT, light.ambient)
        GL.glLightfv(gi, GL.GL_DIFFUSE, scene.light_diffuse(i))
        GL.glLightfv(gi, GL.GL_SPECULAR, scene.light_specular(i))
        GL.glLightf(gi, GL.GL_SPOT_EXPONENT, light.spot_exponent)
        GL.glLightf(gi, GL.GL_SPOT_CUTOFF, light.spot_cutoff)
        GL.glLightf(gi, GL.GL_CONSTANT_ATTENUATION, light.constant_attenuation)
        GL.glLightf(gi, GL.GL_LINEAR_ATTENUATION, light.linear_attenuation)
        GL.glLightf(gi, GL.GL_QUADRATIC_ATTENUATION, light.quadratic_attenuation)
        # position and spot direction are transformed by the modelview current at glLight time:
        # the view for a world-space light, the identity for a headlight (space "camera")
        if light.space == "world":
            GL.glLoadMatrixd(view.T)  # GL takes column-major
        else:
            GL.glLoadIdentity()
        GL.glLightfv(gi, GL.GL_POSITION, light.position)
        GL.glLightfv(gi, GL.GL_SPOT_DIRECTION, light.spot_direction)

    if scene.fog_mode == "none":
        GL.glDisable(GL.GL_FOG)
    else:
        f = scene.fog
        GL.glEnable(GL.GL_FOG)
        GL.glFogi(GL.GL_FOG_MODE, {"linear": GL.GL_LINEAR, "exp": GL.GL_EXP,
                                   "exp2": GL.GL_EXP2}[f.mode])
        GL.glFogfv(GL.GL_FOG_COLOR, f.color)
        GL.glFogf(GL.GL_FOG_START, f.start)
        GL.glFogf(GL.GL_FOG_END, f.end)
        GL.glFogf(GL.GL_FOG_DENSITY, f.density)
        # fog coordinate = the fragment's eye depth (Mesa: |z_e|, GL_EYE_PLANE_ABSOLUTE_NV)
        GL.glFogi(GL.GL_FOG_COORD_SRC, GL.GL_FRAGMENT_DEPTH)
        GL.glHint(GL.GL_FOG_HINT, GL.GL_NICEST)

    GL.glEnableClientState(GL.GL_VERTEX_ARRAY)
    GL.glEnableClientState(GL.GL_NORMAL_ARRAY)
    for mi, mesh in enumerate(scene.meshes):
        md = geometry.build(mesh, scene.base_dir, f"meshes.{mi}")
        GL.glLoadMatrixd(view.T)
        t = mesh.transform
        if t.matrix is not None:
            GL.glMultMatrixd(np.asarray(t.matrix, float).T)
        else:  # GL's own translate · rotate · scale
            GL.glTranslated(*t.translate)
            if t.rotate[0] != 0 and any(t.rotate[1:]):
                GL.glRotated(*t.rotate)
            GL.glScaled(*np.broadcast_to(np.asarray(t.scale, float), 3))
        GL.glDisable(GL.GL_COLOR_MATERIAL)
        _material(GL.GL_FRONT, scene.material_of(mesh.material))
        _material(GL.GL_BACK, scene.material_of(mesh.back_material or mesh.material))
        pos = np.ascontiguousarray(md.positions, np.float64)
        nrm = np.ascontiguousarray(md.normals, np.float64)
        idx = np.ascontiguousarray(md.faces, np.uint32).ravel()  # corner 3 provokes (GL_FLAT)
        GL.glVertexPointer(3, GL.GL_DOUBLE, 0, pos)
        GL.glNormalPointer(GL.GL_DOUBLE, 0, nrm)
        if md.colors is not None:
            # vertex colours replace ambient and diffuse of both sides, as in wgpu_shade
            GL.glColorMaterial(GL.GL_FRONT_AND_BACK, GL.GL_AMBIENT_AND_DIFFUSE)
            GL.glEnable(GL.GL_COLOR_MATERIAL)
            col = np.ascontiguousarray(md.colors, np.float64)
            GL.glEnableClientState(GL.GL_COLOR_ARRAY)
            GL.glColorPointer(4, GL.GL_DOUBLE, 0, col)
        GL.glDrawElements(GL.GL_TRIANGLES, len(idx), GL.GL_UNSIGNED_INT, idx)
        GL.glDisableClientState(GL.GL_COLOR_ARRAY)
        GL.glFinish()  # the client arrays above must outlive the draw


def render(scene: Scene | dict | str, depth: bool = False):
    """The scene through OSMesa: (H, W, 4) uint8 RGBA, row 0 at the top; with ``depth`` also the
    (H, W) float32 window depth (1 where nothing was drawn)."""
    available()
    scene = Scene.parse(scene)
    _check(scene)
    w, h = scene.render.width, scene.render.height
    ctx = osmesa.OSMesaCreateContextExt(osmesa.OSMESA_RGBA, 24, 0, 0, None)  # RGBA8, 24-bit Z
    buf = arrays.GLubyteArray.zeros((h, w, 4))  # the colour buffer OSMesa renders into
    try:
        if not osmesa.OSMesaMakeCurrent(ctx, buf, GL.GL_UNSIGNED_BYTE, w, h):
            raise RuntimeError("OSMesaMakeCurrent failed")
        _draw(scene)
        GL.glFinish()
        GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 1)
        raw = GL.glReadPixels(0, 0, w, h, GL.GL_RGBA, GL.GL_UNSIGNED_BYTE)
        color = np.frombuffer(raw, np.uint8).reshape(h, w, 4)[::-1].copy()  # GL: row 0 at bottom
        if depth:
            zraw = GL.glReadPixels(0, 0, w, h, GL.GL_DEPTH_COMPONENT, GL.GL_FLOAT)
            z = np.frombuffer(zraw, np.float32).reshape(h, w)[::-1].copy()
    finally:
        osmesa.OSMesaDestroyContext(ctx)
    return (color, z) if depth else color
