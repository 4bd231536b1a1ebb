"""The twin as a virtual PLC: an ADS server (pyads' ``AdsTestServer``) that exposes a PLC map's symbols.

What a lab's host scripts -- and ``dualmotor plc push`` and ``plc record`` -- do against the rack's PLC they can
do against the twin:

- the map's parameter symbols start at the values of the twin's configuration (converted to the PLC's units);
  a value written to one becomes a ``--set`` of the twin's configuration;
- a rising edge on the buffer's ``record`` symbol runs the experiment named by its ``experiment`` symbol on the
  twin (a run experiment, or one of the identification experiments: ``backlash``, ``friction``, ...) and fills
  the sample ring from its raw log, ``speed`` times as fast as the 1 ms cycle (docs/plc.md).

It is **not a real-time PLC**: the run is simulated first and then played into the ring by a Python thread;
its timing is the host's, good enough to test a link but not a controller.

pyads' test handler is extended (:class:`TwinHandler`) where a real PLC behaves otherwise: the symbol upload
carries the names and types (pyads' returns empty entries, so ``get_all_symbols`` -- the did-you-mean of
``plc push`` -- had nothing), an unknown name is answered with ADS error 0x710 instead of killing the
connection's thread, a read may start inside a symbol (the ring is read in blocks), a write-protected symbol is
refused with 0x704, and a request for another AMS net ID is not answered (the host times out, as behind a
router with no such route).
"""

from __future__ import annotations

import logging
import struct
import threading
import time
from collections.abc import Sequence

import numpy as np

from .ads import ADS_TCP_PORT, parse_net_id
from .plcmap import IEC_TYPES, PlcMap

__all__ = ["Twin", "TwinHandler"]

log = logging.getLogger(__name__)

#: The index group of the PLC's memory (TwinCAT's %M area): every symbol of the twin lives in it, back to back.
INDEX_GROUP_PLC_MEMORY = 0x4020

#: ADS return codes the twin answers with.
ADSERR_INVALIDACCESS = 0x704
ADSERR_SYMBOLNOTFOUND = 0x710

#: The experiment symbol is a STRING(80).
EXPERIMENT_STRING_LEN = 80

_ADS_TYPE = {"BOOL": 33, "SINT": 16, "USINT": 17, "INT": 2, "UINT": 18, "DINT": 3, "UDINT": 19, "LINT": 20,
             "ULINT": 21, "REAL": 4, "LREAL": 5}  # fmt: skip
_ADST_STRING, _ADST_BIGTYPE = 30, 65


def _net_id_bytes(net_id: str) -> bytes:
    return bytes(int(p) for p in net_id.split("."))


