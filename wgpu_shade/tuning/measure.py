"""Measuring a candidate: its GPU frame time at the full size (median of a few renders on one
Renderer) and its error against the truth, the float64 reference at the most faithful settings,
at the tuning size (8-bit LSB: max and RMSE over the RGB of every pixel; mean FLIP where
flip-evaluator is installed)."""

from __future__ import annotations

import gc
import hashlib
import json
import math
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..api import Renderer, estimated_frame_s, fitted_ambient, render_reference, render_truth
from ..image import to_8bit
from ..memory import LruCache, array_bytes
from ..scene import Scene, SceneError
from .knobs import Knob, apply_to_dict, scene_data

try:  # mean FLIP of the sRGB-encoded images (the bench extra)
    import flip_evaluator
except ImportError:  # pragma: no cover - depends on the extras installed
    flip_evaluator = None


# the truths (float64 references, 8-bit RGBA) by content: a scene tuned again, by batch --tune's
# samples or a tuner in a long-lived process, pays for its reference once
TRUTH_CACHE_BYTES = 64 << 20
TRUTHS = LruCache("tune_truths", TRUTH_CACHE_BYTES, None, sizeof=array_bytes)


def content_key(data: dict, size: tuple[int, int]) -> str:
    """What a truth depends on: the scene's data (inline arrays by their bytes), its size, and
    each mesh file's modification time and size (an edited file is a new truth)."""
    def plain(v: Any) -> Any:
        if isinstance(v, np.ndarray | np.generic):
            a = np.ascontiguousarray(v)
            return [str(a.dtype), a.shape, hashlib.sha256(a.tobytes()).hexdigest()]
        raise TypeError(type(v).__name__)

    files = []
    for mesh in data.get("meshes", []):
        if isinstance(mesh, dict) and mesh.get("file"):
            path = Path(data.get("base_dir") or ".") / mesh["file"]
            st = path.stat() if path.is_file() else None
            files.append([str(path), st and st.st_mtime_ns, st and st.st_size])
    text = json.dumps([data, list(size), files], sort_keys=True, default=plain)
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass
class Candidate:
    """One setting of the varied knobs, measured."""

    values: dict[str, Any]  # knob name -> value
    settings: dict[str, Any]  # dotted scene path -> value
    ms: float = math.nan  # median frame time at the full size, by the clock the run uses
    wall_ms: float = math.nan  # median wall time of Renderer.render
    cpu_ms: float = math.nan  # median CPU time of the process (lavapipe's threads included)
    max_lsb: int = 0
    rmse_lsb: float = math.nan
    flip: float | None = None
    within: bool | None = None  # within the budget (None: not judged yet)
    error: str = ""  # why it could not be rendered (a feature the adapter lacks, ...)
    frames_ms: list[float] = field(default_factory=list)  # wall
    frames_cpu_ms: list[float] = field(default_factory=list)
    stage: str = ""  # which step of the search tried it

    @property
    def ok(self) -> bool:
        return not self.error

    def spread(self) -> tuple[float, float, float]:
        """(min, median, max) of its frame times by the run's clock (``ms`` is the median)."""
        frames = self.frames_cpu_ms if self.ms == self.cpu_ms else self.frames_ms
        if not frames:
            return (self.ms, self.ms, self.ms)
        return (min(frames), statistics.median(frames), max(frames))

    def label(self) -> str:
        return ", ".join(f"{k} {v}" for k, v in self.values.items())

    def metric(self, name: str) -> float:
        return {"rmse": self.rmse_lsb, "max": float(self.max_lsb),
                "flip": math.nan if self.flip is None else self.flip}[name]


def srgb_float(img: np.ndarray, output: str) -> np.ndarray:
    """The 8-bit RGB as sRGB in 0..1, what FLIP's LDR mode expects."""
    rgb = img[..., :3]
    if output != "srgb":
        rgb = to_8bit(np.concatenate([rgb / 255.0, np.ones_like(rgb[..., :1])], -1),
                      "srgb")[..., :3]
    return (rgb / 255.0).astype(np.float32)


def errors(img: np.ndarray, truth: np.ndarray, output: str) -> dict[str, Any]:
    """Max and RMSE in 8-bit LSB over the RGB of every pixel, and mean FLIP when available."""
    d = np.abs(img[..., :3].astype(np.int16) - truth[..., :3].astype(np.int16))
    out: dict[str, Any] = {"max_lsb": int(d.max()),
                           "rmse_lsb": float(np.sqrt(np.mean(d.astype(np.float64) ** 2)))}
    out["flip"] = None
    if flip_evaluator is not None:
        _, mean, _ = flip_evaluator.evaluate(srgb_float(truth, output), srgb_float(img, output),
                                             "LDR", applyMagma=False)
        out["flip"] = float(mean)
    return out


