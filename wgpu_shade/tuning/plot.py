"""``--plot pareto.png``: every candidate (time against error), the Pareto front, the budget
line and the choice.  Needs matplotlib (the ``bench`` extra)."""

from __future__ import annotations

import math
from pathlib import Path

from .report import TuneResult

ERROR_FLOOR = 1e-3  # log axis: errors below this are drawn at it
NAMES = {"rmse": "RMSE against the truth (8-bit LSB)", "max": "max error (8-bit LSB)",
         "flip": "mean FLIP against the truth"}


def front(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The points no other point beats in both time and error, fastest first."""
    out, best = [], math.inf
    for x, y in sorted(points):
        if y < best:
            out.append((x, y))
            best = y
    return out


def pareto_plot(result: TuneResult, path: str | Path) -> Path:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise RuntimeError("--plot needs matplotlib: pip install 'wgpu-shade[bench]'") from None
    metric = result.budget.metric
    ok = [c for c in result.candidates if c.ok and not math.isnan(c.metric(metric))]
    pts = [(c.ms, max(c.metric(metric), ERROR_FLOOR)) for c in ok]
    fig, ax = plt.subplots(figsize=(8, 6))
    ax.set_xscale("log")
    ax.set_yscale("log")
    inside = [p for p, c in zip(pts, ok, strict=True) if c.within]
    outside = [p for p, c in zip(pts, ok, strict=True) if not c.within]
    if outside:
        ax.scatter(*zip(*outside, strict=True), s=30, color="tab:red", alpha=0.7,
                   label="over the budget")
    if inside:
        ax.scatter(*zip(*inside, strict=True), s=30, color="tab:green", label="within")
    fr = front(pts)
    ax.step(*zip(*fr, strict=True), where="post", color="0.3", lw=1.2, label="Pareto front")
    _budget_lines(ax, result, metric)
    if result.chosen is not None:
        c = result.chosen
        ax.scatter([c.ms], [max(c.metric(metric), ERROR_FLOOR)], s=220, marker="*",
                   color="gold", edgecolors="black", zorder=5, label="chosen: " + c.label())
    from matplotlib.ticker import FuncFormatter

    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(FuncFormatter(lambda v, _p: f"{v:g}"))
        axis.set_minor_formatter(FuncFormatter(_minor))
    ax.set_xlabel(f"{result.clock} time per frame at {result.full_size[0]}x"
                  f"{result.full_size[1]} (ms, median)")
    ax.set_ylabel(NAMES[metric] + f" at {result.tune_size[0]}x{result.tune_size[1]}")
    ax.set_title(f"wgpu-shade tune: {len(result.candidates)} candidates, "
                 f"budget {result.budget.describe()}", fontsize=10)
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _budget_lines(ax, result: TuneResult, metric: str) -> None:
    limit = result.budget.limits().get(metric)
    if limit is not None:
        ax.axhline(max(limit, ERROR_FLOOR), color="tab:blue", ls="--", lw=1,
                   label=f"budget: {metric} ≤ {limit:g}")
    if result.budget.time_budget_ms is not None:
        ax.axvline(result.budget.time_budget_ms, color="tab:purple", ls="--", lw=1,
                   label=f"time budget: {result.budget.time_budget_ms:g} ms")


def _minor(v: float, _pos) -> str:
    """Minor log ticks at 2 and 5 of each decade, as plain numbers."""
    m = round(v / 10 ** math.floor(math.log10(v) + 1e-9))
    return f"{v:g}" if m in (2, 5) else ""
