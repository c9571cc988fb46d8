"""Error replies: :class:`ApiError` is ``{"error": kind, "detail": ..., **extra}`` with a status;
the helpers make the two most common kinds (an invalid scene, a limit exceeded)."""

from __future__ import annotations

import math
import re
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .config import ServiceConfig


class ApiError(Exception):
    """An error reply: ``{"error": kind, "detail": ..., **extra}`` with ``status``."""

    def __init__(self, status: int, error: str, detail: str,
                 headers: dict[str, str] | None = None, **extra: Any) -> None:
        detail = public_text(detail)
        super().__init__(detail)
        self.status, self.error, self.detail = status, error, detail
        self.headers, self.extra = headers or {}, extra

    def body(self) -> dict[str, Any]:
        return {"error": self.error, "detail": self.detail, **self.extra}


# What a reply never shows (the docs promise it): Python's and the libraries' own words.  Known
# texts are said again in the user's terms; then URLs, object reprs, pydantic's "[type=...]"
# notes, module prefixes and Python's type names go.  (Folders are cut where the text is made:
# paths.scrub.)
_REWRITES = (
    (r"Exceeds the limit \((\d+) digits\) for integer string conversion[^;]*;? ?"
     r"(?:use sys\.set_int_max_str_digits\(\) to increase the limit)?",
     r"a number has more than \1 digits"),
    (r"Too much memory used in text chunks[^\n]*", "its text chunks are too large"),
    (r"Decompressed Data Too Large", "it decompresses to too much data"),
    (r"\d+ validation errors? for \w+\s*", ""),
    (r"list indices must be integers or slices, not (\w+)",
     lambda m: f"an index is {_kind(m[1])}, not an integer"),
    (r"'(\w+)' object has no attribute '\w+'",
     lambda m: f"a value is {_kind(m[1])} where another kind was expected"),
    (r"'(\w+)' object is not (?:subscriptable|iterable|callable)",
     lambda m: f"a value is {_kind(m[1])} where a list or object was expected"),
    (r"No module named '[\w.]+'", "a library it needs is not installed"),
    (r"https?://\S+", ""),
    (r"For further information visit\s*", ""),
    (r"\s*\[type=[^\]]*\]", ""),
    (r"<[^<>]*? at 0x[0-9a-fA-F]+>", "an object"),
    (r"\b(?:numpy|np|builtins|pydantic_core|pydantic|PIL|trimesh)\.(?=\w)", ""),
    (r"\b[A-Z]\w*Plugin\.(\w+)", r"\1"),
    (r"\bNoneType\b", "null"),
    (r"\bsys\.\w+\(\)", "a setting"),
)
_COMPILED = [(re.compile(a), b) for a, b in _REWRITES]
_KINDS = {"str": "a string", "int": "an integer", "float": "a number", "dict": "an object",
          "list": "a list", "tuple": "a list", "bool": "a boolean", "NoneType": "null"}


def _kind(python_type: str) -> str:
    return _KINDS.get(python_type, "another kind of value")


def public_text(text: str) -> str:
    """``text`` without Python's or its libraries' internals (see _REWRITES)."""
    for pattern, repl in _COMPILED:
        text = pattern.sub(repl, text)
    return re.sub(r"[ \t]+\n", "\n", text).strip()


# every ``error`` an ApiError carries (the failures metric has one series each)
FAILURE_KINDS = ("invalid_request", "invalid_scene", "limit_exceeded", "overloaded", "timeout",
                 "cancelled", "render_failed", "unavailable", "internal_error", "unauthorized")


def invalid(detail: str) -> ApiError:
    return ApiError(422, "invalid_scene", detail)


def over_limit(name: str, value: float | str, limit: float, what: str,
               status: int = 422) -> ApiError:
    return ApiError(status, "limit_exceeded", f"{what} = {value} exceeds {name} ({limit})",
                    limit=name, max=limit, value=value)


def check_limit(cfg: ServiceConfig, name: str, value: float, what: str,
                status: int = 422) -> None:
    if value > getattr(cfg, name):
        raise over_limit(name, value, getattr(cfg, name), what, status)


def json_number(v: float) -> float | str:
    """``v`` as JSON can carry it (no inf, no 4000-digit integers)."""
    try:
        return float(v) if math.isfinite(v) and abs(v) < 1e300 else f"{v:.3g}"
    except OverflowError:
        return f"{float('inf')}"


def short(msg: str, limit: int = 4000) -> str:
    return msg if len(msg) <= limit else msg[:limit] + f"... ({len(msg) - limit} more characters)"
