"""A PLC map (``experiments/plc/NAME.yaml``): our configuration keys beside the PLC's symbols and IEC types, the
unit each is stored in, the logging channels and the PLC-side sample buffer (docs/plc.md).

The map is validated on load: a bad entry is one :class:`~dualmotor_cli.config.ConfigError` line naming the
key and the file (exit code 2).  This module needs no ADS library: the IEC types are described by their
``struct`` codes here, and :mod:`.ads` turns them into pyads types.
"""

from __future__ import annotations

import math
import os
import struct
from dataclasses import dataclass
from pathlib import Path

from .. import experiments as expmod
from ..config import ConfigError, load_yaml

__all__ = [
    "IEC_TYPES",
    "MAPS_SUBDIR",
    "BufferSpec",
    "Channel",
    "IecType",
    "Parameter",
    "PlcMap",
    "load_map",
    "map_names",
]

#: PLC maps live in this subdirectory of the experiments directory (``--map NAME``).
MAPS_SUBDIR = "plc"


@dataclass(frozen=True)
class IecType:
    """An IEC 61131-3 elementary type as ADS transfers it (little endian)."""

    name: str
    code: str  # struct format character
    integer: bool
    lo: float
    hi: float

    @property
    def size(self) -> int:
        return struct.calcsize("<" + self.code)

    @property
    def mantissa_bits(self) -> int | None:
        """Significand bits of a floating type (REAL 24, LREAL 53), None for the others."""
        return {"f": 24, "d": 53}.get(self.code)


def _int(name: str, code: str) -> IecType:
    bits = 8 * struct.calcsize(code)
    signed = code.islower()
    return IecType(
        name, code, True, -(2 ** (bits - 1)) if signed else 0, 2 ** (bits - 1) - 1 if signed else 2**bits - 1
    )


#: The elementary types a map may name (IEC 61131-3; TwinCAT's sizes).
IEC_TYPES: dict[str, IecType] = {
    "BOOL": IecType("BOOL", "?", True, 0, 1),
    "SINT": _int("SINT", "b"),
    "USINT": _int("USINT", "B"),
    "INT": _int("INT", "h"),
    "UINT": _int("UINT", "H"),
    "DINT": _int("DINT", "i"),
    "UDINT": _int("UDINT", "I"),
    "LINT": _int("LINT", "q"),
    "ULINT": _int("ULINT", "Q"),
    "REAL": IecType("REAL", "f", False, -3.4028234663852886e38, 3.4028234663852886e38),
    "LREAL": IecType("LREAL", "d", False, -1.7976931348623157e308, 1.7976931348623157e308),
}


@dataclass(frozen=True)
class Parameter:
    """One configuration key on the PLC.

    The PLC holds ``value * scale`` (``scale`` converts our unit to ``unit``, the PLC's).  ``resolution`` [our
    unit] is the most the stored value may differ from ours: 0 (the default) for an integer type asks for a
    whole number of PLC steps; a REAL or LREAL always stores the nearest number it has, and ``resolution``
    then says how close that must be (default: any, the type's own precision).  ``limit`` [our unit] is the
    largest magnitude the PLC takes; a key in permille (of u_max) defaults to the drives' ±1000 (table 2.1), and
    a total of both motors (``hysteresis_permille``) says ``limit: 2000``.
    """

    key: str
    symbol: str
    type: IecType
    scale: float = 1.0
    unit: str = ""
    resolution: float = 0.0
    limit: float | None = None  # largest |value| [our unit] the PLC takes (None: a permille key's ±1000)

    def to_plc(self, value) -> float | int | bool:
        """Our value in the PLC's unit and type (bool for BOOL, int for the integers, float otherwise)."""
        if self.type.name == "BOOL":
            return bool(value)
        x = float(value) * self.scale
        return int(round(x)) if self.type.integer else x

    def from_plc(self, plc_value) -> float | bool:
        """A PLC value in our unit."""
        if self.type.name == "BOOL":
            return bool(plc_value)
        return float(plc_value) / self.scale


@dataclass(frozen=True)
class Channel:
    """One logging channel: a raw-log column, the PLC symbol it is sampled from, its type and scale."""

    column: str
    symbol: str
    type: IecType
    scale: float = 1.0  # raw-log value = PLC value * scale (table 2.1 units)


@dataclass(frozen=True)
class BufferSpec:
    """The PLC-side sample ring (docs/plc.md, "The sample buffer")."""

    samples: str  # ARRAY[0..length-1] OF ST_LogSample
    length: int
    counter: str  # UDINT: samples written since the recording started
    record: str  # BOOL: the host sets it to start a recording (a rising edge resets the counter)
    experiment: str  # STRING(80): the experiment the twin runs when a recording starts
    cycle_counter_type: IecType  # the first field of every sample: the task's cycle count


