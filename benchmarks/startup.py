"""Time to first image: ``wgpu-shade render -o out.png`` (the default scene) in a new process.

Each run starts a new Python process that does what the tree's ``wgpu-shade`` console script
does (its ``[project.scripts]`` entry in pyproject.toml: ``wgpu_shade.cli:run``, before that
``wgpu_shade.cli:main``) and is timed from the parent, start to exit: best of the runs and their
median.  With ``--before DIR`` (another checkout, e.g. the main tree) the
two trees' runs alternate, one each in turn, so a busy machine slows both alike.  Then, per
tree, the same steps one by one in a new process, each timed (``--breakdown``): the imports,
the scene, wgpu-native's load (cffi parsing its header), ``Renderer()``, the first render's
prepare / encode / GPU and readback, the PNG.

Mesa's on-disk shader cache (``MESA_SHADER_CACHE_DIR``, default ~/.cache/mesa_shader_cache)
keeps lavapipe's compiled shaders between processes; ``--mesa warm`` (default: a folder of the
benchmark's own, filled by an untimed run first), ``cold`` (a new empty folder every run) or
``off`` (``MESA_SHADER_CACHE_DISABLE=true``) says which case is timed; ``--mesa all`` does all
three.  (wgpu-shade keeps no cache of its own: wgpu-py's C header and type strings are parsed
by cffi in every process, see docs/guides/startup-and-many-meshes.md.)

Python's bytecode: an installed package has its ``.pyc`` files; a checkout run with
``PYTHONDONTWRITEBYTECODE=1`` compiles every module of the tree from source in every process
(~0.07 s here).  By default the runs keep their bytecode under the benchmark's scratch folder
(``PYTHONPYCACHEPREFIX``, filled by the untimed first run) as an installed copy would;
``--no-bytecode-cache`` leaves the environment's setting as it is.

    PYTHONPATH=. python benchmarks/startup.py                       # writes docs/benchmarks/
    PYTHONPATH=. python benchmarks/startup.py --before /work/main --runs 5 --mesa all
    PYTHONPATH=. python benchmarks/startup.py --quick               # 1 run, writes nothing
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def console_script(tree: Path) -> str:
    """Python code doing what the tree's ``wgpu-shade`` console script does."""
    import tomllib

    entry = tomllib.loads((tree / "pyproject.toml").read_text())["project"]["scripts"]
    module, func = entry["wgpu-shade"].split(":")
    return f"import sys; from {module} import {func}; sys.exit({func}())"
MESA_MODES = ("warm", "cold", "off")
TARGET_S = 1.0  # issue 14: best of 3 at most this


def _child_breakdown(out: str) -> None:
    """The first image's steps, each timed (printed as JSON): run in a new process."""
    marks: dict[str, float] = {}
    t, c = time.perf_counter(), time.process_time()

    def mark(name: str) -> None:  # wall, and CPU of all the process's threads
        nonlocal t, c
        now, cpu = time.perf_counter(), time.process_time()
        marks[name], marks[f"{name} CPU"] = now - t, cpu - c
        t, c = now, cpu

    import numpy  # noqa: F401

    mark("import numpy")
    import wgpu_shade.cli as cli

    mark("import wgpu_shade.cli (rest)")
    if hasattr(cli, "run"):  # what the tree's console script does for a render
        import gc

        gc.disable()
    scene = cli.default_scene()
    mark("default scene (parse)")
    import wgpu.backends.wgpu_native  # noqa: F401

    mark("wgpu-native load (cffi header)")
    from wgpu_shade.api import Renderer

    r = Renderer()
    mark("Renderer() (adapter, device, layouts)")
    img = r.render(scene)
    mark("first render")
    img.save(Path(out), "png", scene.output)
    mark("PNG")
    ms = img.info["ms"]
    marks.update({f"  render: {k}": ms[k] / 1e3 for k in ("prepare", "encode",
                                                           "gpu_and_readback")})
    marks["pipelines compiled"] = img.info["pipelines_compiled"]
    print(json.dumps(marks), flush=True)
    if hasattr(cli, "run"):
        import gc

        gc.freeze()


