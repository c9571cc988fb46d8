"""The pytest plugin (entry point ``pytest11: wgpu_shade``): rendering tests on lavapipe with
golden images, for any project that has wgpu-shade installed.

Fixtures: ``wgpu_renderer`` (one Renderer for the session, on lavapipe unless
``--wgpu-shade-adapter``) and ``golden`` (``golden.check(img, "name", max_lsb=2, min_psnr=None,
max_share=0.0)`` against ``<golden dir>/name.png``).  Flags: ``--wgpu-shade-update`` writes or
refreshes the goldens instead of comparing; ``--wgpu-shade-report DIR`` writes
``DIR/index.html`` of every failure.  Ini option: ``wgpu_shade_golden_dir`` (default:
``golden/`` beside each test file).  No adapter is an error (the run stops), never a skip.
docs/guides/pytest-plugin.md is the user's page."""

from __future__ import annotations

import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from ..api import ForkedDeviceError, Image, NoAdapterError, Renderer
from . import compare as cmp
from . import report

ADAPTERS = ("lavapipe", "gpu", "auto")
NO_LAVAPIPE = "lavapipe not found: apt-get install mesa-vulkan-drivers"
NO_ADAPTER_EXIT = 3  # pytest's exit status for the run that stops there (as tests/conftest.py)
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*\Z")
UPDATE_FLAG, REPORT_FLAG, ADAPTER_FLAG = ("--wgpu-shade-update", "--wgpu-shade-report",
                                          "--wgpu-shade-adapter")
GOLDEN_DIR_INI = "wgpu_shade_golden_dir"


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("wgpu-shade", "rendering tests with golden images (wgpu-shade)")
    group.addoption(UPDATE_FLAG, action="store_true", default=False,
                    help="write or refresh the golden images instead of comparing with them")
    group.addoption(REPORT_FLAG, metavar="DIR", default=None,
                    help="write DIR/index.html: every golden failure's golden, result and "
                         "difference side by side (offline)")
    group.addoption(ADAPTER_FLAG, choices=ADAPTERS, default=None,
                    help="the wgpu_renderer fixture's adapter (default: lavapipe)")
    parser.addini(GOLDEN_DIR_INI, default="",
                  help="folder of the golden images, relative to the ini file "
                       "(default: golden/ beside each test file)")


@dataclass
class _State:
    update: bool
    report_dir: Path | None
    golden_dir: Path | None  # None: golden/ beside each test file
    failures: list[report.Failure] = field(default_factory=list)
    written: list[Path] = field(default_factory=list)
    report_path: Path | None = None


_STATE = pytest.StashKey[_State]()


def _ini_golden_dir(config: pytest.Config) -> Path | None:
    value = str(config.getini(GOLDEN_DIR_INI)).strip()
    if not value:
        return None
    base = config.inipath.parent if config.inipath else config.rootpath
    return (base / value).resolve()


def pytest_configure(config: pytest.Config) -> None:
    out = config.getoption(REPORT_FLAG)
    config.stash[_STATE] = _State(bool(config.getoption(UPDATE_FLAG)),
                                  None if out is None else Path(out).resolve(),
                                  _ini_golden_dir(config))


def pytest_report_header(config: pytest.Config) -> str:
    st = config.stash[_STATE]
    where = st.golden_dir or "golden/ beside each test file"
    mode = "; writing goldens (--wgpu-shade-update)" if st.update else ""
    return f"wgpu-shade: adapter {adapter_of(config)}, goldens in {where}{mode}"


def adapter_of(config: pytest.Config) -> str:
    return config.getoption(ADAPTER_FLAG) or "lavapipe"


def open_renderer(adapter: str = "lavapipe") -> Renderer:
    """A Renderer on ``adapter``; none there stops the run with an error (exit status 3)."""
    try:
        return Renderer(adapter=adapter)
    except ForkedDeviceError:
        raise
    except NoAdapterError as e:
        head = (f"no hardware GPU adapter ({ADAPTER_FLAG} gpu)" if adapter == "gpu"
                else NO_LAVAPIPE)
        pytest.exit(f"{head}\nwgpu-shade: {e}", returncode=NO_ADAPTER_EXIT)


@pytest.fixture(scope="session")
def wgpu_renderer(pytestconfig: pytest.Config) -> Renderer:
    """One Renderer for the session, on lavapipe unless --wgpu-shade-adapter says otherwise."""
    return open_renderer(adapter_of(pytestconfig))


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


def _slug(nodeid: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", nodeid).strip("_")[-120:]


class Golden:
    """The ``golden`` fixture: compares images with ``directory/<name>.png``; a failure writes
    ``<name>.actual.png``, ``<name>.diff.png`` and a copy of the golden into ``results``."""

    def __init__(self, directory: Path, results: Path, nodeid: str, state: _State) -> None:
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


@pytest.fixture
def golden(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Golden:
    """Compares images with the goldens of this test's folder (or the ini option's)."""
    st = request.config.stash[_STATE]
    results = st.report_dir or tmp_path_factory.getbasetemp() / "wgpu-shade"
    return Golden(st.golden_dir or request.path.parent / "golden",
                  results / _slug(request.node.nodeid), request.node.nodeid, st)


@pytest.hookimpl(tryfirst=True)
def pytest_sessionfinish(session: pytest.Session) -> None:
    st = session.config.stash.get(_STATE, None)
    if st is not None and st.report_dir is not None:
        st.report_path = report.write(st.report_dir, st.failures)


def pytest_terminal_summary(terminalreporter, config: pytest.Config) -> None:
    st = config.stash.get(_STATE, None)
    if st is None:
        return
    if st.written:
        terminalreporter.write_line(f"wgpu-shade: wrote {len(st.written)} golden image(s): "
                                    + ", ".join(str(p) for p in st.written))
    if st.report_path is not None:
        terminalreporter.write_line(f"wgpu-shade: {len(st.failures)} golden failure(s), "
                                    f"report {st.report_path}")
