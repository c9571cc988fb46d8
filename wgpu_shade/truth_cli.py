"""``wgpu-shade truth SCENE -o truth.exr``: the scene through the physical reference (Mitsuba 3,
``api.render_truth``): the HDR radiance as .exr / .npy, or an 8-bit .png in the scene's output
encoding; the Monte Carlo noise, the time and every conversion printed (``--strict`` refuses a
scene that needs one).  Exit status 2 for a bad scene or argument."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from .api import render_truth
from .image import Image, to_8bit
from .scene import Scene, SceneError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", type=Path, help="scene JSON file or mesh file")
    p.add_argument("-o", "--output", type=Path, default=Path("truth.exr"),
                   help=".exr or .npy: linear HDR radiance; .png: 8-bit (default truth.exr)")
    p.add_argument("--integrator", choices=["direct", "path"], default="direct",
                   help="direct: shadows and the BRDF; path: global illumination")
    p.add_argument("--spp", type=int, default=16, help="samples a pixel (two seeds each)")
    p.add_argument("--strict", action="store_true",
                   help="refuse a scene that needs a conversion (names the field)")
    p.add_argument("--report", type=Path, metavar="DIR",
                   help="instead: the decomposition of the classic model's distance to the "
                        "path-traced image, into DIR (report.md, report.json, images)")


def main(args: argparse.Namespace) -> int:
    if args.report:
        from .truth_report import report

        try:
            r = report(args.scene, args.report, spp=args.spp)
        except (SceneError, ValueError) as e:
            print(f"wgpu-shade truth: {e}", file=sys.stderr)
            return 2
        print((args.report / "report.md").read_text())
        print(f"wrote {args.report}/report.md ({len(r['parts'])} parts)", file=sys.stderr)
        return 0
    try:
        scene = Scene.parse(args.scene)
        t = render_truth(scene, integrator=args.integrator, spp=args.spp, strict=args.strict)
    except (SceneError, ValueError) as e:
        print(f"wgpu-shade truth: {e}", file=sys.stderr)
        return 2
    hdr = np.concatenate([t.hdr, np.ones_like(t.hdr[..., :1])], -1)
    Image(to_8bit(hdr, scene.output), hdr=hdr).save(args.output, output=scene.output)
    for c in t.conversions:
        print(f"wgpu-shade truth: converted {c.field}: {c.rule}", file=sys.stderr)
    print(f"wrote {args.output} ({t.integrator}, {t.spp} spp x 2 seeds, noise RMSE "
          f"{t.noise_rmse:.3g}, {t.seconds:.1f} s, Mitsuba {t.variant})", file=sys.stderr)
    return 0