def _make_handler_class():
    from pyads import constants
    from pyads.testserver import AdvancedHandler
    from pyads.testserver.handler import AmsResponseData

    class TwinHandler(AdvancedHandler):
        """pyads' ``AdvancedHandler`` made to answer as a PLC does (see the module docstring)."""

        def __init__(self, net_id: str, on_write=None):
            super().__init__()
            self.net_id = _net_id_bytes(net_id)
            self.lock = threading.RLock()
            self.write_protected: set[str] = set()
            self.on_write = on_write
            self.server = None
            self._next_offset = 0

        def add(self, name: str, value: bytes, ads_type: int, symbol_type: str):
            from pyads.testserver import PLCVariable

            var = PLCVariable(name, bytes(value), ads_type, symbol_type, index_group=INDEX_GROUP_PLC_MEMORY,
                              index_offset=self._next_offset)  # fmt: skip
            var.value = bytearray(value)
            self._next_offset += max(len(value), 1)
            self.add_variable(var)
            return var

        def _reply(self, request, content: bytes, result: int = 0):
            state = struct.unpack("<H", request.ams_header.state_flags)[0] | 0x0001
            return AmsResponseData(struct.pack("<H", state), request.ams_header.error_code,
                                   struct.pack("<I", result) + content)  # fmt: skip

        def _containing(self, group: int, offset: int, n: int):
            for (g, o), var in self._data.items():
                if g == group and o <= offset and offset + n <= o + var.size:
                    return var, offset - o
            raise KeyError(offset)

        def handle_request(self, request):
            if request.ams_header.target_net_id != self.net_id:
                return None  # no route to that AMS net ID here: no answer
            if self.server is not None:
                self.server.request_history.clear()  # pyads keeps every request: a recording would grow without end
            cmd = struct.unpack("<H", request.ams_header.command_id)[0]
            data = request.ams_header.data
            with self.lock:
                try:
                    if cmd == constants.ADSCOMMAND_READ:
                        group, offset, n = struct.unpack("<III", data[:12])
                        if group == constants.ADSIGRP_SYM_UPLOADINFO2:
                            infos = [v.get_packed_info() for v in self._data.values()]
                            body = struct.pack("<II", len(infos), sum(map(len, infos))) + bytes(16)
                            return self._reply(request, struct.pack("<I", len(body)) + body)
                        if group == constants.ADSIGRP_SYM_UPLOAD:
                            body = b"".join(v.get_packed_info() for v in self._data.values())
                            return self._reply(request, struct.pack("<I", len(body)) + body)
                        if group == INDEX_GROUP_PLC_MEMORY:
                            var, at = self._containing(group, offset, n)
                            body = bytes(var.value[at : at + n])
                            return self._reply(request, struct.pack("<I", len(body)) + body)
                    if cmd == constants.ADSCOMMAND_WRITE:
                        group, offset, n = struct.unpack("<III", data[:12])
                        if group == constants.ADSIGRP_SYM_VALBYHND:
                            var = self.get_variable_by_handle(offset)
                            if var.name in self.write_protected:
                                return self._reply(request, b"", ADSERR_INVALIDACCESS)
                            old = bytes(var.value)
                            var.value = bytearray(data[12 : 12 + n])
                            if self.on_write is not None and bytes(var.value) != old:
                                self.on_write(var.name, old)
                            return self._reply(request, b"")
                    return super().handle_request(request)
                except KeyError:
                    return self._reply(request, b"", ADSERR_SYMBOLNOTFOUND)

    return TwinHandler


def TwinHandler(net_id: str, on_write=None):  # noqa: N802 - a class made on first use (pyads is optional)
    """A :class:`TwinHandler` answering as AMS net ID ``net_id`` (pyads imported on first use)."""
    global _HANDLER_CLASS
    if _HANDLER_CLASS is None:
        _HANDLER_CLASS = _make_handler_class()
    return _HANDLER_CLASS(net_id, on_write)


_HANDLER_CLASS = None


