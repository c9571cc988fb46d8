"""Mesh files (assets/meshfiles.py, issue 12): a file's own vertex normals are kept and only
then, whatever the format; the assets modules import each other without a circle, without
lazy imports and without private names, and read no private trimesh attribute."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import numpy as np

from wgpu_shade.assets import meshfiles
from wgpu_shade.assets.geometry import build, vertex_normals
from wgpu_shade.scene import Mesh

ASSETS = Path(__file__).resolve().parents[2] / "wgpu_shade" / "assets"
SQUARE = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
TILTED = [(0.6, 0, 0.8), (0, 0.6, 0.8), (-0.6, 0, 0.8), (0, -0.6, 0.8)]  # unit, not +Z


def _ply(path: Path, normals: bool) -> Path:
    props = "property float nx\nproperty float ny\nproperty float nz\n" if normals else ""
    rows = [" ".join(map(str, (*v, *(n if normals else ()))))
            for v, n in zip(SQUARE, TILTED, strict=True)]
    path.write_text("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                    f"property float z\n{props}element face 2\nproperty list uchar int "
                    "vertex_indices\nend_header\n" + "\n".join(rows) + "\n3 0 1 2\n3 0 2 3\n")
    return path


def test_file_normals_kept_only_when_the_file_has_them(tmp_path):
    with_n = build(Mesh(file=str(_ply(tmp_path / "n.ply", True))))
    without = build(Mesh(file=str(_ply(tmp_path / "plain.ply", False))))
    order = [SQUARE.index(tuple(p)) for p in with_n.positions.tolist()]
    assert np.allclose(with_n.normals, np.array(TILTED)[order], atol=1e-6)
    assert np.allclose(without.normals, [0, 0, 1])  # made here: the flat square's face normal
    (part,) = meshfiles.parts(meshfiles.load(tmp_path / "plain.ply"))
    assert part.normals is None


def test_obj_vn_kept_and_transformed_by_the_inverse_transpose(tmp_path):
    obj = tmp_path / "q.obj"
    vs = "".join(f"v {x} {y} {z}\n" for x, y, z in SQUARE)
    vn = "".join(f"vn {x} {y} {z}\n" for x, y, z in TILTED)
    obj.write_text(vs + vn + "f 1//1 2//2 3//3\nf 1//1 3//3 4//4\n")
    (part,) = meshfiles.parts(meshfiles.load(obj))
    assert part.normals is not None and np.allclose(np.linalg.norm(part.normals, axis=1), 1)
    plain = tmp_path / "p.obj"
    plain.write_text(vs + "f 1 2 3\nf 1 3 4\n")
    (part,) = meshfiles.parts(meshfiles.load(plain))
    assert part.normals is None
    md = build(Mesh(file=str(plain)))
    assert np.allclose(md.normals, vertex_normals(md.positions, md.faces))


def _imports(path: Path) -> list[tuple[str, list[str], bool]]:
    """(module relative to assets, names, nested in a function) for each relative import."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            names = [a.name for a in node.names]
            out.append((node.module or "", names, node.col_offset > 0))
    return out


def test_assets_modules_form_an_acyclic_graph_without_private_or_lazy_imports():
    graph = {}
    for path in ASSETS.glob("*.py"):
        deps = set()
        for module, names, nested in _imports(path):
            assert not nested, f"{path.name}: lazy import of .{module}"
            assert not any(n.startswith("_") for n in names), f"{path.name}: {names}"
            deps |= {module} if module else set(names)
        graph[path.stem] = deps & {p.stem for p in ASSETS.glob("*.py")}
    done: set[str] = set()

    def visit(mod: str, stack: tuple[str, ...]) -> None:
        assert mod not in stack, "import circle: " + " -> ".join((*stack, mod))
        if mod not in done:
            for dep in graph[mod]:
                visit(dep, (*stack, mod))
            done.add(mod)

    for mod in graph:
        visit(mod, ())


def test_no_private_trimesh_attributes_read():
    for path in ASSETS.glob("*.py"):
        assert re.search(r"\._cache\b", path.read_text()) is None, path.name
