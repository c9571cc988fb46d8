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

from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from . import report
from .session import ADAPTER_FLAG, GOLDEN_DIR_INI, REPORT_FLAG, UPDATE_FLAG, State

if TYPE_CHECKING:
    from ..api import Renderer
    from .goldens import Golden

ADAPTERS = ("lavapipe", "gpu", "auto")
NO_LAVAPIPE = "lavapipe not found: apt-get install mesa-vulkan-drivers"
NO_ADAPTER_EXIT = 3  # pytest's exit status for the run that stops there (as tests/conftest.py)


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


_STATE = pytest.StashKey[State]()


def _ini_golden_dir(config: pytest.Config) -> Path | None:
    value = str(config.getini(GOLDEN_DIR_INI)).strip()
    if not value:
        return None
    base = config.inipath.parent if config.inipath else config.rootpath
    return (base / value).resolve()


def pytest_configure(config: pytest.Config) -> None:
    out = config.getoption(REPORT_FLAG)
    config.stash[_STATE] = State(bool(config.getoption(UPDATE_FLAG)),
                                  None if out is None else Path(out).resolve(),
                                  _ini_golden_dir(config))


def adapter_of(config: pytest.Config) -> str:
    return config.getoption(ADAPTER_FLAG) or "lavapipe"


def open_renderer(adapter: str = "lavapipe") -> Renderer:
    """A Renderer on ``adapter``; none there stops the run with an error (exit status 3)."""
    from ..api import ForkedDeviceError, NoAdapterError, Renderer  # wgpu: only when used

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
    pytestconfig.stash[_STATE].used = adapter_of(pytestconfig)
    return open_renderer(adapter_of(pytestconfig))


@pytest.fixture
def golden(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Golden:
    """Compares images with the goldens of this test's folder (or the ini option's)."""
    from .goldens import Golden, slug

    st = request.config.stash[_STATE]
    st.used = st.used or adapter_of(request.config)
    results = st.report_dir or tmp_path_factory.getbasetemp() / "wgpu-shade"
    return Golden(st.golden_dir or request.path.parent / "golden",
                  results / slug(request.node.nodeid), request.node.nodeid, st)


@pytest.hookimpl(tryfirst=True)
def pytest_sessionfinish(session: pytest.Session) -> None:
    st = session.config.stash.get(_STATE, None)
    if st is not None and st.report_dir is not None:
        st.report_path = report.write(st.report_dir, st.failures)


def pytest_terminal_summary(terminalreporter, config: pytest.Config) -> None:
    st = config.stash.get(_STATE, None)
    if st is None or st.used is None:  # quiet in a run that did not use the plugin
        return
    where = st.golden_dir or "golden/ beside each test file"
    terminalreporter.write_line(f"wgpu-shade: adapter {st.used}, goldens in {where}")
    if st.written:
        terminalreporter.write_line(f"wgpu-shade: wrote {len(st.written)} golden image(s): "
                                    + ", ".join(str(p) for p in st.written))
    if st.report_path is not None:
        terminalreporter.write_line(f"wgpu-shade: {len(st.failures)} golden failure(s), "
                                    f"report {st.report_path}")
