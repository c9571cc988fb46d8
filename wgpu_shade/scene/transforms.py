"""4×4 matrices in float64, OpenGL conventions (column vectors, right-handed eye space looking
down -z), with clip-space depth mapped to WebGPU's [0, 1] instead of OpenGL's [-1, 1].  Window
depth is the same number either way: OpenGL's glDepthRange(0, 1) maps its [-1, 1] onto [0, 1]."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

# Camera and Transform are duck-typed (their fields only), so this module needs nothing of
# schema.py, which imports it
Camera = Transform = Any


def look_at(eye, center, up) -> np.ndarray:
    """gluLookAt."""
    eye, center, up = (np.asarray(v, np.float64) for v in (eye, center, up))
    f = center - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fovy_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """gluPerspective with z_ndc in [0, 1]."""
    f = 1.0 / math.tan(math.radians(fovy_deg) / 2)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = far / (near - far)
    m[2, 3] = near * far / (near - far)
    m[3, 2] = -1.0
    return m


def ortho(left: float, right: float, bottom: float, top: float, near: float, far: float):
    """glOrtho with z_ndc in [0, 1]."""
    m = np.eye(4)
    m[0, 0] = 2 / (right - left)
    m[1, 1] = 2 / (top - bottom)
    m[2, 2] = -1 / (far - near)
    m[0, 3] = -(right + left) / (right - left)
    m[1, 3] = -(top + bottom) / (top - bottom)
    m[2, 3] = -near / (far - near)
    return m


# z_ndc -> 1 - z_ndc (reversed-Z): z' = w - z
REVERSE_Z = np.array([[1.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, -1, 1], [0, 0, 0, 1]])


def view_matrix(cam: Camera) -> np.ndarray:
    return look_at(cam.eye, cam.center, cam.up)


def projection_matrix(cam: Camera, aspect: float) -> np.ndarray:
    if cam.projection == "perspective":
        return perspective(cam.fovy, aspect, cam.near, cam.far)
    if cam.left is not None:
        return ortho(cam.left, cam.right, cam.bottom, cam.top, cam.near, cam.far)
    h = cam.height / 2
    return ortho(-h * aspect, h * aspect, -h, h, cam.near, cam.far)


def translation(t) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = t
    return m


def rotation(angle_deg: float, axis) -> np.ndarray:
    """glRotate."""
    axis = np.asarray(axis, np.float64)
    n = np.linalg.norm(axis)
    m = np.eye(4)
    if angle_deg == 0 or n == 0:
        return m
    x, y, z = axis / n
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    m[:3, :3] = [
        [x * x * (1 - c) + c, x * y * (1 - c) - z * s, x * z * (1 - c) + y * s],
        [y * x * (1 - c) + z * s, y * y * (1 - c) + c, y * z * (1 - c) - x * s],
        [x * z * (1 - c) - y * s, y * z * (1 - c) + x * s, z * z * (1 - c) + c],
    ]
    return m


def compose(t: Transform) -> np.ndarray:
    """The model matrix of a Transform: ``matrix`` if given, else T · R · S."""
    if t.matrix is not None:
        return np.asarray(t.matrix, np.float64)
    m = np.eye(4)
    m[:3, 3] = t.translate
    s = np.broadcast_to(np.asarray(t.scale, np.float64), 3)
    return m @ rotation(t.rotate[0], t.rotate[1:]) @ np.diag([*s, 1.0])


def normal_matrix(modelview: np.ndarray) -> np.ndarray:
    """Inverse transpose of the upper 3×3, as OpenGL transforms normals."""
    return np.linalg.inv(modelview[:3, :3]).T