BYTECODE = {"cache": True}  # --no-bytecode-cache sets it False


def _env(tree: Path, mesa: str, mesa_dir: Path, scratch: Path) -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    for name in ("MESA_SHADER_CACHE_DISABLE", "WGPU_SHADE_FFI_CACHE", "WGPU_SHADE_CACHE_BYTES",
                 "WGPU_SHADE_FAST_FFI", "WGPU_SHADE_FAST_DOCS"):  # (the last four: old trees)
        env.pop(name, None)
    if BYTECODE["cache"]:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = str(scratch / f"pycache-{tree.name}-{abs(hash(tree))}")
    if mesa == "off":
        env["MESA_SHADER_CACHE_DISABLE"] = "true"
        env["WGPU_SHADE_FFI_CACHE"] = "0"  # an old tree's (--before) header cache, the same way
    elif mesa == "cold":
        env["MESA_SHADER_CACHE_DIR"] = tempfile.mkdtemp(prefix="mesa-cold-", dir=scratch)
        env["WGPU_SHADE_CACHE_DIR"] = tempfile.mkdtemp(prefix="ffi-cold-", dir=scratch)
    else:
        env["MESA_SHADER_CACHE_DIR"] = str(mesa_dir)
        env["WGPU_SHADE_CACHE_DIR"] = str(mesa_dir) + "-ffi"
    return env


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _run(cmd: list[str], env: dict[str, str], cwd: Path) -> tuple[float, float, str]:
    """(wall seconds, CPU seconds of all its threads, stdout) of one new process."""
    t, c = time.perf_counter(), _cpu()
    p = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True, timeout=120)
    took, cpu = time.perf_counter() - t, _cpu() - c
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-2000:]}")
    return took, cpu, p.stdout


def time_trees(trees: dict[str, Path], runs: int, mesa: str, scratch: Path) -> dict:
    """{tree: ([wall seconds of each run], [CPU seconds of each])}: the trees' runs
    alternate."""
    out = str(scratch / "out.png")
    mesa_dirs = {name: scratch / f"mesa-{name}" for name in trees}
    clis = {name: console_script(tree) for name, tree in trees.items()}
    for name, tree in trees.items():  # untimed: fills the bytecode and (warm) the caches
        _run([sys.executable, "-c", clis[name], "render", "-o", out],
             _env(tree, mesa, mesa_dirs[name], scratch), tree)
    times: dict[str, tuple[list[float], list[float]]] = {name: ([], []) for name in trees}
    for _ in range(runs):
        for name, tree in trees.items():
            env = _env(tree, mesa, mesa_dirs[name], scratch)
            wall, cpu, _ = _run([sys.executable, "-c", clis[name], "render", "-o", out], env,
                                tree)
            times[name][0].append(wall)
            times[name][1].append(cpu)
    return times


def breakdown(tree: Path, mesa: str, scratch: Path, runs: int) -> dict[str, float]:
    """Each step's median over ``runs`` new processes, and the whole process's."""
    out = str(scratch / "breakdown.png")
    mesa_dir = scratch / f"mesa-breakdown-{tree.name}"
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", out]
    _run(cmd, _env(tree, mesa, mesa_dir, scratch), tree)  # untimed, as in time_trees
    rows = []
    for _ in range(runs):
        took, cpu, text = _run(cmd, _env(tree, mesa, mesa_dir, scratch), tree)
        row = json.loads(text.strip().splitlines()[-1])
        steps = [k for k in row if not k.startswith(" ") and not k.endswith(" CPU")
                 and k != "pipelines compiled"]
        row["interpreter start, exit"] = took - sum(row[k] for k in steps)
        row["interpreter start, exit CPU"] = cpu - sum(row[f"{k} CPU"] for k in steps)
        row["whole process"], row["whole process CPU"] = took, cpu
        rows.append(row)
    return {k: statistics.median(r[k] for r in rows) for k in rows[0]}


