"""CLI commands of the operator console (the paper's PC interface, Sec. IV): ``twin``, ``operate``,
``replay``. Thin: parse, call :mod:`magswim.operator`, print."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Optional

import typer

from .errors import MagswimError


def _consoles():
    from .cli import err_console, out_console

    return out_console, err_console


def _fail(exc: Exception):
    from .cli import fail

    fail(exc)


def _say(text: str) -> None:
    out, _ = _consoles()
    out.print(text, markup=False, highlight=False, soft_wrap=True)


def _warn(text: str) -> None:
    from rich.markup import escape

    _, err = _consoles()
    err.print(f"[yellow]alarm:[/] {escape(text)}", soft_wrap=True)


class OptionError(MagswimError, ValueError):
    """A command-line value is not allowed."""


def _number(option: str, value: float, lo: float, hi: float, unit: str) -> float:
    if not math.isfinite(value) or not lo < value <= hi:
        u = f" {unit}" if unit else ""
        raise OptionError(f"{option}: must be a number above {lo:g} and at most {hi:g}{u}; instead received {value!r}")
    return value


#: the longest one wait of ``replay --speed`` [s] (a year: time.sleep refuses an unbounded one)
_MAX_SLEEP_S = 365 * 86400.0


def parse_rpm(text: str) -> float:
    """A speed from the command line: a plain number is in rpm; '300rpm', '5Hz', '31.4 rad/s' also work."""
    from .errors import _quote
    from .units import parse_quantity

    s = str(text).strip()
    allowed = "a speed: a plain number in rpm (300), or with a unit (300rpm, 5Hz)"
    try:
        v = float(s)
    except ValueError:
        try:  # the value grammar bounds the length itself
            v = parse_quantity(s, "Hz", "--rpm", example="300 rpm") * 60.0
        except MagswimError:
            raise OptionError(f"--rpm: must be {allowed}; instead received {_quote(s)}") from None
    if not math.isfinite(v):
        raise OptionError(f"--rpm: must be {allowed}, finite; instead received {_quote(s)}")
    return v


def _load_design(design_file: Optional[Path]):
    if design_file is None:
        return None
    from .cli import load

    return load(design_file)


def twin_cmd(
    port: int = typer.Option(0, "--port", "-p", help="TCP port to listen on (0: any free port; the address is printed)"),
    host: str = typer.Option("127.0.0.1", "--host", help="loopback address to listen on: 127.0.0.1, ::1 or localhost (the twin has no authentication)"),
    design_file: Optional[Path] = typer.Option(None, "--design", "-d", help="design TOML file of the simulated robot [default: the paper prototype]"),
    speedup: float = typer.Option(1.0, "--speedup", help="robot time per wall time (e.g. 60: a minute of battery per second), above 0 and at most 1000"),
    seed: int = typer.Option(0, "--seed", help="seed of the radio's random numbers"),
    pty: bool = typer.Option(False, "--pty", help="serve on a pseudo-terminal instead of TCP (open it with --transport serial:PATH)"),
    seconds: Optional[float] = typer.Option(None, "--seconds", help="stop after this many seconds [default: run until Ctrl-C]"),
):
    """Run the digital twin (a simulated robot speaking the radio protocol) until Ctrl-C."""
    from .operator.twin import Twin

    try:
        _number("--speedup", speedup, 0.0, 1000.0, "")
        if seconds is not None:
            _number("--seconds", seconds, 0.0, 1e7, "s")
        if not 0 <= port <= 65535:
            raise OptionError(f"--port: must be an integer from 0 to 65535 (0: any free port); instead received {port}")
        twin = Twin(_load_design(design_file), speedup=speedup, seed=seed)
    except MagswimError as exc:
        _fail(exc)
    try:
        if pty:
            where = f"serial:{twin.serve_pty()}"
        else:
            h, p = twin.serve_tcp(host, port)
            where = f"tcp:[{h}]:{p}" if ":" in h else f"tcp:{h}:{p}"
    except MagswimError as exc:
        twin.close()
        _fail(exc)
    _say(f"twin of {twin.design.name} listening on {where} (speedup {speedup:g}; Ctrl-C to stop)")
    _consoles()[0].file.flush()
    end = None if seconds is None else time.monotonic() + seconds
    try:
        while twin.running and (end is None or time.monotonic() < end):
            time.sleep(0.05 if end is None else max(min(0.05, end - time.monotonic()), 0.0))
    except KeyboardInterrupt:
        pass
    finally:
        twin.close()
    if twin.error is not None:
        _fail(MagswimError(f"the twin stopped: {type(twin.error).__name__}: {twin.error}"))
    _say("twin stopped")


def _line(t: float, tel, predicted_rpm: Optional[float]) -> str:
    from .operator.protocol import flag_names

    model = f" (model {predicted_rpm:.1f})" if predicted_rpm is not None else ""
    flags = ",".join(flag_names(tel.flags)) or "-"
    return (f"t {t:6.1f} s  rpm {tel.rpm_command:6.1f} -> {tel.rpm_measured:6.1f}{model}  battery {tel.battery_V:.3f} V "
            f"{tel.state_of_charge * 100:5.1f} %  rssi {tel.rssi_dBm:6.1f} dBm  loss {tel.packet_loss * 100:4.1f} %  "
            f"motor {tel.motor_current_mA:6.1f} mA  flags {flags}")


def operate_cmd(
    transport: str = typer.Option("sim", "--transport", "-t", help="sim (a twin in this process), tcp:HOST:PORT or serial:DEVICE[:BAUD]"),
    rpm: str = typer.Option(..., "--rpm", help="spindle speed to run at: a plain number is in rpm (300), or 300rpm, 5Hz"),
    seconds: float = typer.Option(5.0, "--seconds", help="how long to run before stopping [s]"),
    log: Optional[Path] = typer.Option(None, "--log", help="write the session (telemetry and commands) to this .csv file"),
    design_file: Optional[Path] = typer.Option(None, "--design", "-d", help="design TOML file of the robot (its motor limits; the simulated robot for --transport sim) [default: the paper prototype]"),
    speedup: float = typer.Option(1.0, "--speedup", help="--transport sim only: robot time per wall time, above 0 and at most 1000"),
    overwrite: bool = typer.Option(False, "--overwrite", help="replace the --log file if it exists"),
):
    """Connect to the robot, run the spindle at --rpm for --seconds, print telemetry and alarms each second, stop."""
    from .operator.link import RobotLink, open_transport
    from .operator.session import SessionLog

    link = session = None
    try:
        value = parse_rpm(rpm)
        _number("--seconds", seconds, 0.0, 1e6, "s")
        _number("--speedup", speedup, 0.0, 1000.0, "")
        design = _load_design(design_file)
        from .operator.link import parse_spec

        parse_spec(transport)
        if design is not None or transport.strip() == "sim":
            from .operator.robot import Drive, check_rpm
            from .parameter_sets import design as bundled

            check_rpm(value, Drive.of(design or bundled("paper-prototype")).max_rpm, "--rpm", OptionError)
        if log is not None:
            session = SessionLog(log, overwrite=overwrite)
        link = RobotLink(open_transport(transport, design=design, speedup=speedup), design=design)
        link.connect()
        if session is not None:
            session.attach(link)
        predicted = None
        try:
            from .operator.predict import ModelPredictor

            predicted = ModelPredictor(link.design).at_rpm(value)["steady_rpm"]
        except MagswimError:
            pass
        link.set_rpm(value)
        t0 = time.monotonic()
        next_print = t0 + 1.0
        while True:
            now = time.monotonic()
            if now >= t0 + seconds:
                break
            time.sleep(max(min(next_print, t0 + seconds) - now, 0.0))
            now = time.monotonic()
            if now >= next_print or now >= t0 + seconds:
                next_print += 1.0
                tel = link.latest()
                if tel is not None:
                    _say(_line(now - t0, tel, predicted))
                for a in link.alarms():
                    _warn(a)
        stopped = link.stop()
        tel = link.latest()
        _say(f"stopped{'' if stopped else ' (no acknowledgement: the robot failsafe stops the motor within 1 s)'}"
             + (f"; battery {tel.battery_V:.3f} V, {tel.state_of_charge * 100:.1f} %" if tel is not None else "")
             + (f"; session written to {session.path}" if session is not None else ""))
    except KeyboardInterrupt:
        if link is not None and link.state != "closed":
            link.stop()
        _say("interrupted: motor stopped")
    except MagswimError as exc:
        _fail(exc)
    finally:
        if link is not None:
            link.close()
        if session is not None:
            session.close()


def replay_cmd(
    session_file: Path = typer.Argument(..., help="session .csv written by 'magswim operate --log' (or the web console)"),
    speed: Optional[float] = typer.Option(None, "--speed", help="replay this many times faster than recorded (1: as recorded) [default: print at once]"),
):
    """Print a recorded session: each telemetry row and command, in order."""
    from .operator.protocol import REASONS
    from .operator.session import replay

    try:
        if speed is not None:
            _number("--speed", speed, 0.0, 1e9, "")
        n = 0
        start = time.monotonic()
        t_first = None
        for row in replay(session_file):
            if t_first is None:
                t_first = row.t
            if speed is not None:
                delay = start + (row.t - t_first) / speed - time.monotonic()
                if delay > 0:
                    time.sleep(min(delay, _MAX_SLEEP_S))  # finite: the log's t is bounded, --speed may be tiny
            if row.kind == "telemetry":
                _say(_line(row.t, row.data, None))
            else:
                rec = row.data
                what = f"{rec.name}" + (f" {rec.rpm:g} rpm" if rec.rpm is not None else "")
                answer = ("no acknowledgement" if rec.ok is None else "ok" if rec.ok
                          else f"refused: {REASONS.get(rec.reason, rec.reason)}")
                _say(f"t {row.t:6.1f} s  command {what}: {answer}")
            n += 1
        _say(f"{n} rows replayed from {session_file}")
    except KeyboardInterrupt:
        _say("interrupted")
    except MagswimError as exc:
        _fail(exc)


def register(app: typer.Typer) -> None:
    app.command("twin")(twin_cmd)
    app.command("operate")(operate_cmd)
    app.command("replay")(replay_cmd)
