"""Named tables (the vessels, the scenarios, the capability hulls): one lookup whose error names the valid names."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar

T = TypeVar("T")


def lookup(table: Mapping[str, T], name: Any, what: str, error: type[Exception] = ValueError) -> T:
    """``table[name]``; an unknown (or unhashable) name raises ``error`` naming ``what`` and the valid names."""
    try:
        return table[name]
    except (KeyError, TypeError):
        raise error(f"unknown {what} {name!r}; valid {what}s: {sorted(table)}") from None


__all__ = ["lookup"]