@dataclass(frozen=True)
class PlcMap:
    """A validated PLC map."""

    name: str
    path: Path
    ams_port: int
    cycle_ms: int
    parameters: tuple[Parameter, ...]
    channels: tuple[Channel, ...]
    buffer: BufferSpec

    def parameter(self, key: str) -> Parameter | None:
        return next((p for p in self.parameters if p.key == key), None)

    def sample_format(self) -> str:
        """The ``struct`` format of one ring entry (pack_mode 1: no padding): the cycle count, the channels."""
        return "<" + self.buffer.cycle_counter_type.code + "".join(c.type.code for c in self.channels)

    def sample_size(self) -> int:
        return struct.calcsize(self.sample_format())

    def channel_map(self) -> dict[str, str]:
        """Raw-log column -> PLC symbol: the ``--channels`` file of a Scope View export of the same channels."""
        return {c.column: c.symbol for c in self.channels}


def map_names(exp_dir: str | os.PathLike | None = None) -> list[str]:
    """The maps of the experiments directory's ``plc/`` subdirectory."""
    d = expmod.experiments_dir(exp_dir) / MAPS_SUBDIR
    return sorted(p.stem for p in d.glob("*.yaml")) if d.is_dir() else []


def _map_path(name: str | os.PathLike, exp_dir) -> Path:
    p = Path(name)
    if p.suffix in (".yaml", ".yml") or p.is_file():
        if not p.is_file():
            raise ConfigError("no such file", source=os.fspath(p))
        return p
    d = expmod.experiments_dir(exp_dir) / MAPS_SUBDIR
    cand = d / f"{name}.yaml"
    if not cand.is_file():
        known = ", ".join(map_names(exp_dir)) or f"none in {d}"
        raise ConfigError(f"unknown PLC map {str(name)!r}; known: {known}", source="--map")
    return cand


def _type(value, key: str, src: str, *, allowed=None) -> IecType:
    name = str(value).upper() if isinstance(value, str) else None
    if name not in IEC_TYPES or (allowed is not None and name not in allowed):
        names = allowed or list(IEC_TYPES)
        raise ConfigError(f"unknown IEC type {value!r}; known: {', '.join(names)}", key=key, source=src)
    return IEC_TYPES[name]


def _number(value, key: str, src: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"expected a number, got {value!r}", key=key, source=src)
    if positive and not value > 0:
        raise ConfigError(f"must be > 0, got {value!r}", key=key, source=src)
    return float(value)


def _entry(value, key: str, src: str, fields: set[str]) -> dict:
    """``{symbol: S, type: T, ...}``; a bare type name is ``{type: T}``."""
    if isinstance(value, str):
        value = {"type": value}
    if not isinstance(value, dict):
        raise ConfigError(
            f"expected a mapping {{symbol, type, ...}} or a type name, got {value!r}", key=key, source=src
        )
    for k in value:
        if k not in fields:
            raise ConfigError(f"unknown key {k!r} (known: {', '.join(sorted(fields))})", key=f"{key}.{k}", source=src)
    for k in ("symbol", "type"):
        if k not in value:
            raise ConfigError(f"missing {k!r}", key=key, source=src)
    if not isinstance(value["symbol"], str) or not value["symbol"].strip():
        raise ConfigError(f"expected a PLC symbol name, got {value['symbol']!r}", key=f"{key}.symbol", source=src)
    return value


def _config_key_exists(key: str) -> bool:
    """Whether ``key`` names a leaf of the run configuration's schema (the one validator's fields)."""
    from ..config import field_docs
    from ..run.config import AnalysisParams, SimulationParams

    section, _, rest = key.partition(".")
    if section == "strategy":
        from ..strategies import REGISTRY

        name, _, param = rest.partition(".")
        return name in REGISTRY and param in {d.key for d in field_docs(REGISTRY[name].params_cls)}
    classes = {"simulation": SimulationParams, "analysis": AnalysisParams}
    if section == "controller":
        from ..control.params import ControllerParams as cls
    elif section == "rack":
        from ..rack.params import RackParams as cls
    elif section in classes:
        cls = classes[section]
    else:
        return False
    return rest in {d.key for d in field_docs(cls)}


