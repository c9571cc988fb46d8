"""The scene reference as markdown, from ``Scene.model_json_schema()`` (the pydantic models are
the one place each field is explained: their docstrings become the schema's descriptions).

Used by ``scene_reference.py`` (the page) and ``lecture.py`` (links from each figure to the
fields it sets); importable without MkDocs, so tests can call it."""

from __future__ import annotations

import json
import re
from typing import Any

from wgpu_shade.scene import Scene

PAGE = "scene/reference.md"


def anchor(model: str, field: str) -> str:
    """The HTML id of a field's row on the reference page, e.g. ``light-spot_cutoff``."""
    return f"{model.lower()}-{field}"


def schema() -> dict[str, Any]:
    return Scene.model_json_schema()


def models(s: dict[str, Any] | None = None) -> dict[str, dict[str, Any]]:
    """Every model of the schema by name, Scene first."""
    s = s or schema()
    top = {k: v for k, v in s.items() if k != "$defs"}
    return {"Scene": top, **s.get("$defs", {})}


def _ref_name(ref: str) -> str:
    return ref.rsplit("/", 1)[-1]


def _type(p: dict[str, Any]) -> str:
    """A short type: ``number``, ``[number × 4]``, ``Light``, ``list of Light``, ``a | b``."""
    if "$ref" in p:
        name = _ref_name(p["$ref"])
        return f"[{name}](#{name.lower()})"
    if "anyOf" in p:
        alts = [a for a in p["anyOf"] if a.get("type") != "null"]
        t = " or ".join(_type(a) for a in alts)
        return t + (" or null" if len(alts) < len(p["anyOf"]) else "")
    if "enum" in p:
        return " \\| ".join(f"`{json.dumps(v)}`" for v in p["enum"])
    if "const" in p:
        return f"`{json.dumps(p['const'])}`"
    t = p.get("type")
    if t == "array":
        if "prefixItems" in p:
            items = p["prefixItems"]
            kinds = {_type(i) for i in items}
            return (f"[{kinds.pop()} × {len(items)}]" if len(kinds) == 1
                    else "[" + ", ".join(_type(i) for i in items) + "]")
        inner = _type(p.get("items", {}))
        return f"list of {inner}"
    if t == "object" and isinstance(p.get("additionalProperties"), dict):
        return f"name → {_type(p['additionalProperties'])}"
    return t or "any"


# pydantic writes ge / le instead of minimum / maximum where a validator precedes the bound
_BOUNDS = (("minimum", "≥ {}"), ("ge", "≥ {}"), ("exclusiveMinimum", "> {}"), ("gt", "> {}"),
           ("maximum", "≤ {}"), ("le", "≤ {}"), ("exclusiveMaximum", "< {}"), ("lt", "< {}"),
           ("minLength", "length ≥ {}"),
           ("minItems", "≥ {} items"), ("maxItems", "≤ {} items"),
           ("maxProperties", "≤ {} entries"))


def _range(p: dict[str, Any], depth: int = 0) -> str:
    """The bounds the schema states, of the value and (one level down) of its items."""
    out = []
    for alt in p.get("anyOf", [p]):
        for key, fmt in _BOUNDS:
            if key in alt and not (key in ("minItems", "maxItems") and "prefixItems" in alt):
                out.append(fmt.format(_num(alt[key])))
        if depth == 0 and alt.get("type") == "array":
            inner = _range(alt.get("items", {}), 1) or ", ".join(
                {_range(i, 1) for i in alt.get("prefixItems", []) if _range(i, 1)})
            if inner:
                out.append(f"each {inner}")
    return ", ".join(dict.fromkeys(out))


