"""Error replies: :class:`ApiError` is ``{"error": kind, "detail": ..., **extra}`` with a status;
the helpers make the two most common kinds (an invalid scene, a limit exceeded)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .config import ServiceConfig


class ApiError(Exception):
    """An error reply: ``{"error": kind, "detail": ..., **extra}`` with ``status``."""

    def __init__(self, status: int, error: str, detail: str,
                 headers: dict[str, str] | None = None, **extra: Any) -> None:
        super().__init__(detail)
        self.status, self.error, self.detail = status, error, detail
        self.headers, self.extra = headers or {}, extra

    def body(self) -> dict[str, Any]:
        return {"error": self.error, "detail": self.detail, **self.extra}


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
