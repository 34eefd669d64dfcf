"""The operator console (the paper's PC interface) on :mod:`magswim.operator`: one
:class:`~magswim.operator.link.RobotLink` per browser session, its telemetry pushed over a
websocket, the model's predictions beside it (:class:`~magswim.operator.predict.ModelPredictor`),
the alarms, and a session log per connection in ``DATA/sessions/``
(:class:`~magswim.operator.session.SessionLog`), with a replay view.

The link calls back from its own thread; each websocket hands what it gets to the event loop
with ``loop.call_soon_threadsafe`` and sends it in batches, at most
:data:`~magswim.web.limits.PUSH_RATE_HZ` times a second.
"""

from __future__ import annotations

import asyncio
import math
import re
import secrets
import threading
import time
from typing import Any

from fastapi import Request, WebSocket, WebSocketDisconnect

from ..errors import MagswimError
from . import limits as L
from . import studio

#: serial devices the console opens (a tty, never a file): Linux, macOS, a twin's pty, Windows COM ports
SERIAL_DEVICE = re.compile(r"/dev/(tty[\w.-]{1,40}|cu\.[\w.-]{1,40}|pts/\d{1,6}|rfcomm\d{1,3}|"
                           r"serial/by-(id|path)/[\w:.+-]{1,120})|COM\d{1,3}")
#: the digital twin's speed-up (robot time per wall time) the console offers
MAX_TWIN_SPEEDUP = 200.0
#: telemetry points of the history sent when a websocket opens
MAX_HISTORY_POINTS = 3000
#: links open at once in the app (each is a thread, and for "sim" a twin's thread)
MAX_LINKS = L.MAX_SESSIONS
#: the longest link dropout the console simulates on the digital twin [s]
MAX_DROPOUT_S = 60.0
#: the largest session log the replay view reads [bytes]
MAX_REPLAY_BYTES = 50_000_000
#: points of a replayed curve
MAX_REPLAY_POINTS = 4000

#: how each alarm code is shown, and how loud
ALARM_LEVEL = {"link_lost": "error", "stalled": "error", "failsafe": "error", "emergency_stop": "error",
               "battery_cutoff": "error", "low_battery": "warning"}


class ConsoleError(MagswimError, ValueError):
    """A console request that cannot be done (no link, a transport not allowed, a bad value)."""


def check_transport(spec) -> str:
    """The transport spec, checked: the core's grammar (:func:`magswim.operator.link.parse_spec`),
    and a serial device must be a serial port's name (the app opens no other file)."""
    from ..operator.link import parse_spec

    if not isinstance(spec, str):
        raise ConsoleError("transport: must be 'sim', 'tcp:HOST:PORT' or 'serial:DEVICE[:BAUD]'")
    parts = parse_spec(spec)
    if parts[0] == "serial" and not SERIAL_DEVICE.fullmatch(parts[1]):
        raise ConsoleError(f"transport: a serial device must be a serial port such as /dev/ttyUSB0, /dev/ttyACM0 or "
                           f"COM3; instead received {parts[1][:80]!r}")
    return spec.strip()


def telemetry_row(t: float, m) -> dict:
    return {"t": round(t, 3), "t_ms": m.t_ms, "rpm_command": m.rpm_command, "rpm_measured": m.rpm_measured,
            "battery_V": m.battery_V, "state_of_charge": m.state_of_charge, "rssi_dBm": m.rssi_dBm,
            "packet_loss": m.packet_loss, "motor_current_mA": m.motor_current_mA, "flags": m.flags,
            "flag_names": m.flag_names}