def _table(times: dict, mesa: str) -> list[str]:
    lines = [f"Mesa shader cache: **{mesa}**", "",
             "| tree | best (s) | median (s) | runs (s) | CPU, median (s) |",
             "|---|---:|---:|---|---:|"]
    for name, (ts, cpu) in times.items():
        lines.append(f"| {name} | {min(ts):.2f} | {statistics.median(ts):.2f} | "
                     + ", ".join(f"{x:.2f}" for x in ts) + f" | {statistics.median(cpu):.2f} |")
    return lines + [""]


def _breakdown_table(parts: dict[str, dict[str, float]]) -> list[str]:
    """Per step: each tree's wall and CPU medians (CPU: all threads, steadier under load)."""
    names = list(parts)
    lines = ["| step | " + " | ".join(f"{n} (s) | {n}, CPU (s)" for n in names) + " |",
             "|---|" + "---:|---:|" * len(names)]
    keys = [k for k in dict.fromkeys(k for p in parts.values() for k in p)
            if not k.endswith(" CPU")]
    for k in keys:
        cells = []
        for n in names:
            wall, cpu = parts[n].get(k), parts[n].get(f"{k} CPU")
            if k == "pipelines compiled":
                cells += ["" if wall is None else f"{wall:.0f}", ""]
            else:
                cells += ["" if wall is None else f"{wall:.3f}",
                          "" if cpu is None else f"{cpu:.3f}"]
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    return lines + [""]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3, help="timed new processes per tree")
    ap.add_argument("--before", type=Path, help="another checkout to time alongside")
    ap.add_argument("--mesa", choices=[*MESA_MODES, "all"], default="warm")
    ap.add_argument("--breakdown-runs", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="1 run each, writes nothing")
    ap.add_argument("--out", type=Path, default=None,
                    help="results folder (default docs/benchmarks; --quick: none)")
    ap.add_argument("--no-bytecode-cache", action="store_true",
                    help="leave PYTHONDONTWRITEBYTECODE / PYTHONPYCACHEPREFIX as they are")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    BYTECODE["cache"] = not args.no_bytecode_cache
    if args.child:
        return _child_breakdown(args.child)
    if args.quick:
        args.runs = args.breakdown_runs = 1
    trees = {"after (this tree)": ROOT}
    if args.before:
        trees = {"before": args.before.resolve(), **trees}
    load0 = os.getloadavg()[0]
    lines = []
    with tempfile.TemporaryDirectory(prefix="wgpu-shade-startup-") as tmp:
        scratch = Path(tmp)
        for mesa in MESA_MODES if args.mesa == "all" else (args.mesa,):
            times = time_trees(trees, args.runs, mesa, scratch)
            lines += _table(times, mesa)
            print("\n".join(_table(times, mesa)), flush=True)
        parts = {name: breakdown(tree, "warm" if args.mesa == "all" else args.mesa, scratch,
                                 args.breakdown_runs) for name, tree in trees.items()}
    lines += ["Breakdown (medians of new processes, Mesa cache "
              f"{'warm' if args.mesa == 'all' else args.mesa}):", "", *_breakdown_table(parts)]
    load = f"load average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end " \
           f"({os.cpu_count()} CPUs)"
    print("\n".join(lines[-len(parts['after (this tree)']) - 4:]))
    print(load)
    out = args.out or (None if args.quick else ROOT / "docs" / "benchmarks")
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        cmd = "python " + " ".join(sys.argv)
        (out / "startup.md").write_text(
            "# Time to first image\n\n"
            f"`{cmd}` ({time.strftime('%Y-%m-%d %H:%M %Z')}; {load}).  Each run is a new "
            "process doing what `wgpu-shade render -o out.png` does (the default scene, "
            f"640x400, MSAA 4), timed start to exit; target: best of 3 at most {TARGET_S} s.  "
            + ("Bytecode cached (PYTHONPYCACHEPREFIX, as an installed package has it)."
               if BYTECODE["cache"] else "Bytecode as the environment has it.")
            + "\n\n" + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