def _num(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _value(v: Any) -> str:
    if isinstance(v, dict):
        return "see below" if v else "`{}`"
    return f"`{json.dumps(v, ensure_ascii=False)}`"


def profile_defaults() -> dict[tuple[str, str], dict[str, str]]:
    """What a field left out (null) becomes in each profile, read from the Scene's own
    resolution of the defaults (Scene.light_diffuse, .local_viewer, .output, ...), so the page
    cannot drift from the code."""
    out: dict[tuple[str, str], dict[str, str]] = {}
    for prof in ("standard", "gl"):
        s = Scene.model_validate({"render": {"profile": prof}, "lights": [{}, {}]})
        s4 = Scene.model_validate({"render": {"profile": prof, "msaa": 4}})
        rows = {
            ("Light", "diffuse"): f"light 0 {_value(s.light_diffuse(0))}, "
                                  f"others {_value(s.light_diffuse(1))}",
            ("Light", "specular"): f"light 0 {_value(s.light_specular(0))}, "
                                   f"others {_value(s.light_specular(1))}",
            ("LightModel", "local_viewer"): _value(s.local_viewer),
            ("RenderSettings", "output"): _value(s.output),
            ("RenderSettings", "background"): _value(list(s.background)),
            ("RenderSettings", "clamp_color"): _value(s.clamp_color),
            ("RenderSettings", "reversed_z"): _value(s.reversed_z),
            ("RenderSettings", "transparency"): f"{_value(str(s.transparency))} "
                                                f"(msaa 4: {_value(str(s4.transparency))})",
        }
        for k, v in rows.items():
            out.setdefault(k, {})[prof] = v
    return out


def _clean(text: str) -> str:
    """A description on one line in markdown: reST ````code```` and roles as code, its |s
    escaped for the table."""
    text = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", " ".join(text.split()))
    return text.replace("``", "`").replace("|", "\\|")


def model_table(name: str, m: dict[str, Any], per_profile: dict) -> str:
    lines = [f"## {name} {{#{name.lower()}}}", ""]
    if m.get("description"):
        lines += [_clean(m["description"]).replace("\\|", "|"), ""]
    lines += ["| field | type | range | default: standard | default: gl | description |",
              "|---|---|---|---|---|---|"]
    for field, p in m.get("properties", {}).items():
        if (name, field) in per_profile:
            std, gl = per_profile[(name, field)]["standard"], per_profile[(name, field)]["gl"]
        elif isinstance(p.get("default"), dict) and p["default"] and "$ref" in p:
            ref = _ref_name(p["$ref"])
            std = gl = f"[its fields' defaults](#{ref.lower()})"
        elif "default" in p:
            std = gl = _value(p["default"])
        else:
            std = gl = "required"
        cell = f'<a id="{anchor(name, field)}"></a>`{field}`'
        lines.append(f"| {cell} | {_type(p)} | {_range(p)} | {std} | {gl} | "
                     f"{_clean(p.get('description', ''))} |")
    return "\n".join(lines) + "\n"


def reference_markdown() -> str:
    """Every model's table, Scene first then alphabetically."""
    per_profile = profile_defaults()
    ms = models()
    return "\n".join(model_table(n, m, per_profile) for n, m in ms.items())


def fields_used(data: Any, model: str = "Scene", ms: dict | None = None) -> list[tuple[str, str]]:
    """The (model, field) pairs a scene's JSON sets, in order, each once."""
    ms = ms or models()
    found: dict[tuple[str, str], None] = {}
    _walk(data, model, ms, found)
    return list(found)


def _target(p: dict[str, Any]) -> tuple[str | None, str]:
    """The model a property's value holds, and how: 'one', 'list' or 'map'."""
    for alt in p.get("anyOf", [p]):
        if "$ref" in alt:
            return _ref_name(alt["$ref"]), "one"
        if alt.get("type") == "array" and "$ref" in alt.get("items", {}):
            return _ref_name(alt["items"]["$ref"]), "list"
        if isinstance(alt.get("additionalProperties"), dict) and \
                "$ref" in alt["additionalProperties"]:
            return _ref_name(alt["additionalProperties"]["$ref"]), "map"
    return None, ""


def _walk(data: Any, model: str, ms: dict, found: dict) -> None:
    if not isinstance(data, dict):
        return
    props = ms[model].get("properties", {})
    for key, value in data.items():
        if key not in props:
            continue
        found[(model, key)] = None
        sub, how = _target(props[key])
        if sub is None:
            continue
        items = {"one": [value], "list": value if isinstance(value, list) else [],
                 "map": list(value.values()) if isinstance(value, dict) else []}[how]
        for item in items:
            _walk(item, sub, ms, found)
