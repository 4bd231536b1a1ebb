"""``plc push``: a configuration's values onto the PLC -- planned and refused offline, checked against the PLC's
symbol table, written, read back, and restored if a write fails halfway.

Three steps, each of which can refuse before anything is written:

1. :func:`plan_push`: the file is composed over the base files and validated by the one validator (a value out
   of its key's range is refused there), and every value the file sets for a key of the map must fit the
   PLC's type (its range; a torque in permille within the drives' ±1000; no more rounding than the map's
   ``resolution``);
2. :func:`check_against_plc`: each symbol must be in the PLC's symbol table (did-you-mean from it) with the
   map's type; the PLC's current values are read;
3. :func:`apply_push`: the changed values are written one by one and every value is read back; a write or a
   read-back that fails writes the values already changed back to what the PLC had (:class:`PushFailed` says
   whether that worked).
"""

from __future__ import annotations

import os
import struct
import time
from dataclasses import dataclass
from pathlib import Path

from .. import config as cfgmod
from ..config import ConfigError
from ..constants import TORQUE_LIMIT_PERMILLE
from .ads import AdsFailure, PlcConnectionError, PlcLink, PlcRefusal, did_you_mean
from .plcmap import Parameter, PlcMap

__all__ = ["PushFailed", "PushItem", "apply_push", "check_against_plc", "plan_push", "stored_value"]


@dataclass
class PushItem:
    """One value to push: the map's entry, our value, the PLC's value to write and (once read) the PLC's now."""

    param: Parameter
    value: float | bool
    new: float | int | bool
    now: float | int | bool | None = None

    @property
    def changes(self) -> bool:
        return self.now is None or stored_value(self.param, self.now) != stored_value(self.param, self.new)


class PushFailed(Exception):
    """A write or read-back failed; the message says what was restored (exit code 3)."""


def stored_value(p: Parameter, plc_value):
    """What the PLC holds after ``plc_value`` is written (a REAL keeps the nearest single-precision number)."""
    if p.type.name == "BOOL":
        return bool(plc_value)
    if p.type.integer:
        return int(plc_value)
    return struct.unpack("<" + p.type.code, struct.pack("<" + p.type.code, float(plc_value)))[0]


def _field_unit(key: str) -> str:
    from ..config import field_docs

    section, _, rest = key.partition(".")
    if section == "strategy":
        from ..strategies import REGISTRY

        name, _, rest = rest.partition(".")
        cls = REGISTRY[name].params_cls
    elif section == "controller":
        from ..control.params import ControllerParams as cls
    elif section == "rack":
        from ..rack.params import RackParams as cls
    else:
        return ""
    return next((d.unit for d in field_docs(cls) if d.key == rest), "")


def check_fit(p: Parameter, value, source: str) -> float | int | bool:
    """The PLC value of ``value``; a :class:`ConfigError` if it does not fit the PLC's type (see the module)."""

    def refuse(text: str):
        return ConfigError(f"{text}; nothing was written", key=p.key, source=source)

    t = p.type
    if t.name == "BOOL":
        if not isinstance(value, bool):
            raise refuse(f"{value!r} is not a BOOL ({p.symbol} is BOOL on the map)")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise refuse(f"{value!r} is not a number for {t.name} {p.symbol}")
    if p.limit is not None and abs(value) > p.limit:
        raise refuse(f"{value:g} is beyond the ±{p.limit:g} the PLC takes (the map's limit)")
    if p.limit is None and _field_unit(p.key) == "permille" and abs(value) > TORQUE_LIMIT_PERMILLE:
        raise refuse(f"{value:g} permille is beyond the drives' ±{TORQUE_LIMIT_PERMILLE} (table 2.1)")
    x = float(value) * p.scale
    if not t.lo <= (round(x) if t.integer else x) <= t.hi:
        raise refuse(f"{x:g} {p.unit} does not fit {t.name} ({t.lo:g}..{t.hi:g}) of {p.symbol}")
    new = p.to_plc(value)
    lost = abs(p.from_plc(stored_value(p, new)) - float(value))
    slack = 1e-9 * max(1.0, abs(float(value)))  # decimal scales (0.001) are not exact in binary
    if t.integer and lost > p.resolution + slack:
        raise refuse(f"{value!r} is stored as {new} {p.unit} in {t.name} {p.symbol}: it would change by {lost:g}, "
                     f"more than the map's resolution {p.resolution:g} (a whole number of PLC steps)")  # fmt: skip
    if not t.integer and p.resolution > 0 and lost > p.resolution:
        raise refuse(f"{value!r} changes by {lost:g} in {t.name} {p.symbol}, more than the map's resolution "
                     f"{p.resolution:g}")  # fmt: skip
    return new


