"""The architecture's checks that lint-imports cannot make itself: every subpackage has its
own layers contract, and annotation-only imports count (a loop closed under TYPE_CHECKING is a
loop the code walks at run time: a pass naming the Renderer calls back into it)."""

from __future__ import annotations

from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "wgpu_shade"


def _config() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]


def test_every_subpackage_has_a_layers_contract():
    subs = {".".join(("wgpu_shade", *p.parent.relative_to(PACKAGE).parts))
            for p in PACKAGE.rglob("__init__.py") if p.parent != PACKAGE}
    covered = {c for k in _config()["contracts"] if k["type"] == "layers"
               for c in k.get("containers", [])}
    assert subs - covered == set(), "subpackages without a layers contract"


def test_every_layered_module_is_named():
    """A module its package's contract leaves out would be free to import anything there."""
    for k in _config()["contracts"]:
        if k["type"] != "layers":
            continue
        for container in k["containers"]:
            folder = PACKAGE.joinpath(*container.split(".")[1:])
            named = {n.strip() for layer in k["layers"]
                     for n in layer.replace(":", "|").split("|")}
            modules = {p.stem for p in folder.glob("*.py") if p.stem != "__init__"}
            modules |= {p.name for p in folder.iterdir() if (p / "__init__.py").exists()}
            assert modules - named == set(), f"{container}: modules in no layer"


def test_type_checking_imports_count():
    assert _config()["exclude_type_checking_imports"] is False