class Console:
    """One session's robot link, predictor and log."""

    def __init__(self, folder):
        self.folder = folder
        self.link = None
        self.predictor = None
        self.log = None
        self.spec = ""
        self.t0 = time.time()
        self.lock = threading.Lock()
        self._pred_cache: dict = {}
        self.commanded_rpm = 0.0

    # ------------------------------------------------------------------ connect
    def connect(self, spec: str, design, speedup: float = 1.0) -> dict:
        from ..operator.link import RobotLink, open_transport
        from ..operator.predict import ModelPredictor
        from ..operator.session import SessionLog
        from ..outpaths import safe_stem

        spec = check_transport(spec)
        if isinstance(speedup, bool) or not isinstance(speedup, (int, float)) or not 0.1 <= speedup <= MAX_TWIN_SPEEDUP:
            raise ConsoleError(f"speedup: must be a number from 0.1 to {MAX_TWIN_SPEEDUP:g}; instead received {speedup!r}")
        with self.lock:
            self._close_locked()
            transport = open_transport(spec, design=design, speedup=float(speedup)) if spec == "sim" \
                else open_transport(spec)
            try:
                link = RobotLink(transport, design=design)
                predictor = ModelPredictor(design)
                predictor.table  # solve the model's load now, not on the first telemetry
                stamp = time.strftime("%Y%m%d-%H%M%S")
                name = f"{stamp}-{safe_stem(design.name)[:60]}-{safe_stem(spec.split(':')[0])}-{secrets.token_hex(3)}"
                path = self.folder.path("sessions", name, ".csv")
                log = SessionLog(path.name, folder=path.parent)
                log.attach(link)
                try:
                    link.connect(timeout=3.0)
                except BaseException:
                    log.close()
                    raise
            except BaseException:
                transport.close()
                raise
            self.link, self.predictor, self.log, self.spec = link, predictor, log, spec
            self.t0 = time.time()
            self._pred_cache.clear()
            self.commanded_rpm = 0.0
        return self.status()

    def close(self) -> None:
        with self.lock:
            self._close_locked()

    def _close_locked(self) -> None:
        link, log = self.link, self.log
        self.link = self.log = None
        if link is not None:
            try:
                link.close(stop_motor=True)
            except Exception:  # noqa: BLE001 - closing a broken link
                pass
        if log is not None:
            log.close()

    def require(self):
        link = self.link
        if link is None:
            raise ConsoleError("console: not connected to a robot (connect first)")
        return link

    # ------------------------------------------------------------------ commands
    def set_rpm(self, rpm) -> dict:
        link = self.require()
        if isinstance(rpm, str):
            try:
                rpm = float(rpm)
            except ValueError:
                pass
        link.set_rpm(rpm)
        self.commanded_rpm = float(rpm)
        return self.status()

    def stop(self) -> dict:
        ok = self.require().stop()
        self.commanded_rpm = 0.0
        out = self.status()
        out["acknowledged"] = ok
        return out

    def emergency_stop(self) -> dict:
        ok = self.require().emergency_stop()
        self.commanded_rpm = 0.0
        out = self.status()
        out["acknowledged"] = ok
        if not ok:
            out["note"] = ("no acknowledgement from the robot: the emergency stop was sent 3 times; without the link "
                           "the robot's failsafe stops the motor by itself after its timeout")
        return out

    def drop_link(self, seconds) -> dict:
        """Pull the link of the digital twin ("sim" only) for ``seconds``: every frame both ways is
        lost, as in a radio outage (:meth:`magswim.operator.twin.Twin.drop_link`)."""
        link = self.require()
        twin = getattr(link.transport, "twin", None)
        if twin is None or self.spec != "sim":
            raise ConsoleError("drop link: only the digital twin (transport 'sim') can simulate a link dropout")
        if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not (
                math.isfinite(seconds) and 0.1 <= seconds <= MAX_DROPOUT_S):
            raise ConsoleError(f"seconds: must be a number from 0.1 to {MAX_DROPOUT_S:g}; instead received {str(seconds)[:40]!r}")
        twin.drop_link(float(seconds))
        out = self.status()
        out["note"] = f"the twin's radio is cut for {float(seconds):g} s"
        return out

    # ------------------------------------------------------------------ what the browser sees
    def prediction(self, rpm: float, soc: float) -> dict | None:
        if self.predictor is None:
            return None
        key = (round(rpm, 1), round(soc, 3))
        hit = self._pred_cache.get(key)
        if hit is not None:
            return hit
        try:
            rpm = min(max(rpm, 0.0), self.predictor.max_rpm)
            p = self.predictor.at_rpm(rpm, min(max(soc, 0.0), 1.0))
        except MagswimError:
            return None
        out = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in p.items()}
        if len(self._pred_cache) > 2000:
            self._pred_cache.clear()
        self._pred_cache[key] = out
        return out

    def alarms(self) -> list[dict]:
        link = self.link
        if link is None:
            return []
        out = []
        for text in link.alarms():
            code, _, why = text.partition(": ")
            # the core speaks to a program (stop() clears it); the operator has a button
            why = why.replace("stop() clears it", "press stop to clear it")
            out.append({"code": code, "level": ALARM_LEVEL.get(code, "warning"), "text": f"{code.replace('_', ' ')}: {why}"})
        return out

    def status(self) -> dict:
        link = self.link
        if link is None:
            return {"connected": False, "state": "closed"}
        tel = link.latest()
        out: dict[str, Any] = {
            "connected": True, "state": link.state, "transport": link.transport.name, "spec": self.spec,
            "simulated": self.spec == "sim" and getattr(link.transport, "twin", None) is not None,
            "design": link.design.name, "max_rpm": link.max_rpm, "alarms": self.alarms(),
            "log": self.log.path.name if self.log else None, "t0": self.t0, "commanded_rpm": self.commanded_rpm,
            "rtt_ms": None if link.rtt_s is None else round(link.rtt_s * 1e3, 2),
            "latest": telemetry_row(time.time() - self.t0, tel) if tel else None,
        }
        if tel is not None:
            out["prediction"] = self.prediction(tel.rpm_command, tel.state_of_charge)
        return out

    def history(self, seconds: float = L.HISTORY_S) -> list[dict]:
        link = self.link
        if link is None:
            return []
        recs = link.records(seconds)
        step = max(1, math.ceil(len(recs) / MAX_HISTORY_POINTS))
        rows = []
        for t, m in recs[::step]:
            row = telemetry_row(t - self.t0, m)
            p = self.prediction(m.rpm_command, m.state_of_charge)
            if p:
                row["model_rpm"], row["model_current_mA"] = p["steady_rpm"], p["motor_current_mA"]
            rows.append(row)
        return rows


