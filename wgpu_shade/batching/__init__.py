"""Batch rendering: ``wgpu-shade batch INPUTS... -o OUT_DIR`` and ``wgpu_shade.batch(...)``.

Inputs (``inputs``) are scene files, folders and globs of them and ``.jsonl`` files (a scene a
line); ``--set PATH=V1,V2`` sweeps dotted scene paths (``sweep``; the paths are
:mod:`wgpu_shade.scene.edit`'s, as ``Scene.set``'s), one image per point of their product, named
by its values.  The driver (``run``) validates each scene (a bad one is an error row), skips what
an earlier run finished, and writes each image atomically with its row in
``OUT_DIR/manifest.jsonl`` (``manifest``).  Executors render: ``local`` (spawned worker
processes, each with a warm Renderer) and ``ray`` (Ray actors; the ``ray`` extra).  A front
end: it uses only the public modules (api, scene, encode).

``wgpu_shade.batch(inputs, out_dir, ...)`` is :func:`batch`."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..scene import Scene
from .executor import Executor, Limits
from .inputs import UsageError
from .local import DEFAULT_WORKERS, LocalExecutor
from .run import Summary, _Driver, plan_batch

EXECUTORS = ("local", "ray")


def make_executor(executor: str = "local", workers: int | None = None,
                  limits: Limits | None = None, ray_address: str | None = None,
                  gpus_per_worker: float = 0.0, adapter: str = "auto") -> Executor:
    if executor == "local":
        return LocalExecutor(DEFAULT_WORKERS if workers is None else workers, limits, adapter)
    if executor == "ray":
        from .ray_executor import DEFAULT_ACTORS, RayExecutor

        return RayExecutor(DEFAULT_ACTORS if workers is None else workers, limits, ray_address,
                           gpus_per_worker, adapter=adapter)
    raise UsageError(f"executor {executor!r}: use one of {', '.join(EXECUTORS)}")


def batch(inputs: Sequence[str | Path] | str | Path = (), out_dir: str | Path = "batch-out", *,
          sets: Sequence[str] = (), overrides: dict[str, Any] | None = None,
          format: str = "png", executor: str | Executor = "local", workers: int | None = None,
          ray_address: str | None = None, gpus_per_worker: float = 0.0,
          limits: Limits | None = None, transform: Callable[[Scene], Scene] | None = None,
          progress: bool = False, adapter: str = "auto", tune: str | dict[str, Any] | None = None,
          tune_sample: int = 1, orbit: int = 0) -> Summary:
    """Renders every scene of ``inputs`` (none: the built-in scene) into ``out_dir``, once per
    point of the ``sets`` sweep (``"PATH=V1,V2"`` strings); returns the Summary (its ``rows``
    are the manifest's, ``exit_code`` 0 when all are ok, else 1).

    ``overrides`` ({dotted path: value}) and ``transform`` (Scene -> Scene, run in the driver;
    a ``key`` attribute, if it has one, goes into each row's recipe) apply to every scene.
    ``executor``: "local" (``workers`` processes; 0: this process), "ray" (``workers`` actors,
    on ``ray_address`` or a local cluster), or an executor object.
    ``tune`` (``"max-rmse=1"``, or :func:`wgpu_shade.tune`'s keywords as a dict): the tuner's
    cheapest settings within that budget, chosen on the first ``tune_sample`` valid scenes (the
    most faithful of their choices; kept from ``out_dir/tune.json`` on a rerun), applied to
    every scene and recorded in each row (``tuned``). ``orbit`` N: each scene from N camera
    azimuths, with animations (batching.orbit). ``progress``: a bar on a terminal, plain lines
    elsewhere. Every run writes ``out_dir/index.html``, the contact sheet. Raises UsageError for
    a bad input, --set, format or budget, and TuneError when a sampled scene cannot meet the
    budget (nothing is rendered)."""
    if isinstance(inputs, str | Path):
        inputs = [inputs]
    limits = limits or Limits()
    plan = plan_batch(inputs, sets, overrides, format, transform, orbit)
    if tune is not None:
        if transform is not None:
            raise UsageError("tune and transform: give one of them")
        from .tuned import tune_plan

        tune_plan(plan, tune, tune_sample, Path(out_dir), quiet=not progress)
    if isinstance(executor, str):
        executor = make_executor(executor, workers, limits, ray_address, gpus_per_worker,
                                 adapter)
    return _Driver(plan, Path(out_dir), limits, progress).run(executor)


__all__ = ["EXECUTORS", "Executor", "Limits", "LocalExecutor", "Summary", "UsageError", "batch",
           "make_executor"]
