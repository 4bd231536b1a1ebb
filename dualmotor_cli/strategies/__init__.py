"""Backlash compensation strategies, registered by name.

Adding a strategy means one module here that defines ``STRATEGY`` (see :mod:`.base`), its YAML section and a
test; the registry below picks it up by import.
"""

from __future__ import annotations

import importlib

from .base import Strategy

_MODULES = (
    "none",
    "single_motor",
    "thesis",
    "position_error",
    "distributed_integral",
    "constant_preload",
    "load_dependent_bias",
    "full_preload",
    "contact_keeping",
)

REGISTRY: dict[str, Strategy] = {}
for _m in _MODULES:
    _s = importlib.import_module(f"{__name__}.{_m}").STRATEGY
    REGISTRY[_s.name] = _s


def get_strategy(name: str) -> Strategy:
    """The strategy registered as ``name``; ``KeyError`` naming the valid ones otherwise."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown strategy {name!r}; known: {', '.join(REGISTRY)}") from None


__all__ = ["REGISTRY", "Strategy", "get_strategy"]
