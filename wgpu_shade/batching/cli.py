"""``wgpu-shade batch INPUTS... -o OUT_DIR``: its arguments, and the exit status (0: every
scene ok; 1: some failed, see the manifest; 2: a usage error, nothing rendered)."""

from __future__ import annotations

import argparse
import sys

from ..api import NoAdapterError
from ..encode import FORMATS
from ..tuning import TuneError
from . import EXECUTORS, batch
from .executor import Limits
from .inputs import UsageError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("inputs", nargs="*", help="scene JSON files, folders or globs of them, "
                   ".jsonl files (a scene a line); none: the built-in scene")
    p.add_argument("-o", "--output", required=True, help="output folder (manifest.jsonl in it)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="PATH=V1,V2",
                   help="sweep a dotted scene path over JSON values (repeatable: the "
                        "product); one value sets it for every scene")
    p.add_argument("--format", default="png", choices=list(FORMATS),
                   help="; ".join(f"{k}: {f.doc}" for k, f in FORMATS.items()))
    p.add_argument("--executor", default="local", choices=EXECUTORS)
    p.add_argument("--workers", type=int, help="local: worker processes (0: this process; "
                   "default measured best here); ray: actors (default 2)")
    p.add_argument("--ray-address", help="'auto' or a cluster address (default: a local "
                   "cluster on this machine)")
    p.add_argument("--gpus-per-worker", type=float, default=0.0,
                   help="ray: GPUs each actor asks Ray for")
    d = Limits()
    p.add_argument("--timeout", type=float, default=d.item_timeout_s, metavar="S",
                   help=f"seconds one scene may render (default {d.item_timeout_s})")
    p.add_argument("--max-attempts", type=int, default=d.max_attempts, metavar="N",
                   help=f"tries of a scene whose worker died (default {d.max_attempts})")
    p.add_argument("--in-flight", type=int, default=d.in_flight_per_worker, metavar="N",
                   help="ray: scenes queued on one actor (default "
                        f"{d.in_flight_per_worker})")
    p.add_argument("--max-in-flight-mb", type=float, default=d.max_in_flight_bytes / 2**20,
                   metavar="MB", help="what the scenes sent and not yet written may hold "
                   "together: their inline meshes and their files at most (default "
                   f"{d.max_in_flight_bytes // 2**20})")
    p.add_argument("--memory-mb", type=float, default=d.memory_bytes / 2**20, metavar="MB",
                   help="each worker's Renderer: its device caches together (pipelines at "
                   f"2.5 MiB each; default {d.memory_bytes // 2**20})")
    p.add_argument("--tune", metavar="BUDGET", help="first choose the cheapest settings within "
                   "BUDGET (max-rmse=R, max-error=LSB, max-flip=F, time-budget-ms=MS; "
                   "comma-separated) on the first scene, then render every scene with them "
                   "(see wgpu-shade tune)")
    p.add_argument("--tune-sample", type=int, default=1, metavar="K",
                   help="tune on the first K scenes and take the most faithful choice "
                        "(default 1)")
    p.add_argument("--orbit", type=int, default=0, metavar="N",
                   help="a turntable: each scene from N camera azimuths, as frames and an "
                        "animated WebP / GIF (MP4 with imageio-ffmpeg)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")


def main(args: argparse.Namespace) -> int:
    try:
        limits = Limits(item_timeout_s=args.timeout, max_attempts=args.max_attempts,
                        in_flight_per_worker=args.in_flight,
                        max_in_flight_bytes=max(1, int(args.max_in_flight_mb * 2**20)),
                        memory_bytes=max(1, int(args.memory_mb * 2**20)))
        s = batch(args.inputs, args.output, sets=args.sets, format=args.format,
                  executor=args.executor, workers=args.workers, ray_address=args.ray_address,
                  gpus_per_worker=args.gpus_per_worker, limits=limits,
                  progress=not args.quiet, tune=args.tune, tune_sample=args.tune_sample,
                  orbit=args.orbit)
    except (UsageError, ValueError, NoAdapterError) as e:
        print(f"wgpu-shade batch: {e}", file=sys.stderr)
        return 2
    except TuneError as e:  # it names the best error reached; nothing was rendered
        print(f"wgpu-shade batch: --tune: {e}", file=sys.stderr)
        return 1
    if not args.quiet:
        rate = s.rendered / s.seconds if s.seconds > 0 else 0.0
        print(f"wgpu-shade batch: {s.rendered} rendered, {s.skipped} already done, "
              f"{s.failed} failed in {s.seconds:.1f} s ({rate:.2f} images/s; at most "
              f"{s.max_in_flight} in flight, {s.max_in_flight_bytes / 2**20:.1f} MiB); "
              f"{s.manifest}; contact sheet {s.index}", file=sys.stderr)
        for row in s.rows:
            if row["status"] != "ok":
                print(f"  {row['name']}: {row['error']}", file=sys.stderr)
    return s.exit_code
