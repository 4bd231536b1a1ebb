"""``plc record``: the PLC's sample ring read in blocks into a raw log (thesis table 2.1 units).

Why blocks and not ADS notifications: a notification per cycle is one TCP frame per millisecond, and TwinCAT
drops notifications when its router's queue fills (nothing tells the host which); the ring is written by the
PLC every cycle whatever the host does, each entry carries the cycle count, and the host reads what accumulated
since its last read in one request per block.  A host that falls more than the ring's length behind, or a PLC
task that overran its cycle, shows as a jump of the cycle count: lost cycles, named and repaired or refused as
``--repair`` does for any log (:func:`dualmotor_cli.logs.check_raw_log`).  docs/plc.md gives the layout.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..util import interrupt
from ..util.fileio import atomic_write_text
from .ads import PlcConnectionError, PlcLink
from .plcmap import IEC_TYPES, PlcMap

__all__ = ["Recording", "record", "to_raw_log", "write_recording"]

#: Most ring entries one ADS read asks for (64 bytes each on the thesis-rack map: 32 kB a request).
BLOCK_ENTRIES = 500


@dataclass
class Recording:
    """What :func:`record` read: the ring entries and how the recording ended."""

    rows: np.ndarray
    status: str  # complete | interrupted (Ctrl-C) | cut (the connection was lost) | stalled (the PLC stopped)
    requested: int
    elapsed_s: float  # from the first entry read to the last
    reads: int
    overrun_entries: int = 0  # entries the PLC overwrote before the host read them
    error: str | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def samples_per_s(self) -> float:
        return len(self.rows) / self.elapsed_s if self.elapsed_s > 0 else float("nan")


def _dtype(plc_map: PlcMap) -> np.dtype:
    return np.dtype([("cycle", "<" + plc_map.buffer.cycle_counter_type.code)]
                    + [(c.column, "<" + c.type.code) for c in plc_map.channels])  # fmt: skip


def record(
    link: PlcLink,
    plc_map: PlcMap,
    duration_s: float,
    *,
    experiment: str | None = None,
    on_progress: Callable[[int, int], None] | None = None,
    poll_s: float = 0.005,
    start_timeout_s: float = 120.0,
    stall_timeout_s: float = 2.0,
) -> Recording:
    """Start a recording on the PLC and read its ring until ``duration_s`` of cycles were written.

    Ctrl-C (``KeyboardInterrupt``) ends it with what was read (status ``interrupted``); a lost connection
    with status ``cut`` (the error kept); a PLC that writes no entry for ``stall_timeout_s`` (or none in
    ``start_timeout_s`` after the start: the twin simulates first) with status ``stalled``.
    """
    b = plc_map.buffer
    udint, boolean = IEC_TYPES["UDINT"], IEC_TYPES["BOOL"]
    dt = _dtype(plc_map)
    size, length = dt.itemsize, b.length
    group, offset, _ = link.locate(b.samples)
    if experiment is not None:
        link.write_string(b.experiment, experiment)
    link.write(b.record, False, boolean)
    link.write(b.record, True, boolean)
    time.sleep(5e-3 * plc_map.cycle_ms)  # the PLC resets its counter in the cycle it sees the edge: let it pass
    target = max(int(round(duration_s * 1000 / plc_map.cycle_ms)), 1)
    chunks: list[bytes] = []
    done = 0  # entries handled (read or lost), in the PLC's count
    count32 = plc_total = 0
    reads = overrun = 0
    status, error = "complete", None
    t_first = None
    first_cycle = span = 0
    last_new = time.monotonic()
    try:
        while span < target:
            interrupt.check()
            c = int(link.read(b.counter, udint))
            reads += 1
            plc_total += (c - count32) % 2**32  # entries the PLC has written since the start (the counter wraps)
            count32 = c
            total = plc_total
            if total == done:
                quiet = time.monotonic() - last_new
                if quiet > (start_timeout_s if done == 0 else stall_timeout_s):
                    status = "stalled"
                    break
                time.sleep(poll_s)
                continue
            last_new = time.monotonic()
            if total - done > length:  # the PLC went round the ring before the host read: those entries are lost
                overrun += total - done - length
                done = total - length
            start, batch = done, []
            while done < total:
                i = done % length
                n = min(total - done, length - i, BLOCK_ENTRIES)
                batch.append(link.read_bytes(group, offset + i * size, n * size, f"reading {b.samples}"))
                reads += 1
                done += n
            c2 = int(link.read(b.counter, udint))  # entries overwritten while they were read are lost too
            reads += 1
            bad = min(max(plc_total + (c2 - count32) % 2**32 - length - start, 0), total - start)
            overrun += bad
            blob = b"".join(batch)[bad * size :]
            if blob:
                cycles = np.frombuffer(blob, dtype=dt)["cycle"]
                if t_first is None:
                    t_first, first_cycle = time.perf_counter(), int(cycles[0])
                span = (int(cycles[-1]) - first_cycle) % (2 ** (8 * dt["cycle"].itemsize)) + 1  # cycles covered
                chunks.append(blob)
            if on_progress is not None:
                on_progress(min(span, target), target)
    except PlcConnectionError as exc:
        status, error = "cut", str(exc)
    except KeyboardInterrupt:
        status = "interrupted"
    if status != "cut":
        try:
            link.write(b.record, False, boolean)
        except Exception:  # noqa: BLE001 - stopping the PLC's recording is a courtesy; the log is what matters
            pass
    rows = np.frombuffer(b"".join(chunks), dtype=dt)
    if len(rows):  # the PLC wrote on while the last block was read: keep the duration asked for
        modulus = 2 ** (8 * dt["cycle"].itemsize)
        rows = rows[(rows["cycle"].astype(np.int64) - first_cycle) % modulus < target]
    elapsed = time.perf_counter() - t_first if t_first is not None else 0.0
    return Recording(rows, status, target, elapsed, reads, overrun, error)


def to_raw_log(rows: np.ndarray, plc_map: PlcMap) -> pd.DataFrame:
    """Ring entries as a raw log: ``t_ms`` from the cycle count (unwrapped, from 0), channels in table 2.1 units."""
    cyc = rows["cycle"].astype(np.int64)
    modulus = 2 ** (8 * plc_map.buffer.cycle_counter_type.size)
    steps = np.diff(cyc) % modulus if len(cyc) else cyc
    t = np.concatenate([[0], np.cumsum(steps)]) * plc_map.cycle_ms if len(cyc) else cyc
    out = {"t_ms": t.astype(np.int64)}
    for c in plc_map.channels:
        v = rows[c.column].astype(float) * c.scale
        out[c.column] = np.rint(v).astype(np.int64) if c.type.integer else v
    return pd.DataFrame(out)


def write_recording(rec: Recording, plc_map: PlcMap, out: str | os.PathLike, *, repair: bool, meta: dict) -> dict:
    """Write the raw log (repaired if ``repair``) and its record (:func:`meta_path`); return that record.

    The log is written whatever its state: a cut or interrupted recording keeps what was read, and a log with
    lost cycles is kept as recorded when they are refused (``error`` then holds the refusal).
    """
    from ..logs import RawLogError, check_raw_log, write_raw_log

    out = Path(out)
    raw = to_raw_log(rec.rows, plc_map)
    info = {"status": rec.status, "samples": len(raw), "requested_samples": rec.requested,
            "elapsed_s": rec.elapsed_s, "samples_per_s": rec.samples_per_s, "ads_reads": rec.reads,
            "overrun_entries": rec.overrun_entries, "error": rec.error, "repairs": [], "refused": None,
            "map": os.fspath(plc_map.path), **meta}  # fmt: skip
    if len(raw):
        steps = np.diff(raw["t_ms"].to_numpy())
        info["lost_cycles"] = int(np.sum(np.maximum(steps - 1, 0)))
        try:
            frame, found = check_raw_log(raw, out, min_samples=1, repair=repair)
            info["repairs"] = [r.text() for r in found.repairs]
            raw = frame
            info["samples"] = len(raw)
        except RawLogError as exc:
            info["refused"] = str(exc)
        write_raw_log(raw, out)
    else:
        info["lost_cycles"] = 0
    atomic_write_text(meta_path(out), json.dumps(info, indent=2, default=str) + "\n")
    return info


def meta_path(out: str | os.PathLike) -> Path:
    """The recording's record beside its log: ``.LOG.csv.plc.json`` (its status: complete, cut, ...), hidden so
    that ``identify all --from-logs DIR`` does not list it among the files it cannot match."""
    out = Path(out)
    return out.with_name(f".{out.name}.plc.json")
