"""Fingerprints: every example scene (the gallery, examples/contract.json, the CLI's default
scene) in every variant of the render settings, rendered small on this adapter and hashed, plus
the float64 reference of each scene as written.  A refactor that claims to change no pixel runs
it before and after and compares:

    python benchmarks/fingerprint.py --out /tmp/before.json
    ... change ...
    python benchmarks/fingerprint.py --check /tmp/before.json   # exit 1 and the list if any differ

A variant the scene refuses (msaa 4 with a transparency mode that needs 1, say) is fingerprinted
as its error's type, so a change in what is refused shows too."""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np

import wgpu_shade as ws
from wgpu_shade.cli import default_scene

ROOT = Path(__file__).resolve().parents[1]
SIZE = {"render.width": 96, "render.height": 72}
# one setting changed at a time from the scene as written (the scene's own value is "base")
VARIANTS: dict[str, dict] = {
    "base": {},
    **{f"shading={s}": {"render.shading": s} for s in ("flat", "gouraud", "phong")},
    **{f"specular={s}": {"render.specular": s} for s in ("phong", "blinn")},
    **{f"specialize={s}": {"render.specialize": v}
       for s, v in (("false", False), ("true", True), ("values", "values"))},
    **{f"precision={p}": {"render.precision": p} for p in ("f16", "f32", "f64")},
    **{f"transparency={t}": {"render.transparency": t}
       for t in ("none", "sorted", "weighted", "peel:3", "exact")},
    "msaa=4": {"render.msaa": 4},
    "interpolation=screen": {"render.interpolation": "screen"},
    "profile=gl": {"render.profile": "gl"},
    "output=linear": {"render.output": "linear"},
    "reversed_z=false": {"render.reversed_z": False},
    "cull=back": {"render.cull": "back"},
    "hdr+depth": {"render.hdr": True, "render.depth": True},
}


def scenes() -> dict[str, ws.Scene]:
    out = {"default": default_scene(),
           "contract": ws.Scene.parse(ROOT / "examples" / "contract.json")}
    for p in sorted((ROOT / "examples" / "gallery").glob("*.json")):
        if p.name != "gallery.json":
            out[p.stem] = ws.Scene.parse(p)
    return out


def digest(img: ws.Image) -> str:
    h = hashlib.sha256()
    for a in (img.color, img.hdr, img.depth):
        if a is not None:
            a = np.ascontiguousarray(a)
            h.update(f"{a.dtype}{a.shape}".encode())
            h.update(a.tobytes())
    return h.hexdigest()[:16]


def fingerprint(renderer: ws.Renderer, scene: ws.Scene, changes: dict) -> str:
    try:
        return digest(renderer.render(scene.update({**SIZE, **changes})))
    except Exception as e:  # noqa: BLE001 - the refusal is part of the fingerprint
        return f"error: {type(e).__name__}"


def run() -> dict[str, dict[str, str]]:
    renderer = ws.Renderer()
    out: dict[str, dict[str, str]] = {}
    for name, scene in scenes().items():
        out[name] = {v: fingerprint(renderer, scene, c) for v, c in VARIANTS.items()}
        try:
            out[name]["reference"] = digest(ws.render_reference(scene.update(SIZE)))
        except Exception as e:  # noqa: BLE001
            out[name]["reference"] = f"error: {type(e).__name__}"
        print(f"{name}: {len(out[name])} fingerprints", file=sys.stderr)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, help="write the fingerprints here (JSON)")
    ap.add_argument("--check", type=Path, help="compare with fingerprints written before")
    args = ap.parse_args()
    t0 = time.perf_counter()
    got = run()
    print(f"{sum(map(len, got.values()))} fingerprints in {time.perf_counter() - t0:.0f} s",
          file=sys.stderr)
    if args.out:
        args.out.write_text(json.dumps(got, indent=1, sort_keys=True))
    if args.check:
        want = json.loads(args.check.read_text())
        diff = [f"{s} / {v}: {want.get(s, {}).get(v)} -> {f}"
                for s, fs in got.items() for v, f in fs.items() if want.get(s, {}).get(v) != f]
        diff += [f"{s}: missing now" for s in want if s not in got]
        print("\n".join(diff) or "all fingerprints identical")
        return 1 if diff else 0
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
