"""The base YAML files under ``experiments/`` are the single source of defaults.

Each parameter dataclass declares its fields with :func:`param` (unit, doc, bounds; no value) and takes their
defaults from the composed base files at import with :func:`from_yaml`, so ``RackParams()`` is the rack every
``dualmotor run`` starts from and a default is changed in one place, the YAML.  A field may keep ``None`` as its
code default only if the YAML leaves it unset on purpose (a controller gain that only some presets set).

The files ship inside the package as ``dualmotor_cli/_experiments``, a link to the repository's ``experiments/``
(one copy in git; a built wheel holds the files themselves).
"""

from __future__ import annotations

import dataclasses
import functools
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from . import config
from .experiments import BASE_FILES

__all__ = ["base_dir", "composed", "from_yaml", "param", "section", "value"]


def base_dir() -> Path:
    """The packaged experiments directory (in a source checkout without symlinks: the repository's)."""
    here = Path(__file__).resolve().parent
    packaged = here / "_experiments"
    return packaged if packaged.is_dir() else here.parent / "experiments"


@functools.cache
def composed() -> tuple[dict, config.Provenance]:
    """The base files composed in order (:data:`dualmotor_cli.experiments.BASE_FILES`) and their provenance."""
    d = base_dir()
    return config.compose([d / f for f in BASE_FILES])


def section(path: str) -> dict:
    """The composed mapping at a dotted path (``"rack"``, ``"strategy.thesis"``); ``{}`` if the YAML has none."""
    node: Any = composed()[0]
    for part in path.split("."):
        node = node.get(part) if isinstance(node, Mapping) else None
    return dict(node or {})


def value(key: str) -> Any:
    """One composed default by dotted key, e.g. ``value("simulation.substeps")`` (KeyError if the YAML has none)."""
    head, _, name = key.rpartition(".")
    data = section(head)
    if name not in data:
        raise KeyError(f"{key}: not set in the base YAML ({base_dir()})")
    return data[name]


def param(unit: str, doc: str, *, default: Any = dataclasses.MISSING, **bounds) -> Any:
    """A dataclass field with its unit, doc and bounds (:mod:`dualmotor_cli.config` metadata); the default comes
    from the YAML (:func:`from_yaml`).  ``default=None`` only for a field the YAML leaves unset on purpose."""
    if default is not dataclasses.MISSING and default is not None:
        raise TypeError("defaults live in the base YAML; a code default may only be None")
    return dataclasses.field(default=default, metadata={"unit": unit, "doc": doc, **bounds})


def from_yaml(path: str, *, presets: Mapping[str, Mapping] | None = None):
    """Class decorator (below ``@dataclass``): each field's default is the composed base YAML's value at ``path``.

    Parameters
    ----------
    path : str
        Dotted path of the section, e.g. ``"rack"`` or ``"strategy.thesis"``.
    presets : mapping, optional
        Named presets the section may select with a ``preset`` key (filled under its explicit keys, as the
        configuration loader does).

    Raises
    ------
    TypeError
        At import: a field without a YAML value (and without a None code default), or a YAML key without a field.
    ConfigError
        At import: a YAML value that does not validate (naming the key and the file).
    """

    def decorate(cls: type) -> type:
        provenance = dict(composed()[1])
        data = config.split_tunable(section(path))[0]  # a tuner's ranges (config.validate_tunable), no field
        if presets is not None:
            data = config.apply_preset(data, presets, prefix=path, provenance=provenance)
        hints = typing.get_type_hints(cls, include_extras=True)
        names = list(cls.__dict__.get("__annotations__", {}))
        unknown = [k for k in data if k not in names]
        if unknown:
            raise TypeError(f"{path}.{unknown[0]}: set in the base YAML but {cls.__name__} has no such field")
        for name in names:
            f = cls.__dict__.get(name)
            if not isinstance(f, dataclasses.Field):
                raise TypeError(f"{cls.__name__}.{name}: declare it with defaults.param(...)")
            key = f"{path}.{name}"
            if name in data:
                f.default = config.coerce(data[name], hints[name], key, f.metadata, provenance)
                source = config.source_for(key, provenance) or "?"
                if source.endswith(".yaml"):
                    source = f"experiments/{Path(source).name}"
                f.metadata = types.MappingProxyType({**f.metadata, "default_source": source})
            elif f.default is not None:
                raise TypeError(f"{key}: no default in the base YAML ({base_dir()}) and none may live in code")
        return cls

    return decorate
