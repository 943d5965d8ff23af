"""Configuration fields: what a component's frozen config declares about each of its fields.

Every component (a controller, the coordination layer, the glide reference) defines one frozen
dataclass next to its code; the scenario schema (:mod:`coland.harness.scenario`) composes them
and validates every field from the metadata declared here: its range, its choices and what it
means. Nothing is copied field by field.
"""

from __future__ import annotations

from dataclasses import field
from typing import Any


def ranged(default: Any, lo: float | None = None, hi: float | None = None, *,
           lo_open: bool = False, hi_open: bool = False, doc: str = "") -> Any:
    """A numeric field within [lo, hi] (an open end excludes the bound itself)."""
    return field(default=default, metadata={"lo": lo, "hi": hi, "lo_open": lo_open,
                                            "hi_open": hi_open, "doc": doc})


def required(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
             hi_open: bool = False, doc: str = "") -> Any:
    """A numeric field without a default, within [lo, hi]."""
    return field(metadata={"lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open,
                           "doc": doc})


def choice(default: str, choices: tuple[str, ...], doc: str = "") -> Any:
    """A string field that takes one of ``choices``."""
    return field(default=default, metadata={"choices": choices, "doc": doc})


def documented(default: Any = None, doc: str = "", **kwargs: Any) -> Any:
    """A field of any other kind, with its meaning (``default_factory`` may replace default)."""
    if "default_factory" in kwargs:
        return field(default_factory=kwargs["default_factory"], metadata={"doc": doc})
    return field(default=default, metadata={"doc": doc})
