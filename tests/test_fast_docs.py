"""scene/fastdocs.py: the scene models' field descriptions from one parse of schema.py are
pydantic's own, model for model (every JSON schema equal), and it is really in use."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

DUMP = """
import json, pydantic
from wgpu_shade.scene import schema
from pydantic._internal import _fields
out = {}
for name, value in sorted(vars(schema).items()):
    if (isinstance(value, type) and issubclass(value, pydantic.BaseModel)
            and value.__module__ == schema.__name__):
        out[name] = {"json": value.model_json_schema(),
                     "fields": {k: f.description for k, f in value.model_fields.items()}}
print(json.dumps({"models": out, "restored": _fields.extract_docstrings_from_cls.__module__}))
"""


def _dump(fast: bool) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "WGPU_SHADE_FAST_DOCS": "1" if fast else "0"}
    p = subprocess.run([sys.executable, "-c", DUMP], env=env, capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_the_descriptions_are_pydantics_own():
    fast, slow = _dump(True), _dump(False)
    assert fast["models"].keys() == slow["models"].keys() and len(fast["models"]) >= 10
    described = 0
    for name, model in slow["models"].items():
        assert fast["models"][name] == model, name
        described += sum(d is not None for d in model["fields"].values())
    assert described > 50  # the docstrings are really there, both ways
    assert fast["restored"] == slow["restored"] == "pydantic._internal._docs_extraction"


def test_class_docstrings_reads_what_pydantic_reads():
    """On a small source: docstrings under annotated fields only, classes defined twice left
    to pydantic."""
    from wgpu_shade.scene.fastdocs import class_docstrings

    src = ('class A:\n    x: int = 1\n    """X."""\n    y = 2\n    """not a field"""\n'
           '    z: int\n\n    """  Z,\n    two lines."""\n'
           'class B:\n    pass\nclass B:\n    b: int\n    """b"""\n')
    assert class_docstrings(src) == {"A": {"x": "X.", "z": "Z,\ntwo lines."}}


def test_the_fast_search_is_used(monkeypatch):
    """Installed, pydantic's own source search is not run for the module's classes (and is
    again once restored)."""
    from pydantic._internal import _docs_extraction

    from wgpu_shade.scene import fastdocs

    calls = []
    original = _docs_extraction._extract_source_from_frame
    monkeypatch.setattr(_docs_extraction, "_extract_source_from_frame",
                        lambda cls: calls.append(cls.__name__) or original(cls))
    path = ROOT / "tests" / "_fast_docs_model.py"

    def define() -> type:
        ns = {"__name__": "fast_docs_probe"}
        exec(compile(path.read_text(), str(path), "exec"), ns)
        return ns["Probe"]

    restore = fastdocs.install("fast_docs_probe", str(path))
    try:
        fast = define()
    finally:
        restore()
    assert calls == []
    assert fast.model_fields["size"].description == "The size, in metres."
    slow = define()
    assert calls == ["Probe"]
    assert slow.model_fields["size"].description == "The size, in metres."
