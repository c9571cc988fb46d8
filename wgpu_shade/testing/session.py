"""The pytest plugin's command-line flags and ini option, named once (the plugin declares them;
its messages cite them), and its session's state: what the golden comparisons found and wrote
(light: the plugin's import loads this, not the comparisons)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from . import report

UPDATE_FLAG = "--wgpu-shade-update"
REPORT_FLAG = "--wgpu-shade-report"
ADAPTER_FLAG = "--wgpu-shade-adapter"
GOLDEN_DIR_INI = "wgpu_shade_golden_dir"


@dataclass
class State:
    update: bool
    report_dir: Path | None
    golden_dir: Path | None  # None: golden/ beside each test file
    failures: list[report.Failure] = field(default_factory=list)
    written: list[Path] = field(default_factory=list)
    report_path: Path | None = None
    used: str | None = None  # the adapter, once a fixture of the plugin was used