class Twin:
    """The twin behind an ADS server: the map's symbols, its configuration, the sample ring.

    Parameters
    ----------
    plc_map : PlcMap
        The symbols to expose.
    ip, ams_net_id : str
        Where the server listens (TCP port :data:`ADS_TCP_PORT`) and the AMS net ID it answers to (default: the
        IP and ``.1.1``).
    config_files, sets, rack, exp_dir
        The twin's configuration (as ``dualmotor run`` composes it); pushed parameters are ``sets`` after these.
    speed : float
        The ring fills this many times faster than the 1 ms cycle (1: as a PLC does).
    quick : bool
        The identification experiments' short versions (``identify ... --quick``).
    drop_cycles : sequence of int
        Samples (by cycle) the twin does not write, as a PLC task that overran its cycle: lost cycles.
    """

    def __init__(self, plc_map: PlcMap, *, ip: str = "127.0.0.1", ams_net_id: str | None = None,
                 config_files: Sequence = (), sets: Sequence[str] = (), rack: str | None = None, exp_dir=None,
                 speed: float = 1.0, quick: bool = False, drop_cycles: Sequence[int] = ()):  # fmt: skip
        from ..run import config as runcfg
        from ..run.resolver import config_value

        self.map = plc_map
        self.ip = ip
        self.ams_net_id = parse_net_id(ams_net_id or f"{ip}.1.1")
        self.config_files = list(config_files)
        self.base_sets = list(sets)
        self.rack = rack
        self.exp_dir = exp_dir
        self.speed = float(speed)
        self.quick = quick
        self.drop_cycles = set(int(c) for c in drop_cycles)
        self.pushed: dict[str, object] = {}
        self._runs: dict[tuple, object] = {}  # (experiment, sets) -> raw log: a run is deterministic
        self.last_run: dict | None = None
        self.error: str | None = None
        self._feeder: threading.Thread | None = None
        self._stop = threading.Event()
        self.handler = TwinHandler(self.ams_net_id, self._on_write)
        cfg = runcfg.resolve("step", self.config_files, self.base_sets, exp_dir=exp_dir, rack=rack)
        self._by_symbol = {}
        for p in plc_map.parameters:
            value = config_value(cfg, p.key)
            if value is None and p.key.startswith("strategy."):  # an inactive strategy's parameter: its default
                value = _strategy_default(p.key)
            v = p.to_plc(value if value is not None else 0)
            self.handler.add(p.symbol, struct.pack("<" + p.type.code, v), _ADS_TYPE[p.type.name], p.type.name)
            self._by_symbol[p.symbol] = p
        for c in plc_map.channels:
            self.handler.add(c.symbol, bytes(c.type.size), _ADS_TYPE[c.type.name], c.type.name)
        b = plc_map.buffer
        self.row_dtype = np.dtype([("cycle", "<" + b.cycle_counter_type.code)]
                                  + [(c.column, "<" + c.type.code) for c in plc_map.channels])  # fmt: skip
        assert self.row_dtype.itemsize == plc_map.sample_size()
        self._ring = self.handler.add(b.samples, bytes(b.length * self.row_dtype.itemsize), _ADST_BIGTYPE,
                                      f"ARRAY [0..{b.length - 1}] OF ST_LogSample")  # fmt: skip
        self._counter = self.handler.add(b.counter, bytes(4), _ADS_TYPE["UDINT"], "UDINT")
        self._record = self.handler.add(b.record, bytes(1), _ADS_TYPE["BOOL"], "BOOL")
        self._experiment = self.handler.add(b.experiment, b"step".ljust(EXPERIMENT_STRING_LEN + 1, b"\0"),
                                            _ADST_STRING, f"STRING({EXPERIMENT_STRING_LEN})")  # fmt: skip
        self.server = None

    # -- the server -------------------------------------------------------------------------------------------
    def start(self) -> Twin:
        from pyads.testserver import AdsTestServer

        self.server = AdsTestServer(handler=self.handler, ip_address=self.ip, port=ADS_TCP_PORT, logging=False)
        self.handler.server = self.server
        self.server.server.listen(5)  # listening before start() returns: a host connecting at once finds it
        self.server.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._feeder is not None:
            self._feeder.join(timeout=5)
        if self.server is not None:
            self.server.close()
            self.server.join(timeout=2)

    def __enter__(self) -> Twin:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- what the host writes ---------------------------------------------------------------------------------
    def sets(self) -> list[str]:
        """The twin's ``--set`` overrides: the base ones, then every pushed parameter in our units."""
        return self.base_sets + [f"{k}={v!r}" if isinstance(v, float) else f"{k}={v}" for k, v in self.pushed.items()]

    def _on_write(self, name: str, old: bytes) -> None:
        p = self._by_symbol.get(name)
        var = self.handler.get_variable_by_name(name)
        if p is not None:
            (plc_value,) = struct.unpack("<" + p.type.code, bytes(var.value)[: p.type.size])
            self.pushed[p.key] = p.from_plc(plc_value)
            log.info("pushed %s = %s (%s)", name, plc_value, p.key)
        elif name == self.map.buffer.record and bytes(var.value)[:1] != b"\0" and old[:1] == b"\0":
            self._start_recording()
        elif name == self.map.buffer.record:
            self._stop.set()

    def experiment(self) -> str:
        return bytes(self._experiment.value).split(b"\0", 1)[0].decode("ascii", "replace").strip()

    # -- the sample ring --------------------------------------------------------------------------------------
    def _start_recording(self) -> None:
        self._stop.set()  # a run still playing stops at its next block (not joined: this holds the handler's lock)
        self._stop = threading.Event()
        self._counter.value = bytearray(4)
        self._feeder = threading.Thread(target=self._feed, args=(self.experiment(), self._stop), daemon=True)
        self._feeder.start()

    def simulate(self, experiment: str):
        """The raw log of ``experiment`` on the twin with the pushed parameters (simulated once, then kept)."""
        sets = self.sets()
        key = (experiment, tuple(sets))
        if key not in self._runs:
            self._runs[key] = self._simulate(experiment, sets)
        return self._runs[key]

    def _simulate(self, experiment: str, sets: list[str]):
        from ..identify.names import EXPERIMENTS
        from ..run import config as runcfg

        if experiment in EXPERIMENTS:
            from ..identify.pipeline import simulate_log

            rack = runcfg.resolve_section("rack", None, self.config_files, sets, rack=self.rack, exp_dir=self.exp_dir)
            ctrl = runcfg.resolve_section("controller", None, self.config_files, sets, rack=self.rack,
                                          exp_dir=self.exp_dir)  # fmt: skip
            return simulate_log(experiment, rack, ctrl, quick=self.quick)
        from ..logs import raw_log_from_timeseries
        from ..run import run_config

        cfg = runcfg.resolve(experiment, self.config_files, sets, exp_dir=self.exp_dir, rack=self.rack)
        res = run_config(cfg, out_root=None, figure=False)
        return raw_log_from_timeseries(res.timeseries, cfg.rack)

    def rows(self, raw) -> np.ndarray:
        """A raw log as ring entries (the cycle count, then each channel in the PLC's unit and type)."""
        rows = np.zeros(len(raw), dtype=self.row_dtype)
        rows["cycle"] = raw["t_ms"].to_numpy() - int(raw["t_ms"].iloc[0])
        for c in self.map.channels:
            v = raw[c.column].to_numpy(dtype=float) / c.scale
            rows[c.column] = np.rint(v) if c.type.integer else v
        return rows

    def _feed(self, experiment: str, stop: threading.Event) -> None:
        t_sim = time.perf_counter()
        try:
            raw = self.simulate(experiment)
        except Exception as exc:  # noqa: BLE001 - the server keeps serving; the host sees no samples
            self.error = f"the twin could not run {experiment!r}: {exc}"
            log.error(self.error)
            return
        rows = self.rows(raw)
        if self.drop_cycles:
            rows = rows[~np.isin(rows["cycle"], sorted(self.drop_cycles))]
        self.last_run = {"experiment": experiment, "samples": len(raw), "written": len(rows),
                         "simulated_s": time.perf_counter() - t_sim, "sets": self.sets(), "raw": raw}  # fmt: skip
        data = rows.tobytes()
        size, length = self.row_dtype.itemsize, self.map.buffer.length
        ring = self._ring.value
        t0 = time.monotonic()
        k = 0
        while k < len(rows) and not stop.is_set():
            due = min(len(rows), int((time.monotonic() - t0) * 1000.0 * self.speed) + 1)
            with self.handler.lock:
                if stop.is_set():  # a new recording reset the counter while this one slept: write nothing more
                    break
                for j in range(k, due):  # the PLC writes one entry per cycle
                    i = j % length
                    ring[i * size : (i + 1) * size] = data[j * size : (j + 1) * size]
                self._counter.value = bytearray(struct.pack("<I", due % 2**32))
                for c in self.map.channels:
                    var = self.handler.get_variable_by_name(c.symbol)
                    var.value = bytearray(struct.pack("<" + c.type.code, rows[due - 1][c.column]))
            k = due
            time.sleep(0.002)


def _strategy_default(key: str):
    from ..config import to_plain
    from ..strategies import REGISTRY

    _, name, param = key.split(".", 2)
    return to_plain(getattr(REGISTRY[name].params_cls(), param))


assert set(_ADS_TYPE) == set(IEC_TYPES)
