"""``wgpu-shade tune SCENE.json --max-rmse 1`` (also ``--max-error`` in LSB, ``--max-flip``,
``--time-budget-ms``): the tuner from the command line; ``-o tuned.json`` writes the scene with
the choice, ``--plot pareto.png`` the candidates.  Exit 0: chosen; 1: nothing meets the budget
(the best reached is printed); 2: a bad scene or argument."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..api import NoAdapterError
from ..scene import SceneError
from . import knobs as knob_defs
from .report import TuneError, TuneResult
from .tuner import FRAMES, LIMITS, MAX_CANDIDATES, TRUTH_SPP, TRUTHS, TUNE_SIZE, tune


def _names(text: str) -> list[str]:
    return [n.strip() for n in text.split(",") if n.strip()]


def _limit(name: str):
    lo, hi = LIMITS[name]

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer (got {text!r})") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be in {lo}..{hi} (got {v})")
        return v
    return parse


def _budget(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number (got {text!r})") from None
    if not v >= 0:
        raise argparse.ArgumentTypeError(f"must be >= 0 (got {text})")
    return v


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", type=Path, help="scene JSON file")
    b = p.add_argument_group("budget (at least one)")
    b.add_argument("--max-rmse", type=_budget, help="RMSE against the truth, 8-bit LSB")
    b.add_argument("--max-error", type=_budget, help="largest pixel error, 8-bit LSB")
    b.add_argument("--max-flip", type=_budget, help="mean FLIP (needs flip-evaluator, the "
                                                    "bench extra)")
    b.add_argument("--time-budget-ms", type=_budget,
                   help="the reverse question: the most accurate settings within this frame "
                        "time")
    p.add_argument("-o", "--output", type=Path, help="write the scene with the chosen settings "
                                                     "(JSON)")
    p.add_argument("--plot", type=Path, help="PNG of the candidates, the Pareto front and the "
                                             "budget (needs matplotlib, the bench extra)")
    p.add_argument("--json", type=Path, help="write the run's summary and every candidate "
                                             "(JSON)")
    p.add_argument("--knobs", type=_names, help="only these vary (comma-separated: "
                   + ", ".join(knob_defs.KNOB_NAMES) + "; default all the scene has)")
    p.add_argument("--fix", type=_names, default=[], help="these stay as the scene sets them")
    p.add_argument("--tune-size", type=_limit("tune_size"), default=TUNE_SIZE,
                   help=f"errors measured with the longer side at most this (default "
                        f"{TUNE_SIZE}; the choice is checked at the full size)")
    p.add_argument("--frames", type=_limit("frames"), default=FRAMES,
                   help=f"timed frames per candidate (default {FRAMES})")
    p.add_argument("--max-candidates", type=_limit("max_candidates"), default=MAX_CANDIDATES,
                   help=f"stop after this many candidates (default {MAX_CANDIDATES})")
    p.add_argument("--truth-subdivisions", type=_limit("truth_subdivisions"),
                   default=knob_defs.TRUTH_SUBDIVISIONS,
                   help=f"tessellation of the truth's primitives (default "
                        f"{knob_defs.TRUTH_SUBDIVISIONS})")
    p.add_argument("--truth-bins", type=_limit("truth_bins"), default=knob_defs.TRUTH_BINS,
                   help=f"spectral bins of the truth (default {knob_defs.TRUTH_BINS})")
    p.add_argument("--truth", choices=list(TRUTHS), default="reference",
                   help="what errors are measured against: the float64 reference of the same "
                        "model (default), or physical: Mitsuba 3's path tracer, with shadow "
                        "maps and a fitted ambient added as knobs (needs the truth extra)")
    p.add_argument("--truth-spp", type=_limit("truth_spp"), default=TRUTH_SPP,
                   help=f"samples a pixel of the physical truth (default {TRUTH_SPP})")
    p.add_argument("--clock", choices=["auto", "cpu", "wall", "model"], default="auto",
                   help="which frame time to compare (auto: CPU time on a CPU adapter such as "
                        "lavapipe, wall time on a GPU; model: plan.cost's estimate, no timing)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")


def main(args: argparse.Namespace) -> int:
    log = (lambda _msg: None) if args.quiet else None
    try:
        result = tune(args.scene, max_rmse=args.max_rmse, max_error=args.max_error,
                      max_flip=args.max_flip, time_budget_ms=args.time_budget_ms,
                      knobs=args.knobs, fix=args.fix, tune_size=args.tune_size,
                      frames=args.frames, max_candidates=args.max_candidates,
                      truth_subdivisions=args.truth_subdivisions, truth_bins=args.truth_bins,
                      clock=args.clock, truth=args.truth, truth_spp=args.truth_spp, log=log)
    except TuneError as e:
        print(e.result.text())
        _extras(args, e.result)
        print(f"wgpu-shade tune: {e}", file=sys.stderr)
        return 1
    except (SceneError, ValueError, NoAdapterError, RuntimeError) as e:
        print(f"wgpu-shade tune: {e}", file=sys.stderr)
        return 2
    print(result.text())
    if args.output is not None:
        write_scene(result, args.scene, args.output)
        print(f"wrote {args.output}", file=sys.stderr)
    return _extras(args, result)


def _extras(args: argparse.Namespace, result: TuneResult) -> int:
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(summary_with_candidates(result), indent=2))
    if args.plot is not None:
        from .plot import pareto_plot

        try:
            pareto_plot(result, args.plot)
        except RuntimeError as e:
            print(f"wgpu-shade tune: {e}", file=sys.stderr)
            return 2
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0


def write_scene(result: TuneResult, scene_path: Path, out: Path) -> None:
    """The scene with the choice; its relative file names keep working: the base_dir the
    tuner wrote in is kept only when ``out`` lies in another folder than the scene."""
    data = result.scene_dict()
    original = json.loads(Path(scene_path).read_text())
    if "base_dir" not in original and out.resolve().parent == scene_path.resolve().parent:
        data.pop("base_dir", None)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(data, indent=2) + "\n")


def summary_with_candidates(result: TuneResult) -> dict:
    out = result.summary()
    out["candidates"] = [
        {"values": c.values, "ms": c.ms, "wall_ms": c.wall_ms, "cpu_ms": c.cpu_ms,
         "max_lsb": c.max_lsb, "rmse_lsb": c.rmse_lsb, "flip": c.flip, "within": c.within,
         "error": c.error, "step": c.stage} for c in result.candidates]
    return out
