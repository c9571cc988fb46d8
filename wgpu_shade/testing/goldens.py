"""The ``golden`` fixture's comparisons (pytest_plugin makes one a test): an image against
``<golden dir>/<name>.png`` with the tolerance stated, the files a failure leaves, and the
goldens written with ``--wgpu-shade-update``.  Imported when the fixture is first used, so a
pytest run that uses none of the plugin's fixtures loads neither this nor wgpu."""

from __future__ import annotations

import re
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest

from ..api import Image
from . import compare as cmp
from . import report

if TYPE_CHECKING:
    from .session import State

from .session import UPDATE_FLAG

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*\Z")


@dataclass(frozen=True)
class Outcome:
    """What ``golden.compare`` found; ``comparison`` is None where the golden is missing,
    has another size, or was (re)written."""

    ok: bool
    message: str
    golden: Path
    comparison: cmp.Comparison | None = None
    actual: Path | None = None
    diff: Path | None = None
    updated: bool = False


def slug(nodeid: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", nodeid).strip("_")[-120:]


class Golden:
    """The ``golden`` fixture: compares images with ``directory/<name>.png``; a failure writes
    ``<name>.actual.png``, ``<name>.diff.png`` and a copy of the golden into ``results``."""

    def __init__(self, directory: Path, results: Path, nodeid: str, state: State) -> None:
        self.directory, self.results, self.nodeid = directory, results, nodeid
        self._state = state

    def path(self, name: str) -> Path:
        if not isinstance(name, str) or not _NAME.match(name) or name.lower().endswith(".png"):
            raise ValueError("name must be a file name stem (letters, digits, '.', '_', '-'; "
                             f"no folder, no .png): got {name!r}")
        return self.directory / f"{name}.png"

    def check(self, img: Image | np.ndarray | str | Path, name: str, max_lsb: int = 2,
              min_psnr: float | None = None, max_share: float = 0.0) -> Outcome:
        """As :meth:`compare`, and a failure fails the test with the outcome's message."""
        out = self.compare(img, name, max_lsb, min_psnr, max_share)
        if not out.ok:
            pytest.fail(out.message, pytrace=False)
        return out

    def compare(self, img: Image | np.ndarray | str | Path, name: str, max_lsb: int = 2,
                min_psnr: float | None = None, max_share: float = 0.0) -> Outcome:
        """``img`` (a rendered Image, a uint8 array or a PNG file) against the golden ``name``:
        it passes when at most ``max_share`` of the pixels differ by more than ``max_lsb`` in
        a channel, or (given ``min_psnr``) when the PSNR is at least that many dB."""
        tol = cmp.Tolerance(max_lsb, min_psnr, max_share)
        gpath, arr = self.path(name), cmp.as_array(img)
        if self._state.update:
            return self._update(arr, gpath)
        if not gpath.is_file():
            actual = cmp.write_png(arr, self.results / f"{name}.actual.png")
            return self._fail(name, f"golden {name!r}: {gpath} does not exist; run pytest with "
                              f"{UPDATE_FLAG} to write it (this result: {actual})",
                              gpath, actual)
        want = cmp.read_png(gpath)
        if want.shape != arr.shape:
            actual = cmp.write_png(arr, self.results / f"{name}.actual.png")
            return self._fail(name, f"golden {name!r}: the result is {_dims(arr)}, {gpath} is "
                              f"{_dims(want)}; wrote {actual}", gpath, actual, golden=gpath)
        c = cmp.compare(arr, want)
        if c.passes(tol):
            return Outcome(True, f"golden {name!r}: {c.describe(tol)}", gpath, c)
        return self._mismatch(name, arr, gpath, c, tol)

    def _mismatch(self, name: str, arr: np.ndarray, gpath: Path, c: cmp.Comparison,
                  tol: cmp.Tolerance) -> Outcome:
        actual = cmp.write_png(arr, self.results / f"{name}.actual.png")
        diff = cmp.write_png(cmp.heat_map(c.diff), self.results / f"{name}.diff.png")
        msg = (f"golden {name!r} differs from {gpath}: {c.describe(tol)}; wrote {actual} and "
               f"{diff} (heat map of |difference|, white = {c.max_lsb} LSB); if the change is "
               f"intended, rerun with {UPDATE_FLAG}")
        return self._fail(name, msg, gpath, actual, golden=gpath, diff=diff, comparison=c)

    def _fail(self, name: str, msg: str, gpath: Path, actual: Path, golden: Path | None = None,
              diff: Path | None = None, comparison: cmp.Comparison | None = None) -> Outcome:
        if golden is not None:  # a copy beside the result, so a report folder stands alone
            golden = self.results / f"{name}.golden.png"
            shutil.copyfile(gpath, golden)
        self._state.failures.append(report.Failure(self.nodeid, name, msg, golden, actual, diff))
        return Outcome(False, msg, gpath, comparison, actual, diff)

    def _update(self, arr: np.ndarray, gpath: Path) -> Outcome:
        if gpath.is_file() and np.array_equal(cmp.read_png(gpath), arr):
            return Outcome(True, f"golden {gpath} is up to date", gpath, updated=False)
        verb = "refreshed" if gpath.is_file() else "wrote"
        cmp.write_png(arr, gpath)
        self._state.written.append(gpath)
        return Outcome(True, f"{verb} golden {gpath}", gpath, updated=True)


def _dims(a: np.ndarray) -> str:
    return f"{a.shape[1]}x{a.shape[0]} with {a.shape[2]} channel(s)"
