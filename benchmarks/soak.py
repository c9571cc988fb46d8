"""The differential soak: segments of random scenes and edits (wgpu_shade.testing.differential)
through long-lived Renderers with small budgets, every frame compared bit for bit with a fresh
Renderer's and every ``--reference-every``-th with the float64 reference.  Resumable: the state
file keeps the segments done, frames, wall time and every difference (shrunk), and a later run
goes on from the next segment; the markdown report is written from it after each segment.

    python benchmarks/soak.py --frames 5000          # runs until 5000 frames are done in all
    python benchmarks/soak.py --frames 1000 --more   # 1000 more than the state has
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from wgpu_shade.testing import differential as D

DOCS = Path(__file__).resolve().parents[1] / "docs" / "benchmarks"


def load(path: Path, seed: int) -> dict:
    if path.exists():
        state = json.loads(path.read_text())
        if state["seed"] != seed:
            raise SystemExit(f"{path} is seed {state['seed']}, not {seed}: pick another --state")
        return state
    return {"seed": seed, "segments": 0, "frames": 0, "wall_s": 0.0, "runs": 0,
            "reference_checked": 0, "reference_skipped": 0, "modes": {}, "worst": {},
            "differences": []}


def save(path: Path, state: dict) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(state, indent=1))
    os.replace(tmp, path)
    report(state, path.with_suffix(".md"))


def report(state: dict, path: Path) -> None:
    rows = "\n".join(f"| {k} | {n} | {state['worst'].get(k, '–')} | "
                     f"{_tol(D.TOLERANCE.get(k))} |" for k, n in sorted(state["modes"].items()))
    diffs = "\n".join(f"- `{d['where']}`: {d['what']} ({len(d['steps'])} steps after "
                      f"shrinking)" for d in state["differences"]) or "- none"
    per_frame = state["wall_s"] / max(state["frames"], 1)
    fresh_diffs = sum(d["what"].startswith("long-lived") for d in state["differences"])
    every, checked = state.get("reference_every", "?"), state["reference_checked"]
    skipped = state["reference_skipped"]
    nb = " (modes with no fixed bound)"
    path.write_text(f"""# Differential soak

`python benchmarks/soak.py --frames {state['frames']}` (seed {state['seed']}; resumable, see the
script). Each segment: a random scene over the whole schema, then {D.STEPS_PER_SEGMENT - 1} edits
(sliders, options, adds and removals through `Scene.update`, in-place edits of `Image.scene`;
every third segment sliders only), drawn by one long-lived Renderer per budget profile
({', '.join(D.PROFILES)}: `wgpu_shade.testing.differential.PROFILES`), `gc.collect()` before
each frame; then every frame drawn by a fresh Renderer and compared bit for bit (colour, HDR,
depth).

| | |
|---|---|
| frames | {state['frames']} |
| segments | {state['segments']} |
| runs (resumed) | {state['runs']} |
| wall time | {state['wall_s']:.0f} s ({per_frame:.3f} s a frame, fresh renders included) |
| differences from a fresh Renderer | {fresh_diffs} |
| reference checks (every {every}th frame of a segment) | {checked}; {skipped} more unchecked{nb} |

Frames per mode (the tolerance-table key a frame is checked under, its least exact feature
first), the largest difference from the float64 reference seen, and the tolerance (LSB, share
of pixels allowed over it):

| mode | frames | worst LSB | tolerance |
|---|---|---|---|
{rows}

Differences found:
{diffs}
""")


def _tol(t) -> str:
    return "not checked (no fixed bound)" if t is None else f"{t[0]} LSB, {100 * t[1]:g}%"


def _fails(steps: list, profile: str) -> bool:
    """Whether ``steps`` still show a difference (or a crash) on a new long-lived renderer."""
    try:
        return D.play(steps, D.kept(profile)) is not None
    except Exception:
        return True


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=5000)
    ap.add_argument("--more", action="store_true", help="--frames more than the state has")
    ap.add_argument("--seed", type=int, default=24)
    ap.add_argument("--reference-every", type=int, default=10)
    ap.add_argument("--state", type=Path, default=DOCS / "soak.json")
    args = ap.parse_args()
    state = load(args.state, args.seed)
    state["reference_every"] = args.reference_every
    target = state["frames"] + args.frames if args.more else args.frames
    state["runs"] += 1
    draws = {name: D.kept(name) for name in D.PROFILES}
    while state["frames"] < target:
        t0 = time.perf_counter()
        seg = state["segments"]
        name = list(draws)[seg % len(draws)]
        tally = D.Tally()
        where = f"{args.seed}:{seg}:{name}"
        steps = list(D.segment(args.seed, seg))
        try:
            diff = D.play(steps, draws[name], tally, args.reference_every, where)
        except Exception as e:  # a crash is a finding too: kept, and the soak goes on
            diff = D.Difference(steps, f"crash: {type(e).__name__}: {e}", where)
        if diff is not None:
            diff = D.shrink(diff, lambda s, name=name: _fails(s, name))
            state["differences"].append(diff.to_json())
            print("difference:", diff.where, diff.what, flush=True)
            draws[name] = D.kept(name)  # a fresh long-lived one for the segments after
        state["segments"] += 1
        state["frames"] += tally.frames
        state["reference_checked"] += tally.reference_checked
        state["reference_skipped"] += tally.reference_skipped
        for k, n in tally.modes.items():
            state["modes"][k] = state["modes"].get(k, 0) + n
        for k, w in tally.worst.items():
            state["worst"][k] = max(state["worst"].get(k, 0), w)
        state["wall_s"] += time.perf_counter() - t0
        save(args.state, state)
        if seg % 10 == 0:
            print(f"{state['frames']} frames, {state['wall_s']:.0f} s, "
                  f"{len(state['differences'])} differences", flush=True)


if __name__ == "__main__":
    main()
