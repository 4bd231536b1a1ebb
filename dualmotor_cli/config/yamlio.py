"""YAML in and out: loading (duplicate keys are errors), merging with provenance, ``--set`` overrides, the
plain form written beside each result (:func:`to_plain`, :func:`dump_yaml`: floats read back bit for bit) and
its hash (:func:`config_hash`).
"""

from __future__ import annotations

import copy
import dataclasses
import enum
import functools
import hashlib
import json
import math
import numbers
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError, Provenance, _describe, _join, _short_repr


def _drop_descendants(provenance: Provenance, key: str) -> None:
    for k in [k for k in provenance if k.startswith(key + ".") or k.startswith(key + "[")]:
        del provenance[k]


def _record(provenance: Provenance, key: str, value: Any, source: str) -> None:
    provenance[key] = source
    if isinstance(value, Mapping):
        for k, v in value.items():
            _record(provenance, _join(key, k), v, source)


class _UniqueKeys:
    """Rejects duplicate mapping keys (plain PyYAML silently keeps the last one)."""

    def construct_mapping(self, node, deep=False):
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                continue  # let the base class report the unhashable key
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None,
                    None,
                    f"duplicate key {key!r} (first at line {seen[key] + 1})",
                    key_node.start_mark,
                )
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


class _UniqueKeyLoader(_UniqueKeys, yaml.SafeLoader):
    """The pure-Python SafeLoader: slower, but its syntax errors say more (it names a stray tab)."""


# libyaml's parser reads the configuration files 4x faster (every run and import composes them)
_FastUniqueKeyLoader = type("_FastUniqueKeyLoader", (_UniqueKeys, getattr(yaml, "CSafeLoader", yaml.SafeLoader)), {})