def load_map(name: str | os.PathLike, exp_dir: str | os.PathLike | None = None) -> PlcMap:
    """Read and validate ``experiments/plc/NAME.yaml`` (or the YAML file ``name``).

    Raises
    ------
    ConfigError
        One line naming the key and the file: an unknown configuration key or channel, an unknown IEC type, a
        symbol used twice, a missing buffer symbol, a non-positive scale or buffer length.
    """
    from ..logs import OPTIONAL_COLUMNS, REQUIRED_COLUMNS

    path = _map_path(name, exp_dir)
    src = os.fspath(path)
    data = load_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError("a PLC map is a mapping with plc, parameters, channels and buffer", source=src)
    for k in data:
        if k not in ("plc", "parameters", "channels", "buffer"):
            raise ConfigError(f"unknown section {k!r} (known: plc, parameters, channels, buffer)", key=k, source=src)
    plc = data.get("plc") or {}
    ams_port = plc.get("ams_port", 851)
    cycle_ms = plc.get("cycle_ms", 1)
    for key, v in (("plc.ams_port", ams_port), ("plc.cycle_ms", cycle_ms)):
        if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
            raise ConfigError(f"expected a positive whole number, got {v!r}", key=key, source=src)
    if cycle_ms != 1:
        raise ConfigError("the raw log is sampled at 1 ms (table 2.1): the logging task must run at 1 ms",
                          key="plc.cycle_ms", source=src)  # fmt: skip
    symbols: dict[str, str] = {}

    def claim(symbol: str, key: str) -> str:
        symbol = symbol.strip()
        if symbol in symbols:
            raise ConfigError(f"symbol {symbol} is already used by {symbols[symbol]}", key=key, source=src)
        symbols[symbol] = key
        return symbol

    params = []
    for key, value in (data.get("parameters") or {}).items():
        where = f"parameters.{key}"
        if not _config_key_exists(str(key)):
            raise ConfigError("not a configuration key (see `dualmotor list parameters`)", key=where, source=src)
        e = _entry(value, where, src, {"symbol", "type", "scale", "unit", "resolution", "limit"})
        scale = _number(e.get("scale", 1.0), f"{where}.scale", src, positive=True)
        res = _number(e.get("resolution", 0.0), f"{where}.resolution", src)
        if res < 0:
            raise ConfigError(f"must be >= 0, got {res!r}", key=f"{where}.resolution", source=src)
        unit = e.get("unit", "")
        limit = _number(e["limit"], f"{where}.limit", src, positive=True) if "limit" in e else None
        params.append(Parameter(str(key), claim(e["symbol"], where), _type(e["type"], f"{where}.type", src), scale,
                                str(unit), res, limit))  # fmt: skip
    channels = []
    known_cols = [*REQUIRED_COLUMNS, *OPTIONAL_COLUMNS]
    numeric = [t for t in IEC_TYPES if t != "BOOL"]
    for col, value in (data.get("channels") or {}).items():
        where = f"channels.{col}"
        if col not in known_cols or col == "t_ms":
            raise ConfigError(f"not a raw-log column (known: {', '.join(known_cols[1:])}; t_ms is the cycle count)",
                              key=where, source=src)  # fmt: skip
        e = _entry(value, where, src, {"symbol", "type", "scale"})
        typ = _type(e["type"], f"{where}.type", src, allowed=numeric)
        if col in REQUIRED_COLUMNS and not typ.integer:
            raise ConfigError(f"{col} is an integer I/O value (table 2.1: {REQUIRED_COLUMNS[col][0]}), not {typ.name}",
                              key=f"{where}.type", source=src)  # fmt: skip
        scale = _number(e.get("scale", 1.0), f"{where}.scale", src, positive=True)
        channels.append(Channel(str(col), claim(e["symbol"], where), typ, scale))
    missing = [c for c in REQUIRED_COLUMNS if c != "t_ms" and c not in {ch.column for ch in channels}]
    if missing:
        raise ConfigError(f"missing channel{'s' if len(missing) > 1 else ''} {', '.join(missing)} (a raw log "
                          "needs them)", key="channels", source=src)  # fmt: skip
    buf = data.get("buffer")
    if not isinstance(buf, dict):
        raise ConfigError("expected a mapping {samples, length, counter, record, experiment}", key="buffer",
                          source=src)  # fmt: skip
    for k in buf:
        if k not in ("samples", "length", "counter", "record", "experiment", "cycle_counter_type"):
            raise ConfigError(f"unknown key {k!r}", key=f"buffer.{k}", source=src)
    for k in ("samples", "counter", "record", "experiment"):
        if not isinstance(buf.get(k), str) or not buf[k].strip():
            raise ConfigError(f"expected a PLC symbol name, got {buf.get(k)!r}", key=f"buffer.{k}", source=src)
    length = buf.get("length")
    if isinstance(length, bool) or not isinstance(length, int) or not 100 <= length <= 1_000_000:
        raise ConfigError(f"expected a whole number of samples 100..1000000, got {length!r}", key="buffer.length",
                          source=src)  # fmt: skip
    counter_type = _type(buf.get("cycle_counter_type", "UDINT"), "buffer.cycle_counter_type", src,
                         allowed=["UDINT", "ULINT"])  # fmt: skip
    spec = BufferSpec(
        claim(buf["samples"], "buffer.samples"),
        length,
        claim(buf["counter"], "buffer.counter"),
        claim(buf["record"], "buffer.record"),
        claim(buf["experiment"], "buffer.experiment"),
        counter_type,
    )
    return PlcMap(path.stem, path, ams_port, cycle_ms, tuple(params), tuple(channels), spec)
