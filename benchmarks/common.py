"""What every benchmark script shares: its run arguments and the header of its results file
(date, commit, adapter, machine, load), so each fact about a run is written in one place."""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import shlex
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np
import wgpu

ROOT = Path(__file__).resolve().parent.parent
OUT_DIR = ROOT / "docs" / "benchmarks"


def add_run_args(ap: argparse.ArgumentParser, frames: int, what: str = "case") -> None:
    """--frames / --warmup / --quick / --out, the same in every benchmark."""
    ap.add_argument("--frames", type=int, default=frames, help=f"timed frames per {what} (>= 20)")
    ap.add_argument("--warmup", type=int, default=3, help=f"untimed frames per {what} (>= 3)")
    ap.add_argument("--quick", action="store_true",
                    help="smoke run: a few frames, writes nothing unless --out is given")
    ap.add_argument("--out", type=Path, default=None,
                    help=f"where the results go (default {OUT_DIR.relative_to(ROOT)})")


def check_run_args(ap: argparse.ArgumentParser, args: argparse.Namespace,
                   quick_frames: int = 3) -> Path | None:
    """Apply --quick, refuse a full run too short to report; returns the output folder (None:
    write nothing)."""
    if args.quick:
        args.frames, args.warmup = quick_frames, 1
    elif args.frames < 20 or args.warmup < 3:
        ap.error("a full run needs --frames >= 20 and --warmup >= 3 (or use --quick)")
    return args.out or (None if args.quick else OUT_DIR)


def commit() -> str:
    """The checkout's commit, and whether the package or shaders differ from it."""
    try:
        git = ["git", "-C", str(ROOT)]
        head = subprocess.run([*git, "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run([*git, "status", "--porcelain", "wgpu_shade", "wgsl"],
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + (" (wgpu_shade/ or wgsl/ modified)" if dirty else "")


def load_average() -> float:
    return os.getloadavg()[0]


def adapter_name(renderer_info: dict) -> str:
    """'llvmpipe (LLVM 15.0.6, 256 bits) (Mesa 22.3.6 ...)' from ``Renderer.info``."""
    return f"{renderer_info.get('device')} ({renderer_info.get('description')})"


def run_header(adapter: str, command: list[str] | None = None,
               load: tuple[float, float] | None = None, **extra: str) -> dict[str, str]:
    """The facts every results file starts with; ``extra`` (frames, sizes, ...) follow."""
    meta = {
        "command": shlex.join(command or ["python", *sys.argv]),
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "commit": commit(),
        "adapter": adapter,
        "CPU count": str(os.cpu_count()),
        "platform": f"{platform.platform()}, Python {platform.python_version()}, "
                    f"wgpu {wgpu.__version__}",
        **extra,
    }
    if load is not None:  # other processes slow every case, but not alike: say how busy it was
        meta["load average"] = (f"{load[0]:.1f} at the start, {load[1]:.1f} at the end "
                                f"(1 minute, {os.cpu_count()} CPUs; the benchmark itself "
                                f"accounts for up to about 2)")
    return meta


def pct(xs: list[float], q: float) -> float:
    """The q-th percentile of timings ``xs``."""
    return float(np.percentile(xs, q))


def median_parts(parts: list[dict]) -> dict[str, float]:
    """Each part's median over frames: ``parts`` is one {part: ms} dict a frame."""
    return {k: statistics.median(p[k] for p in parts) for k in parts[0]}