# ====================================================================== replay
def replay_view(path) -> dict:
    """A session log as curves (thinned to MAX_REPLAY_POINTS) and its commands."""
    from ..operator.session import replay

    if path.stat().st_size > MAX_REPLAY_BYTES:
        raise ConsoleError(f"{path.name}: {path.stat().st_size:,} bytes; the replay view reads logs of at most "
                           f"{MAX_REPLAY_BYTES:,} bytes")
    tel, commands = [], []
    for row in replay(path):
        if row.kind == "telemetry":
            tel.append((row.t, row.data))
        else:
            d = row.data
            commands.append({"t": row.t, "name": d.name, "rpm": d.rpm, "ok": d.ok})
    step = max(1, math.ceil(len(tel) / MAX_REPLAY_POINTS))
    rows = [telemetry_row(t, m) for t, m in tel[::step]]
    keys = ("t", "rpm_command", "rpm_measured", "battery_V", "state_of_charge", "motor_current_mA", "rssi_dBm")
    flags = sorted({n for _, m in tel for n in m.flag_names})
    summary = (f"{len(tel)} telemetry frames over {tel[-1][0] - tel[0][0]:.1f} s, {len(commands)} commands"
               + (f"; flags seen: {', '.join(flags)}" if flags else "")) if tel else f"no telemetry, {len(commands)} commands"
    return {"file": path.name, "summary": summary, "commands": commands[:2000],
            "series": {k: [r[k] for r in rows] for k in keys}}


