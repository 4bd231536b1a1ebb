"""The ADS client side: a connection with a timeout, typed reads and writes by name, the PLC's symbol table.

pyads (the ADS client of the Beckhoff world; on Linux its bundled AdsLib) is imported here only, and only when
a connection is opened: the rest of the package runs without the ``plc`` extra.  AdsLib always reaches a
target's router on TCP port 48898 (:data:`ADS_TCP_PORT`); the AMS net ID picks the device behind it and the
AMS port the runtime (851: the first TwinCAT 3 PLC).
"""

from __future__ import annotations

import contextlib
import difflib
import struct
from collections.abc import Iterator
from dataclasses import dataclass

from ..config import ConfigError
from .plcmap import IecType

__all__ = [
    "ADS_TCP_PORT",
    "PlcConnectionError",
    "PlcLink",
    "PlcRefusal",
    "connect",
    "did_you_mean",
]

#: The TCP port of an ADS router (AdsLib connects to it; it cannot be changed).
ADS_TCP_PORT = 48898

#: ADS error codes named in messages (Beckhoff's ADS return codes).
ADS_ERRORS = {
    0x704: "invalid access (the symbol is write-protected)",
    0x705: "invalid size",
    0x710: "symbol not found",
    0x745: "timeout elapsed",
}


class PlcConnectionError(Exception):
    """The PLC cannot be reached or stopped answering: one line naming the address (exit code 3)."""


class PlcRefusal(ConfigError):
    """What the PLC's symbol table refuses (an unknown symbol, another type): one line, exit code 2."""


def did_you_mean(name: str, known) -> str:
    close = difflib.get_close_matches(name, list(known), n=3, cutoff=0.6)
    return f" (did you mean {' or '.join(close)}?)" if close else ""


def _pyads():
    try:
        import pyads
    except ImportError:  # pragma: no cover - the dev extra installs it
        raise ConfigError("the PLC link needs pyads: pip install 'dualmotor[plc]'") from None
    _quiet_adslib(pyads)
    return pyads


def _quiet_adslib(pyads) -> None:
    """Silence AdsLib's own console lines ("Info: connection closed by remote", ...): every failure it reports
    reaches us as an ADSError and becomes the command's one line.  ``Logger::logLevel`` is AdsLib's (Linux) only
    knob; where it is missing (Windows' TcAdsDll) nothing is printed anyway."""
    import ctypes

    try:
        ctypes.c_size_t.in_dll(pyads.pyads_ex._adsDLL, "_ZN6Logger8logLevelE").value = 4  # above LOG_ERROR (3)
    except (AttributeError, ValueError, OSError):
        pass


def plc_type(t: IecType):
    """The pyads (ctypes) type of an IEC type."""
    pyads = _pyads()
    return {
        "BOOL": pyads.PLCTYPE_BOOL,
        "SINT": pyads.PLCTYPE_SINT,
        "USINT": pyads.PLCTYPE_USINT,
        "INT": pyads.PLCTYPE_INT,
        "UINT": pyads.PLCTYPE_UINT,
        "DINT": pyads.PLCTYPE_DINT,
        "UDINT": pyads.PLCTYPE_UDINT,
        "LINT": pyads.PLCTYPE_LINT,
        "ULINT": pyads.PLCTYPE_ULINT,
        "REAL": pyads.PLCTYPE_REAL,
        "LREAL": pyads.PLCTYPE_LREAL,
    }[t.name]


@dataclass
class PlcLink:
    """An open connection to one PLC runtime (:func:`connect`)."""

    conn: object
    address: str

    def _call(self, what: str, fn, *args, **kw):
        pyads = _pyads()
        try:
            return fn(*args, **kw)
        except pyads.ADSError as exc:
            code = getattr(exc, "err_code", None)
            if code is not None and 0x700 <= code < 0x740:  # the device answered: a refusal, not a lost link
                raise AdsFailure(code, f"{what}: ADS error {code} ({ADS_ERRORS.get(code, 'see the ADS return codes')})"
                                 ) from None  # fmt: skip
            raise PlcConnectionError(f"{self.address}: {what}: no answer ({exc})") from None

    def read(self, symbol: str, t: IecType):
        return self._call(f"reading {symbol}", self.conn.read_by_name, symbol, plc_type(t))

    def write(self, symbol: str, value, t: IecType) -> None:
        self._call(f"writing {symbol}", self.conn.write_by_name, symbol, value, plc_type(t))

    def write_string(self, symbol: str, text: str) -> None:
        self._call(f"writing {symbol}", self.conn.write_by_name, symbol, text, _pyads().PLCTYPE_STRING)

    def symbols(self) -> dict[str, str]:
        """The PLC's symbol table (its upload): name -> IEC type name."""
        syms = self._call("uploading the symbol table", self.conn.get_all_symbols)
        return {s.name: str(s.symbol_type) for s in syms}

    def locate(self, symbol: str) -> tuple[int, int, str]:
        """``(index group, index offset, type)`` of a symbol (its symbol info)."""
        s = self._call(f"locating {symbol}", self.conn.get_symbol, symbol)
        return int(s.index_group), int(s.index_offset), str(s.symbol_type)

    def read_bytes(self, index_group: int, index_offset: int, n: int, what: str) -> bytes:
        pyads = _pyads()
        data = self._call(what, self.conn.read, index_group, index_offset, pyads.PLCTYPE_BYTE * n, return_ctypes=True)
        return bytes(data)


class AdsFailure(Exception):
    """The PLC answered an ADS request with an error code (the message says which)."""

    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code = code


def parse_net_id(ams_net_id: str) -> str:
    parts = ams_net_id.split(".")
    if len(parts) != 6 or not all(p.isdigit() and 0 <= int(p) <= 255 for p in parts):
        raise ConfigError(f"an AMS net ID is six numbers 0..255 joined by dots (e.g. 5.12.34.56.1.1), got "
                          f"{ams_net_id!r}", source="--ams-net-id")  # fmt: skip
    return ams_net_id


@contextlib.contextmanager
def connect(
    ams_net_id: str, ip: str | None = None, *, ams_port: int = 851, timeout_s: float = 2.0
) -> Iterator[PlcLink]:
    """Open a connection and check that the PLC answers (its ADS state) within ``timeout_s``.

    Raises
    ------
    PlcConnectionError
        No route, no answer within the timeout, or the connection dropped; the message names the address.
    """
    pyads = _pyads()
    parse_net_id(ams_net_id)
    host = ip or ".".join(ams_net_id.split(".")[:4])
    address = f"AMS net ID {ams_net_id} port {ams_port} at {host}:{ADS_TCP_PORT}"
    conn = pyads.Connection(ams_net_id, ams_port, host)
    try:
        conn.open()
        conn.set_timeout(max(int(timeout_s * 1000), 1))
        conn.read_state()
    except pyads.ADSError as exc:
        with contextlib.suppress(Exception):
            conn.close()
        if getattr(exc, "err_code", None) == 0x745:
            raise PlcConnectionError(f"{address}: no answer within {timeout_s:g} s (a wrong AMS net ID, or no route "
                                     "to this host on the PLC?)") from None  # fmt: skip
        raise PlcConnectionError(f"{address}: cannot connect ({' '.join(str(exc).split())})") from None
    except OSError as exc:
        raise PlcConnectionError(f"{address}: {exc}") from None
    link = PlcLink(conn, address)
    try:
        yield link
    finally:
        with contextlib.suppress(Exception):
            conn.close()


def pack(t: IecType, value) -> bytes:
    return struct.pack("<" + t.code, value)