def _yaml_error_text(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    context = getattr(exc, "context", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    text = f"YAML syntax error{where}: {problem}"
    if context:
        text += f" ({context})"
    return text


def load_yaml(path: str | Path) -> dict:
    """Read a YAML file whose top level is a mapping (an empty file reads as ``{}``).

    Raises
    ------
    ConfigError
        Missing or unreadable file, YAML syntax error (with line and column), duplicate key, or a top level
        that is not a mapping; ``source`` is ``str(path)``.
    """
    src = str(path)
    p = Path(path)
    if not p.exists():
        raise ConfigError("file not found", source=src)
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"not UTF-8 text ({exc.reason} at byte {exc.start})", source=src) from None
    except OSError as exc:
        raise ConfigError(f"cannot read file: {exc.strerror or exc}", source=src) from None
    # every run composes the same few files: parse each text once, and hand out copies (keyed by the text, not
    # by a timestamp, whose granularity is coarser than a test's rewrite)
    cached = _PARSED.get(text)
    if cached is None:
        cached = _parse_text(text, src)
        if len(text) > _PARSED_MAX_CHARS:  # a large data file is read once anyway: no need to keep it
            return cached
        if len(_PARSED) >= _PARSED_MAX:
            _PARSED.pop(next(iter(_PARSED)))
        _PARSED[text] = cached
    return _fresh_copy(cached)


_PARSED: dict[str, dict] = {}
_PARSED_MAX = 256  # files; the shipped experiments and racks are about 30
_PARSED_MAX_CHARS = 200_000  # the largest shipped file is about 16,000 characters


def _fresh_copy(value: Any) -> Any:
    """A copy sharing no mutable value: the safe loader gives dicts, lists, sets (``!!set``) and immutable scalars."""
    if isinstance(value, dict):
        return {k: _fresh_copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_fresh_copy(v) for v in value]
    if isinstance(value, set):
        return set(value)
    return value


def _parse_text(text: str, src: str) -> dict:
    try:
        data = yaml.load(text, Loader=_FastUniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as fast_exc:
        try:  # read it again for the more telling message of the pure-Python parser
            yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
            exc = fast_exc
        except yaml.YAMLError as slow_exc:
            exc = slow_exc
        raise ConfigError(_yaml_error_text(exc), source=src) from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"top level must be a mapping of sections, got {_describe(data)}", source=src)
    return data


def deep_merge(base: Mapping, override: Mapping) -> dict:
    """A new dict: ``override`` on top of ``base``; nested mappings merge, all else (lists too) is replaced.

    Neither argument is modified and the result shares no mutable values with them.
    """
    out = {k: copy.deepcopy(v) for k, v in base.items()}
    for k, v in override.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = _plain_copy(v)
    return out


def _plain_copy(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _plain_copy(v) for k, v in value.items()}
    return copy.deepcopy(value)


def _merge_tracked(base: dict, override: Mapping, source: str, provenance: Provenance, prefix: str) -> None:
    """In-place deep merge of ``override`` into ``base`` (which we own), recording provenance."""
    for k, v in override.items():
        key = _join(prefix, k)
        if isinstance(v, Mapping) and isinstance(base.get(k), dict):
            provenance[key] = source
            _merge_tracked(base[k], v, source, provenance, key)
        else:
            _drop_descendants(provenance, key)
            base[k] = _plain_copy(v)
            _record(provenance, key, v, source)


def parse_set(expr: str) -> tuple[list[str], Any]:
    """Split ``"a.b.c=value"`` into ``(["a", "b", "c"], value)``; the value is parsed with ``yaml.safe_load``.

    So ``x=3`` gives an int, ``x=[1, 2]`` a list, ``x=true`` a bool, ``x=`` None, ``x=1e-4`` the string
    ``"1e-4"`` (accepted later by float fields), ``x='yes'`` the string ``"yes"``.

    Raises
    ------
    ConfigError
        No ``=``, an empty key or key segment, or a value that is not valid YAML; ``source`` is ``"--set"``
        (or ``"--set EXPR"`` for a bad value).
    """
    if "=" not in expr:
        raise ConfigError(f"expected KEY=VALUE (e.g. rack.gap_motor1_um=3.0), got {expr!r}", source="--set")
    key_text, value_text = expr.split("=", 1)
    key_text = key_text.strip()
    if not key_text:
        raise ConfigError(f"empty key in {expr!r}", source="--set")
    path = [seg.strip() for seg in key_text.split(".")]
    if any(not seg for seg in path):
        raise ConfigError(f"empty key segment in {key_text!r}", source="--set")
    try:
        value = _fresh_copy(_parse_value(value_text))
    except yaml.YAMLError as exc:
        raise ConfigError(
            f"cannot parse value {value_text!r}: {_yaml_error_text(exc)}", key=".".join(path), source="--set"
        ) from None
    return path, value


@functools.lru_cache(maxsize=4096)
def _parse_value(value_text: str) -> Any:
    # a sweep parses the same few override values for every member
    return yaml.safe_load(value_text)


def apply_sets(cfg: Mapping, sets: Iterable[str], provenance: Provenance | None = None) -> dict:
    """A copy of ``cfg`` with each ``--set`` expression applied in order (see :func:`parse_set`).

    Intermediate mappings are created as needed (a null value counts as an empty mapping).  The value
    *replaces* what was there, a mapping value included (``--set strategy={name: x}`` drops the other
    ``strategy`` keys).  If ``provenance`` is given it is updated in place: the key and everything under it
    are recorded as coming from ``"--set EXPR"``.

    Raises
    ------
    ConfigError
        A malformed expression, or a path through a value that is not a mapping.
    """
    out = _plain_copy(dict(cfg))
    prov = provenance if provenance is not None else {}
    for expr in sets:
        path, value = parse_set(expr)
        source = f"--set {expr.strip()}"
        dotted = ".".join(path)
        node = out
        for i, seg in enumerate(path[:-1]):
            child = node.get(seg)
            here = ".".join(path[: i + 1])
            if child is None:
                child = node[seg] = {}
            elif not isinstance(child, dict):
                raise ConfigError(
                    f"cannot set {dotted}: {here} is {_describe(child)}, not a mapping",
                    key=dotted,
                    source=source,
                )
            prov[here] = source
            node = child
        _drop_descendants(prov, dotted)
        node[path[-1]] = _plain_copy(value)
        _record(prov, dotted, value, source)
    return out


def compose(files: Iterable[str | Path], sets: Iterable[str] = ()) -> tuple[dict, Provenance]:
    """Merge the YAML ``files`` in order (later override earlier), then apply ``sets``.

    Returns
    -------
    merged : dict
        The composed configuration (unvalidated).
    provenance : dict[str, str]
        Dotted key -> the file (as given) or ``"--set key=value"`` that last set it; inner mappings are
        recorded too (their last writer).  Pass it to :func:`validate` so errors name the right file.
    """
    merged: dict = {}
    provenance: Provenance = {}
    for f in files:
        _merge_tracked(merged, load_yaml(f), str(f), provenance, "")
    merged = apply_sets(merged, list(sets), provenance)
    return merged, provenance


@functools.cache
def _init_fields(cls: type) -> tuple[dataclasses.Field, ...]:
    # Cached like _type_hints: to_plain and validate_section call it for every instance of a sweep's runs.
    return tuple(f for f in dataclasses.fields(cls) if f.init)


_PLAIN_SCALARS = frozenset({float, int, bool, str, type(None)})  # exactly these types: to_plain returns them as is


def to_plain(obj: Any) -> Any:
    """Dataclass instances (or dicts/lists of them) -> plain YAML/JSON-safe Python data.

    Dataclasses become dicts of their ``init`` fields in field order, tuples become lists, enums their
    values, numpy scalars/arrays Python numbers/lists, paths strings.
    """
    t = type(obj)
    if t in _PLAIN_SCALARS:  # the common leaves first: the ABC checks below cost most of a sweep's hashing
        return obj
    if t is list or t is tuple:
        return [to_plain(v) for v in obj]
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_plain(getattr(obj, f.name)) for f in _init_fields(type(obj))}
    if isinstance(obj, enum.Enum):
        return to_plain(obj.value)
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, numbers.Integral):
        return int(obj)
    if isinstance(obj, numbers.Real):
        return float(obj)
    if isinstance(obj, Mapping):
        return {(k if isinstance(k, (str, int, float, bool)) else str(k)): to_plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    tolist = getattr(obj, "tolist", None)  # numpy arrays and scalars
    if callable(tolist):
        return to_plain(tolist())
    raise TypeError(f"cannot convert {type(obj).__name__} to plain configuration data: {_short_repr(obj)}")


# libyaml's emitter where PyYAML has it (4x faster; the same text, checked by tests/test_config.py).
class _Dumper(getattr(yaml, "CSafeDumper", yaml.SafeDumper)):
    def ignore_aliases(self, data):
        return True


def _represent_float(dumper: yaml.SafeDumper, value: float) -> yaml.ScalarNode:
    if math.isnan(value):
        text = ".nan"
    elif math.isinf(value):
        text = ".inf" if value > 0 else "-.inf"
    else:
        text = repr(value)
        if "e" in text:
            # YAML 1.1 (PyYAML) needs a dot in the mantissa and a signed exponent: 1e-10 -> 1.0e-10.
            mantissa, exponent = text.split("e")
            if "." not in mantissa:
                mantissa += ".0"
            if exponent[0] not in "+-":
                exponent = "+" + exponent
            text = f"{mantissa}e{exponent}"
    return dumper.represent_scalar("tag:yaml.org,2002:float", text)


def _represent_list(dumper: yaml.SafeDumper, value: list | tuple) -> yaml.SequenceNode:
    flow = all(v is None or isinstance(v, (bool, int, float, str)) for v in value)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", list(value), flow_style=flow)


_Dumper.add_representer(float, _represent_float)


_Dumper.add_representer(list, _represent_list)


_Dumper.add_representer(tuple, _represent_list)


def dump_yaml(plain: Any) -> str:
    """YAML text of a resolved configuration (passed through :func:`to_plain`), keys in insertion order.

    Floats are written with ``repr`` so that ``yaml.safe_load`` reads them back exactly and as floats
    (``1e-10`` is written ``1.0e-10``); lists of scalars are written in flow style ``[1.0, 2.0]``.
    """
    return yaml.dump(
        to_plain(plain),
        Dumper=_Dumper,
        sort_keys=False,
        default_flow_style=False,
        allow_unicode=False,  # escape non-ASCII: a raw NEL (\x85) would read back as a line break
        width=110,
    )


def config_hash(plain: Any) -> str:
    """Short (10 hex characters) SHA-256 of the canonical JSON of a resolved configuration.

    Canonical: :func:`to_plain`, keys sorted, no whitespace, floats by ``repr``; independent of key order,
    but ``1`` and ``1.0`` differ (validated configurations have consistent types).
    """
    text = json.dumps(to_plain(plain), sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:10]
