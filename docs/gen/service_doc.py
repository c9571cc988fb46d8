"""The service reference from the FastAPI app's OpenAPI document (``create_app().openapi()``,
what ``GET /openapi.json`` serves): every path and method with its parameters, request bodies,
responses and headers; the Scene body links to the scene reference."""

from __future__ import annotations

import json
from typing import Any

PAGE = "reference/service.md"


def openapi() -> dict[str, Any]:
    from wgpu_shade.service import ServiceConfig, create_app

    # the defaults, whatever WGPU_SHADE_* the building machine has set
    return create_app(ServiceConfig(), token="").openapi()


def _schema_name(s: dict[str, Any]) -> str:
    if "$ref" in s:
        name = s["$ref"].rsplit("/", 1)[-1]
        return f"[{name}](../scene/reference.md#{name.lower()})" if name != "Error" else "`Error`"
    if s.get("type") == "object" and "properties" in s:
        return "object: " + ", ".join(f"`{k}`" for k in s["properties"])
    return f"`{s.get('type', 'any')}`"


def _clean(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def operation_markdown(path: str, method: str, op: dict[str, Any]) -> list[str]:
    out = [f"## `{method.upper()} {path}`", ""]
    if op.get("description") or op.get("summary"):
        out += [_clean(op.get("description") or op["summary"]), ""]
    params = op.get("parameters", [])
    if params:
        out += ["| parameter | in | values | default | description |", "|---|---|---|---|---|"]
        for p in params:
            s = p.get("schema", {})
            values = " \\| ".join(f"`{v}`" for v in s.get("enum", [])) or f"`{s.get('type')}`"
            out.append(f"| `{p['name']}` | {p['in']} | {values} | "
                       f"`{json.dumps(s.get('default'))}` | {_clean(p.get('description', ''))} |")
        out.append("")
    body = op.get("requestBody", {}).get("content", {})
    if body:
        out += ["**Request body:**", ""]
        out += [f"- `{ctype}`: {_schema_name(c.get('schema', {}))}" for ctype, c in body.items()]
        out.append("")
    out += ["| status | meaning | content | headers |", "|---|---|---|---|"]
    for status, r in op.get("responses", {}).items():
        content = ", ".join(f"`{c}`" for c in r.get("content", {})) or "–"
        headers = "; ".join(f"`{h}`: {_clean(v.get('description', ''))}"
                            for h, v in r.get("headers", {}).items()) or "–"
        out.append(f"| {status} | {_clean(r.get('description', ''))} | {content} | {headers} |")
    return out + [""]


def error_markdown(spec: dict[str, Any]) -> list[str]:
    err = spec.get("components", {}).get("schemas", {}).get("Error")
    if not err:
        return []
    out = ["## Error replies", "", _clean(err.get("description", "")), "",
           "| field | type | description |", "|---|---|---|"]
    for k, p in err.get("properties", {}).items():
        out.append(f"| `{k}` | `{p.get('type', 'any')}` | {_clean(p.get('description', ''))} |")
    return out + [""]


def service_markdown() -> str:
    spec = openapi()
    info = spec.get("info", {})
    lines = [f"OpenAPI {spec.get('openapi', '')}, *{info.get('title', '')}* "
             f"{info.get('version', '')}, with the default limits.", ""]
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            lines += operation_markdown(path, method, op)
    return "\n".join(lines + error_markdown(spec))