WARMUP = 2  # untimed frames a candidate: pipelines compiled, meshes uploaded, caches warm
CLOCKS = ("auto", "cpu", "wall", "model")


def clock_for(clock: str, adapter: dict) -> str:
    """``auto``: the process's CPU time on a CPU adapter (lavapipe renders on this process's
    threads, so it is the frame's cost, and other processes' load does not enter it), wall
    time on a GPU (whose work the CPU time would miss).  ``model``: no clock, plan.cost's
    estimate (api.estimated_frame_s): deterministic, for tests and for a machine too busy to
    time on."""
    if clock not in CLOCKS:
        raise ValueError(f"clock: must be one of {', '.join(CLOCKS)} (got {clock!r})")
    if clock != "auto":
        return clock
    return "cpu" if adapter.get("adapter_type") == "CPU" else "wall"


def sized(width: int, height: int, longest: int) -> tuple[int, int]:
    """(width, height) scaled so the longer side is at most ``longest``, aspect kept."""
    s = min(1.0, longest / max(width, height))
    return max(1, round(width * s)), max(1, round(height * s))


class Measurer:
    """Renders and judges candidates of one scene; every candidate measured once (cached by
    its values), the truth rendered once a size."""

    def __init__(self, scene: Scene | dict | str, longest: int, frames: int,
                 renderer: Renderer | None, log: Callable[[str], None],
                 clock: str = "auto", physical_spp: int | None = None) -> None:
        self.data, _ = scene_data(scene)
        self.data = apply_to_dict(self.data, {})  # base_dir written in
        self.scene = Scene.parse(self.data)
        self.knobs: list[Knob] = []  # the varied knobs
        self.all_knobs: list[Knob] = []  # every knob of the scene: the truth sets them all
        self.full = (self.scene.render.width, self.scene.render.height)
        self.tune_size = sized(*self.full, longest)
        self.frames, self.log = frames, log
        self.renderer = renderer or Renderer()
        self.clock = clock_for(clock, self.renderer.info)
        self.cache: dict[tuple, Candidate] = {}
        self.truths: dict[tuple[int, int], np.ndarray] = {}
        self.reference_s = 0.0
        # tune --truth physical: Mitsuba's path tracer at this many samples a pixel is the
        # truth (None: the float64 reference); its linear images and noise by size
        self.physical_spp = physical_spp
        self.physical: dict[tuple[int, int], Any] = {}
        self.noise_lsb: dict[tuple[int, int], float] = {}

    @property
    def truth_name(self) -> str:
        if self.physical_spp is None:
            return "the float64 reference at the most faithful settings"
        return (f"Mitsuba 3's path tracer at {self.physical_spp} samples a pixel (global "
                f"illumination: tune --truth physical)")

    def settings(self, values: dict[str, Any]) -> dict[str, Any]:
        return {k.path: values[k.name] for k in self.knobs if k.name in values}

    def scene_at(self, settings: dict[str, Any], size: tuple[int, int]) -> Scene:
        data = apply_to_dict(self.data, settings)
        data.setdefault("render", {}).update(width=size[0], height=size[1])
        return Scene.parse(data)

    def truth(self, size: tuple[int, int]) -> np.ndarray:
        """The truth at every applicable knob's most faithful value, 8-bit RGBA: the float64
        reference, or (physical) Mitsuba's path-traced image in the scene's output encoding;
        one a scene and size, kept by its content (TRUTHS) for every knob and every later
        tune of it."""
        if size not in self.truths:
            settings = {k.path: k.truth for k in self.all_knobs}
            scene = self.scene_at(settings, size)
            key = content_key(apply_to_dict(self.data, settings), size)
            if self.physical_spp is not None:
                key = f"{key}:path:{self.physical_spp}"
            img = TRUTHS.get(key)
            if img is None and self.physical_spp is not None:
                img = TRUTHS.put(key, self._render_truth(scene, size))
            elif img is None:
                t = time.perf_counter()
                img = TRUTHS.put(key, self._render_truth(scene, size))
                dt = time.perf_counter() - t
                self.reference_s += dt
                self.log(f"truth at {size[0]}x{size[1]}: float64 reference in {dt:.1f} s")
            self.truths[size] = img
        return self.truths[size]

    def _render_truth(self, scene: Scene, size: tuple[int, int]) -> np.ndarray:
        if self.physical_spp is None:
            return render_reference(scene).color
        t = self.physical_truth(size, scene)
        a, b = (self._encoded(s) for s in t.seeds)  # the noise, as the errors are measured
        self.noise_lsb[size] = float(np.sqrt(np.mean(
            (a[..., :3].astype(np.float64) - b[..., :3]) ** 2)) / 2)
        return self._encoded(t.hdr)

    def physical_truth(self, size: tuple[int, int], scene: Scene | None = None):
        """Mitsuba's path-traced TruthImage at ``size`` (rendered once a size)."""
        if size not in self.physical:
            settings = {k.path: k.truth for k in self.all_knobs}
            t = render_truth(scene or self.scene_at(settings, size), integrator="path",
                             spp=self.physical_spp)
            self.reference_s += t.seconds
            self.log(f"physical truth at {size[0]}x{size[1]}: path-traced in {t.seconds:.1f} s"
                     + "".join(f"; converted {c.field}" for c in t.conversions))
            self.physical[size] = t
        return self.physical[size]

    def _encoded(self, hdr: np.ndarray) -> np.ndarray:
        """Linear radiance as the GPU's 8-bit image holds it (the scene's output encoding)."""
        return to_8bit(np.concatenate([hdr, np.ones_like(hdr[..., :1])], -1), self.scene.output)

    def fitted_ambient(self, settings: dict[str, Any]) -> tuple:
        """The global ambient (RGBA) that brings the classic image at ``settings`` closest to
        the physical truth at the tuning size, in closed form (truth.fit), on linear
        radiance: the image without global ambient, plus a times each pixel's k_a."""
        scene = self.scene_at(settings, self.tune_size).update(
            {"render.hdr": True, "render.output": "linear"})

        def linear(changes: dict) -> np.ndarray:
            return np.asarray(self.renderer.render(scene.update(changes)).hdr)[..., :3]

        base = linear({"light_model.ambient": [0, 0, 0, 1]})
        ka = linear({"lights": [], "light_model.ambient": [1, 1, 1, 1]})
        a = fitted_ambient(base, ka, self.physical_truth(self.tune_size).hdr)
        return tuple(round(float(x), 4) for x in a) + (1.0,)

    def image(self, settings: dict[str, Any], size: tuple[int, int]) -> np.ndarray:
        return np.array(self.renderer.render(self.scene_at(settings, size)).color)

    def measure(self, values: dict[str, Any], stage: str = "", timed: bool = True) -> Candidate:
        """The candidate's error (one render at the tuning size) and, if ``timed``, its time;
        untimed ones are timed together by :meth:`retime`."""
        key = tuple(values[k.name] for k in self.knobs)
        if key in self.cache:
            return self.cache[key]
        c = Candidate(dict(values), self.settings(values), stage=stage)
        self.cache[key] = c
        try:
            img = self.image(c.settings, self.tune_size)
            if timed:
                self.retime([c], self.frames)
        except (SceneError, RuntimeError, ValueError) as e:  # e.g. shader-f16 missing
            c.error = str(e).splitlines()[0][:200]
            self.log(f"  {c.label()}: cannot render ({c.error})")
            return c
        e = errors(img, self.truth(self.tune_size), self.scene.output)
        c.max_lsb, c.rmse_lsb, c.flip = e["max_lsb"], e["rmse_lsb"], e["flip"]
        return c

    def retime(self, cands: list[Candidate], rounds: int) -> None:
        """More frames of each of ``cands``, interleaved frame by frame (the order reversed
        every other round) so that other load on the machine falls on all alike; each one's
        time is then the median of all its frames."""
        cands = [c for c in cands if c.ok]
        scenes = [self.scene_at(c.settings, self.full) for c in cands]
        if self.clock == "model":
            for c, s in zip(cands, scenes, strict=True):
                c.ms = c.wall_ms = c.cpu_ms = 1e3 * estimated_frame_s(s)
            return
        for s in scenes:  # pipelines compiled, meshes uploaded, caches warm
            for _ in range(WARMUP):
                self.renderer.render(s)
        for r in range(rounds):
            order = list(range(len(cands)))[::1 if r % 2 == 0 else -1]
            for i in order:
                gc.collect()
                t_cpu, t = time.process_time(), time.perf_counter()
                self.renderer.render(scenes[i])
                cands[i].frames_ms.append(1e3 * (time.perf_counter() - t))
                cands[i].frames_cpu_ms.append(1e3 * (time.process_time() - t_cpu))
        for c in cands:
            c.wall_ms = statistics.median(c.frames_ms)
            c.cpu_ms = statistics.median(c.frames_cpu_ms)
            c.ms = c.cpu_ms if self.clock == "cpu" else c.wall_ms

    def check_full(self, c: Candidate) -> dict[str, Any]:
        """The candidate's error at the full size (the truth rendered there too)."""
        return errors(self.image(c.settings, self.full), self.truth(self.full),
                      self.scene.output)

    def transparent(self) -> bool:
        """Whether the GPU composites some mesh of the scene (alpha below 1)."""
        return bool(self.renderer.render(self.scene_at({}, (8, 8))).info.get(
            "transparent_meshes", 0))