def plan_push(config_file: str | os.PathLike, plc_map: PlcMap, *, exp_dir=None) -> list[PushItem]:
    """The values ``config_file`` sets for the map's keys, validated and converted (nothing is connected).

    Raises
    ------
    ConfigError
        One line naming the key and the file: the one validator's refusals (a value outside its key's range),
        a value that does not fit the PLC's type, or a file that sets none of the map's keys.
    """
    from ..run import config as runcfg
    from ..run.resolver import config_value

    path = Path(config_file)
    if not path.is_file():
        raise ConfigError("no such file", source=os.fspath(path))
    merged, prov = runcfg.compose_config(None, [path], exp_dir=exp_dir)
    sections = cfgmod.validate(merged, runcfg.SCHEMA, prov)  # the one validator: ranges and types of every key
    cfg = runcfg.RunConfig(experiment="push", **sections)
    src = os.fspath(path)
    items = []
    for p in plc_map.parameters:
        if src not in str(prov.get(p.key, "")):
            continue
        value = config_value(cfg, p.key)
        if value is None:  # an inactive strategy's section: validated above, its value as the file gives it
            _, name, param = p.key.split(".", 2)
            data, _ = cfgmod.split_tunable(merged["strategy"][name])  # the tuner's ranges are no parameter
            section = cfgmod.validate_section(data, _strategy_cls(name), prefix=f"strategy.{name}", provenance=prov)
            value = cfgmod.to_plain(getattr(section, param))
        items.append(PushItem(p, value, check_fit(p, value, src)))
    if not items:
        keys = ", ".join(p.key for p in plc_map.parameters)
        raise ConfigError(f"sets none of the keys of the PLC map {plc_map.name} ({keys})", source=src)
    return items


def _strategy_cls(name: str):
    from ..strategies import REGISTRY

    return REGISTRY[name].params_cls


def check_against_plc(link: PlcLink, items: list[PushItem], plc_map: PlcMap) -> None:
    """Every symbol in the PLC's symbol table with the map's type; the PLC's current values into ``items``.

    Raises
    ------
    PlcRefusal
        An unknown symbol (did-you-mean from the PLC's symbol table) or a type other than the map's.
    """
    table = link.symbols()
    src = os.fspath(plc_map.path)
    for it in items:
        s = it.param.symbol
        if s not in table:
            raise PlcRefusal(f"the PLC has no symbol {s}{did_you_mean(s, table)}; nothing was written",
                             key=f"parameters.{it.param.key}", source=src)  # fmt: skip
        if table[s].upper() != it.param.type.name:
            raise PlcRefusal(f"{s} is {table[s]} on the PLC, {it.param.type.name} on the map; nothing was written",
                             key=f"parameters.{it.param.key}", source=src)  # fmt: skip
    for it in items:
        it.now = link.read(it.param.symbol, it.param.type)


def apply_push(link: PlcLink, items: list[PushItem]) -> dict:
    """Write the changed values, read every value back; restore on failure.

    Returns
    -------
    dict
        ``written`` (symbols), ``verified`` (count), ``elapsed_s`` and ``requests`` (ADS requests made).

    Raises
    ------
    PushFailed
        A write failed or a value read back differs; the values already written were written back (the
        message says so, or names those that could not be).
    """
    t0 = time.perf_counter()
    written: list[PushItem] = []
    requests = 0

    def restore(reason: str) -> PushFailed:
        failed = []
        for it in reversed(written):
            try:
                link.write(it.param.symbol, it.now, it.param.type)
            except (AdsFailure, PlcConnectionError):
                failed.append(it.param.symbol)
        names = ", ".join(it.param.symbol for it in written)
        if not written:
            return PushFailed(f"{reason}; nothing had been written, the PLC is unchanged")
        if failed:
            return PushFailed(f"{reason}; could not restore {', '.join(failed)}: the PLC holds a mix of old and new "
                              "values, push again or set them by hand")  # fmt: skip
        return PushFailed(f"{reason}; restored the {len(written)} value{'s' if len(written) > 1 else ''} already "
                          f"written ({names}) to what the PLC had")  # fmt: skip

    for it in items:
        if not it.changes:
            continue
        try:
            link.write(it.param.symbol, it.new, it.param.type)
            requests += 1
        except (AdsFailure, PlcConnectionError) as exc:
            raise restore(str(exc)) from None
        written.append(it)
    for it in items:
        try:
            back = link.read(it.param.symbol, it.param.type)
            requests += 1
        except (AdsFailure, PlcConnectionError) as exc:
            raise restore(f"reading back: {exc}") from None
        if stored_value(it.param, back) != stored_value(it.param, it.new):
            raise restore(f"{it.param.symbol} reads back {back}, not the {it.new} written")
    return {"written": [it.param.symbol for it in written], "verified": len(items),
            "elapsed_s": time.perf_counter() - t0, "requests": requests}  # fmt: skip
