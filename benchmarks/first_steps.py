"""What the first-steps defaults and the new outputs cost (docs/guides/first-steps.md):

* the fitted camera's bounds: ``api.expand`` of a bare mesh file scene (fitted camera and
  headlight) against the same scene with its camera and lights written out, interleaved;
* each output format's encode time and file size for one 512 x 512 render.

    PYTHONPATH=. python benchmarks/first_steps.py [--repeats 7] [--triangles 200000]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import trimesh

from wgpu_shade import Renderer
from wgpu_shade.api import expand, resolved
from wgpu_shade.assets import framing
from wgpu_shade.encode import FORMATS, encode

FORMATS_TIMED = ("png", "png16", "exr", "exr32", "jpeg", "webp", "hdr", "eye_depth")


def _median_ms(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(1e3 * (time.perf_counter() - t))
    return statistics.median(times)


def bounds_cost(folder: Path, triangles: int, repeats: int) -> None:
    sub = next(s for s in range(8) if 20 * 4 ** s >= triangles or s == 7)
    mesh = trimesh.creation.icosphere(sub)
    mesh.vertices = mesh.vertices * [250, 150, 100] + [800, 300, -400]
    path = folder / "blob.ply"
    mesh.export(path)
    bare = {"meshes": [{"file": str(path)}]}
    written = resolved(bare).model_dump(mode="json", exclude={"base_dir"}, exclude_none=True)
    expand(bare), expand(written)  # the file loaded once (the loaders' caches) before timing
    a, b, c = [], [], []
    for _ in range(repeats):  # interleaved: the machine's load hits both alike
        framing._file_points.cache_clear()
        c.append(_median_ms(lambda: expand(bare), 1))  # the file's box computed
        a.append(_median_ms(lambda: expand(bare), 1))  # the box kept
        b.append(_median_ms(lambda: expand(written), 1))
    mc, ma, mb = (statistics.median(x) for x in (c, a, b))
    print(f"prepare, {len(mesh.faces)} triangles: bare (fitted camera + headlight) {mc:.1f} ms "
          f"with the file's box computed, {ma:.1f} ms with it kept; written out {mb:.1f} ms")
    r, size = Renderer(), {"width": 256, "height": 256}
    bare_r, written_r = {**bare, "render": size}, {**written, "render": size}
    r.render(bare_r), r.render(written_r)  # pipelines compiled, the mesh uploaded, box kept
    a, b = [], []
    for _ in range(repeats):
        a.append(_median_ms(lambda: r.render(bare_r), 1))
        b.append(_median_ms(lambda: r.render(written_r), 1))
    ma, mb = statistics.median(a), statistics.median(b)
    print(f"render 256x256: bare {ma:.1f} ms, written out {mb:.1f} ms, ratio {ma / mb:.2f}")


def encode_cost(repeats: int) -> None:
    scene = {"render": {"width": 512, "height": 512, "hdr": True, "depth": True},
             "meshes": [{"primitive": "sphere"}, {"primitive": "torus",
                                                  "transform": {"translate": [0, -1, 0]}}]}
    img = Renderer().render(scene)
    print(f"{'format':10} {'ms':>8} {'bytes':>9}")
    for fmt in FORMATS_TIMED:
        data = encode(img, fmt, img.scene.output)
        ms = _median_ms(lambda fmt=fmt: encode(img, fmt, img.scene.output), repeats)
        print(f"{fmt:10} {ms:8.2f} {len(data):9d}  ({FORMATS[fmt].suffix})")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--triangles", type=int, default=200_000)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as d:
        bounds_cost(Path(d), args.triangles, args.repeats)
    encode_cost(args.repeats)


if __name__ == "__main__":
    main()
