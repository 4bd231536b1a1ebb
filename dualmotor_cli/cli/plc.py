"""``dualmotor plc push|record|serve``: the live link to the rack's TwinCAT PLC over ADS (:mod:`dualmotor_cli.plc`).

Exit codes: 0 done; 2 refused (bad input: the config, the map, a value that does not fit, an unknown symbol or
type -- nothing was written); 3 the PLC cannot be reached, stopped answering, or a write failed (what was
restored is said); 130 Ctrl-C (``record`` keeps what it read).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ._common import (
    EXIT_DIVERGED,
    ConfigOpt,
    ExpDirOpt,
    RackOpt,
    SetOpt,
    console,
    continue_command,
    err_console,
    fail,
    interrupted,
    one_line_errors,
)

HELP = "Push parameters to the rack's TwinCAT PLC, record a run from it, or serve the twin as a virtual PLC (ADS)."
app = typer.Typer(no_args_is_help=True, help=HELP)

#: The exit code of a lost link (the code of a diverged run: the command could not finish its work).
EXIT_LINK = EXIT_DIVERGED

MapOpt = Annotated[str, typer.Option("--map", help="PLC map: experiments/plc/NAME.yaml (or a YAML file)")]
NetIdOpt = Annotated[str, typer.Option("--ams-net-id", help="the PLC's AMS net ID, e.g. 5.12.34.56.1.1")]
IpOpt = Annotated[
    str | None, typer.Option("--ip", help="the PLC's IP address (default: the net ID's first four numbers)")
]
TimeoutOpt = Annotated[float, typer.Option("--timeout", min=0.1, max=60, help="ADS timeout per request [s]")]


def _link_errors():
    """PlcConnectionError -> one line, exit 3 (the module is imported by then)."""
    import contextlib

    from ..plc.ads import PlcConnectionError

    @contextlib.contextmanager
    def cm():
        try:
            yield
        except PlcConnectionError as exc:
            raise fail(str(exc), EXIT_LINK) from None

    return cm()


def _fmt(value) -> str:
    if isinstance(value, bool):
        return "TRUE" if value else "FALSE"
    if isinstance(value, float):
        return f"{value:.9g}"
    return str(value)


@app.command()
def push(
    config: Annotated[
        Path, typer.Argument(metavar="CONFIG", help="a config file: best.yaml, a --write-controller file")
    ],
    map_name: MapOpt,
    ams_net_id: NetIdOpt,
    ip: IpOpt = None,
    dry_run: Annotated[bool, typer.Option("--dry-run", help="show the table, write nothing")] = False,
    yes: Annotated[bool, typer.Option("--yes", help="write without asking (scripts)")] = False,
    timeout_s: TimeoutOpt = 2.0,
    exp_dir: ExpDirOpt = None,
) -> None:
    """Write the values CONFIG sets for the map's keys to the PLC, after a table and a confirmation; read back.

    Refused, with nothing written (exit 2): a value outside its key's range, one that does not fit the PLC's
    type or its resolution, a symbol the PLC does not have, a type other than the map's.  A write that fails
    halfway writes back what it had changed (exit 3).
    """
    import time

    from rich.console import Console
    from rich.table import Table

    from ..plc import load_map
    from ..plc.ads import connect
    from ..plc.push import PushFailed, apply_push, check_against_plc, plan_push

    with one_line_errors():
        plc_map = load_map(map_name, exp_dir)
        items = plan_push(config, plc_map, exp_dir=exp_dir)
    t0 = time.perf_counter()
    with (
        _link_errors(),
        one_line_errors(),
        connect(ams_net_id, ip, ams_port=plc_map.ams_port, timeout_s=timeout_s) as link,
    ):
        check_against_plc(link, items, plc_map)
        table = Table(title=f"{config} -> {link.address}", title_justify="left")
        for col in ("key", "symbol", "type", "PLC now", "new", "unit"):
            # a terminal too narrow for the table folds a long key or symbol instead of cutting it
            table.add_column(col, justify="right" if col in ("PLC now", "new") else "left", overflow="fold")
        for it in items:
            mark = "" if it.changes else " (=)"
            table.add_row(it.param.key, it.param.symbol, it.param.type.name, _fmt(it.now), _fmt(it.new) + mark,
                          it.param.unit)  # fmt: skip
        # a log (a pipe, CI) has no edge to fit: whole keys and symbols, not rich's 80 columns
        (console if console.is_terminal else Console(file=console.file, width=160)).print(table)
        changed = sum(it.changes for it in items)
        if dry_run:
            console.print(f"dry run: {changed} of {len(items)} values would change; nothing was written")
            return
        if changed == 0:
            console.print("the PLC already holds every value; nothing to write")
            return
        if not yes and not typer.confirm(f"write {changed} value{'s' if changed > 1 else ''} to the PLC?"):
            err_console.print("nothing was written", markup=False)
            raise typer.Exit(1)
        try:
            res = apply_push(link, items)
        except PushFailed as exc:
            raise fail(str(exc), EXIT_LINK) from None
    console.print(f"wrote {len(res['written'])} value{'s' if len(res['written']) != 1 else ''}, read back and verified "
                  f"{res['verified']} in {1e3 * res['elapsed_s']:.1f} ms ({res['requests']} ADS requests; "
                  f"{1e3 * (time.perf_counter() - t0):.0f} ms with the symbol table)", highlight=False)  # fmt: skip


@app.command()
def record(
    map_name: MapOpt,
    ams_net_id: NetIdOpt,
    duration_s: Annotated[float, typer.Option("--duration", min=0.001, max=3600, help="how long to record [s]")],
    out: Annotated[Path, typer.Option("--out", help="the raw log to write (CSV, table 2.1 units)")],
    ip: IpOpt = None,
    experiment: Annotated[
        str | None, typer.Option("--experiment", help="write this name to the map's experiment symbol first")
    ] = None,
    repair: Annotated[
        bool, typer.Option("--repair", help="interpolate isolated lost cycles (as every --from-log)")
    ] = False,
    timeout_s: TimeoutOpt = 2.0,
    start_timeout_s: Annotated[
        float, typer.Option("--start-timeout", min=0.1, help="wait this long for the first sample [s]")
    ] = 120.0,
    exp_dir: ExpDirOpt = None,
    force: Annotated[bool, typer.Option("--force", help="overwrite an existing log and its record")] = False,
) -> None:
    """Record the map's channels from the PLC's sample ring into a raw log that every --from-log and replay read.

    Ctrl-C keeps what was recorded (exit 130); a lost connection keeps the log, marked as cut in .OUT.plc.json beside it
    (exit 3); lost cycles (jumps of the PLC's cycle count) are repaired with --repair or refused (exit 2, the
    log kept as recorded).
    """
    from ..plc import load_map
    from ..plc.ads import connect
    from ..plc.record import meta_path, write_recording
    from ..plc.record import record as do_record
    from ..util import interrupt
    from ._common import trials_progress

    with one_line_errors():
        plc_map = load_map(map_name, exp_dir)
        if out.is_dir():
            raise fail(f"--out {out}: is a directory, not a log file; nothing was recorded")
        if (out.exists() or meta_path(out).exists()) and not force:  # a recording is not re-run at will
            raise fail(f"--out {out}: a log is there already; --force overwrites it; nothing was recorded")
        out.parent.mkdir(parents=True, exist_ok=True)
    interrupt.install()
    # the log so far is kept: recording again overwrites it, as the user asks by typing the command again
    again = continue_command(add=("--force",), drop=())
    try:
        with (
            _link_errors(),
            one_line_errors(),
            connect(ams_net_id, ip, ams_port=plc_map.ams_port, timeout_s=timeout_s) as link,
        ):
            progress = trials_progress("recording")
            with progress:
                task = progress.add_task("record", total=int(round(duration_s * 1000)), note="ms")
                rec = do_record(link, plc_map, duration_s, experiment=experiment, start_timeout_s=start_timeout_s,
                                on_progress=lambda done, total: progress.update(task, completed=done))  # fmt: skip
            address = link.address
    except KeyboardInterrupt:  # before the recording started: nothing to keep
        raise interrupted("nothing was recorded", again=again, verb="record again with") from None
    info = write_recording(rec, plc_map, out, repair=repair, meta={"address": address, "experiment": experiment})
    where = f"{out} ({info['samples']} samples, {info['samples_per_s']:.0f} samples/s; record: {meta_path(out)})"
    for r in info["repairs"]:
        err_console.print(f"repaired: {r}", markup=False, style="yellow")
    if rec.status == "cut":
        raise fail(f"{rec.error}; the log so far is kept, marked as cut: {where}", EXIT_LINK)
    if rec.status == "interrupted":
        raise interrupted(f"the log so far is kept: {where}", again=again, verb="record again with")
    if info["refused"]:
        raise fail(f"{info['refused']}; kept as recorded: {out}")
    if rec.status == "stalled":
        raise fail(f"the PLC wrote no sample for a while after {info['samples']}: kept: {where}", EXIT_LINK)
    console.print(f"recorded {where}", highlight=False)


@app.command()
def serve(
    map_name: MapOpt,
    ip: Annotated[
        str, typer.Option("--ip", help="listen on this address (TCP port 48898, as ADS routers do)")
    ] = "127.0.0.1",
    ams_net_id: Annotated[
        str | None, typer.Option("--ams-net-id", help="answer to this AMS net ID (default: IP.1.1)")
    ] = None,
    speed: Annotated[
        float,
        typer.Option("--speed", min=0.01, max=1000, help="fill the ring this many times faster than 1 ms a sample"),
    ] = 1.0,  # fmt: skip
    quick: Annotated[bool, typer.Option("--quick", help="the identification experiments' short versions")] = False,
    config: ConfigOpt = None,
    sets: SetOpt = None,
    rack: RackOpt = None,
    exp_dir: ExpDirOpt = None,
) -> None:
    """Serve the twin as a virtual PLC (not real-time): the map's symbols over ADS until Ctrl-C.

    Pushed parameters change the twin's configuration; a rising edge on the buffer's record symbol runs the
    experiment named by its experiment symbol on the twin and fills the sample ring from its raw log.
    """
    import time

    from ..plc import load_map
    from ..plc.twin import Twin

    with one_line_errors():
        plc_map = load_map(map_name, exp_dir)
        twin = Twin(plc_map, ip=ip, ams_net_id=ams_net_id, config_files=config or [], sets=sets or [], rack=rack,
                    exp_dir=exp_dir, speed=speed, quick=quick)  # fmt: skip
    try:
        twin.start()
    except OSError as exc:
        raise fail(f"cannot listen on {ip}:48898: {exc.strerror or exc}", EXIT_LINK) from None
    n = len(plc_map.parameters) + len(plc_map.channels) + 4
    console.print(f"serving {n} symbols of the map {plc_map.name} as AMS net ID {twin.ams_net_id} on {ip}:48898 "
                  "(not a real-time PLC; Ctrl-C stops)", highlight=False)  # fmt: skip
    seen, runs = dict(twin.pushed), None
    try:
        while True:
            time.sleep(0.2)
            for key, value in twin.pushed.items():
                if seen.get(key) != value:
                    console.print(f"pushed {key} = {_fmt(value)}", highlight=False)
            seen = dict(twin.pushed)
            if twin.last_run is not None and twin.last_run is not runs:
                runs = twin.last_run
                console.print(f"recording: {runs['experiment']} on the twin, {runs['samples']} samples "
                              f"(simulated in {runs['simulated_s']:.1f} s)", highlight=False)  # fmt: skip
            if twin.error:
                err_console.print(f"error: {twin.error}", markup=False)
                twin.error = None
    except KeyboardInterrupt:
        pass
    finally:
        twin.stop()