# ====================================================================== routes
class ConsoleRoutes:
    def __init__(self, folder, sessions):
        self.folder, self.sessions = folder, sessions

    def links_open(self) -> int:
        return sum(1 for s in self.sessions.all() if s.console is not None and s.console.link is not None)

    def console_of(self, session) -> Console:
        with session.lock:
            if session.console is None:
                session.console = Console(self.folder)
            return session.console

    def add_routes(self, api, session_of, socket_session, json_body, ApiError):
        from starlette.concurrency import run_in_threadpool

        folder = self.folder

        def design_of(data) -> Any:
            form = data.get("design")
            if form is None:
                from ..parameter_sets import design

                return design("paper-prototype")
            if not isinstance(form, dict):
                raise ConsoleError("design: must be a design form {values, name}")
            values, name = form.get("values", {}), form.get("name", "design")
            if not isinstance(name, str) or len(name) > 4 * L.MAX_NAME_CHARS:
                raise ConsoleError(f"design name: must be text of at most {L.MAX_NAME_CHARS} characters")
            d, errors, _w, general = studio.build(values, name)
            if d is None:
                raise ConsoleError("model design: " + (next(iter(errors.values()), None) or (general[0] if general else "invalid")))
            return d

        @api.get("/api/console/state")
        async def state(request: Request):
            s = session_of(request)
            return self.console_of(s).status()

        @api.post("/api/console/connect")
        async def connect(request: Request):
            s = session_of(request, kind="command")
            data = await json_body(request)
            con = self.console_of(s)
            if con.link is None and self.links_open() >= MAX_LINKS:
                raise ApiError(503, f"too many robot links: this app holds at most {MAX_LINKS} at once")
            spec = check_transport(data.get("transport", "sim"))
            design = design_of(data)
            return await run_in_threadpool(con.connect, spec, design, data.get("speedup", 1.0))

        @api.post("/api/console/disconnect")
        async def disconnect(request: Request):
            s = session_of(request, kind="")
            await run_in_threadpool(self.console_of(s).close)
            return {"connected": False, "state": "closed"}

        @api.post("/api/console/rpm")
        async def rpm(request: Request):
            s = session_of(request, kind="command")
            data = await json_body(request, 1024)
            return await run_in_threadpool(self.console_of(s).set_rpm, data.get("rpm"))

        @api.post("/api/console/stop")
        async def stop(request: Request):
            s = session_of(request, kind="command")
            return await run_in_threadpool(self.console_of(s).stop)

        @api.post("/api/console/drop-link")
        async def drop_link(request: Request):
            s = session_of(request, kind="command")
            data = await json_body(request, 1024)
            return await run_in_threadpool(self.console_of(s).drop_link, data.get("seconds", 3.0))

        @api.post("/api/console/emergency-stop")
        async def emergency(request: Request):
            s = session_of(request, kind="")  # never rate-limited
            return await run_in_threadpool(self.console_of(s).emergency_stop)

        @api.get("/api/console/predict")
        async def predict(request: Request, rpm: float = 0.0, soc: float = 1.0):
            from ..operator.predict import ModelPredictor

            s = session_of(request)
            con = self.console_of(s)
            pred = con.predictor or ModelPredictor()
            if not (math.isfinite(soc) and 0 <= soc <= 1):
                raise ConsoleError(f"soc: must be a number from 0 to 1; instead received {soc!r}")
            return await run_in_threadpool(pred.at_rpm, rpm, soc)

        @api.get("/api/sessions")
        async def sessions(request: Request):
            session_of(request)
            return {"files": folder.listing("sessions", ".csv")}

        @api.get("/api/replay/{name}")
        async def replay(name: str, request: Request):
            session_of(request)
            path = folder.resolve_download(f"sessions/{name}")  # NotServed: 404 (the app's error handler)
            out = await run_in_threadpool(replay_view, path)
            out["url"] = folder.url(path)
            return out

        @api.websocket("/ws/telemetry")
        async def telemetry(ws: WebSocket):
            s = await socket_session(ws)
            if s is None:
                return
            con = self.console_of(s)
            loop = asyncio.get_running_loop()
            wake = asyncio.Event()
            pending: list = []
            undo: list = []
            try:
                await ws.accept()
                link = con.link
                if link is None:
                    await ws.send_json({"type": "closed", "status": con.status()})
                    await ws.close(code=1000)
                    return

                def arrived(msg):  # on the link's thread
                    t = time.time()
                    loop.call_soon_threadsafe(_take, (t, msg))

                def _take(item):
                    if len(pending) < 10_000:
                        pending.append(item)
                    wake.set()

                def changed(_state):
                    loop.call_soon_threadsafe(wake.set)

                undo += [link.subscribe(arrived), link.on_state(changed), link.on_command(changed)]
                await ws.send_json({"type": "hello", "status": con.status(), "history": con.history()})
                reader = asyncio.ensure_future(_read_client(ws))
                period = 1.0 / L.PUSH_RATE_HZ
                while con.link is link and not reader.done():
                    try:
                        await asyncio.wait_for(wake.wait(), timeout=1.0)
                    except asyncio.TimeoutError:
                        pass
                    wake.clear()
                    batch, pending[:] = list(pending), []
                    rows = []
                    for t, m in batch:
                        row = telemetry_row(t - con.t0, m)
                        p = con.prediction(m.rpm_command, m.state_of_charge)
                        if p:
                            row["model_rpm"], row["model_current_mA"] = p["steady_rpm"], p["motor_current_mA"]
                        rows.append(row)
                    await ws.send_json({"type": "telemetry", "rows": rows, "status": con.status()})
                    await asyncio.sleep(period)
                reader.cancel()
                if con.link is not link:
                    await ws.send_json({"type": "closed", "status": con.status()})
                    await ws.close(code=1000)
            except (WebSocketDisconnect, RuntimeError):
                pass
            finally:
                for u in undo:
                    u()
                s.sockets -= 1


async def _read_client(ws) -> None:
    """Read (and drop) what the browser sends on the telemetry socket; a message over
    MAX_WS_MESSAGE closes it (1009). Returns when the browser goes."""
    try:
        while True:
            msg = await ws.receive()
            if msg["type"] == "websocket.disconnect":
                return
            size = len(msg.get("text") or "") + len(msg.get("bytes") or b"")
            if size > L.MAX_WS_MESSAGE:
                await ws.close(code=1009, reason="message too big")
                return
    except (WebSocketDisconnect, RuntimeError):
        return
