"""The console's side of the radio: transports (simulated, TCP, serial) and :class:`RobotLink`.

``open_transport("sim")`` starts a :class:`~magswim.operator.twin.Twin` and connects to it over
loopback TCP; ``"tcp:HOST:PORT"`` connects to a twin (``magswim twin``) or a radio bridge;
``"serial:/dev/ttyUSB0[:BAUD]"`` opens a serial port with pyserial (the robot's radio dongle,
or a twin's ``serve_pty()``).

:class:`RobotLink` runs one background thread (``magswim-link``) that reads frames, keeps the
telemetry (a bounded ring buffer), sends a :class:`~magswim.operator.protocol.Ping` heartbeat
every ``heartbeat_s`` (so that the robot's failsafe stays quiet while the console is alive) and
marks the link lost when no telemetry has arrived for ``link_lost_s``. Callbacks
(:meth:`RobotLink.subscribe`, :meth:`RobotLink.on_state`, :meth:`RobotLink.on_command`) run on
that thread: from an asyncio server, hand the value over with ``loop.call_soon_threadsafe``.
Commands wait for the robot's :class:`~magswim.operator.protocol.Ack` (at most ``ack_timeout_s``
per try, ``retries`` tries, each with a new sequence number) unless ``wait=False``.
"""

from __future__ import annotations

import collections
import itertools
import math
import select
import socket
import threading
import time
from dataclasses import dataclass
from typing import Callable

from ..errors import MagswimError, _quote
from . import protocol as P
from . import robot as R

#: serial baud rates accepted
BAUD_RANGE = (50, 4_000_000)
DEFAULT_BAUD = 115200
STATES = ("closed", "connected", "link_lost")
#: the robot's failsafe: it stops its motor after this many seconds without a valid frame from the
#: PC (the firmware's ``link_timeout_s``, docs/protocol.md "Timeouts"; the twin's default)
ROBOT_FAILSAFE_S = 1.0


class LinkError(MagswimError, RuntimeError):
    """The link cannot do what was asked: no robot answers, the transport is closed or cannot be opened."""


class CommandError(MagswimError, ValueError):
    """A command was refused: out of the motor's limits (before sending) or by the robot (its Ack)."""


# ====================================================================== transports
class Transport:
    """Bytes to and from the robot. ``read(timeout)`` returns b"" when nothing arrived in time and
    raises :class:`LinkError` when the other side has closed; ``write`` raises LinkError."""

    name = "transport"
    design = None  # a transport that knows its robot's design (the simulator) says it

    def write(self, data: bytes) -> None:
        raise NotImplementedError

    def read(self, timeout: float) -> bytes:
        raise NotImplementedError

    def close(self) -> None:
        pass


class SocketTransport(Transport):
    """A connected stream socket."""

    def __init__(self, sock: socket.socket, name: str = "socket", write_timeout: float = 1.0):
        self.sock = sock
        self.name = name
        sock.settimeout(write_timeout)
        self._closed = False

    def write(self, data: bytes) -> None:
        if self._closed:
            raise LinkError(f"{self.name}: the connection is closed")
        try:
            self.sock.sendall(data)
        except OSError as exc:
            raise LinkError(f"{self.name}: cannot send ({exc.strerror or type(exc).__name__})") from None

    def read(self, timeout: float) -> bytes:
        if self._closed:
            raise LinkError(f"{self.name}: the connection is closed")
        try:
            ready, _, _ = select.select([self.sock], [], [], max(timeout, 0.0))
            if not ready:
                return b""
            data = self.sock.recv(4096)
        except (OSError, ValueError) as exc:
            raise LinkError(f"{self.name}: cannot receive ({getattr(exc, 'strerror', None) or type(exc).__name__})") from None
        if not data:
            raise LinkError(f"{self.name}: the robot side closed the connection")
        return data

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            try:
                self.sock.close()
            except OSError:
                pass


class TcpTransport(SocketTransport):
    """TCP to ``host:port`` (a twin, or a bridge to the radio)."""

    def __init__(self, host: str, port: int, timeout: float = 3.0):
        try:
            sock = socket.create_connection((host, port), timeout=timeout)
        except OSError as exc:
            raise LinkError(f"transport: cannot connect to tcp:{host}:{port} "
                            f"({exc.strerror or type(exc).__name__}); is the twin or bridge running?") from None
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        super().__init__(sock, f"tcp:{host}:{port}")


class SerialTransport(Transport):
    """A serial port through pyserial."""

    def __init__(self, device: str, baud: int = DEFAULT_BAUD):
        try:
            import serial
        except ImportError:
            raise LinkError("transport: serial ports need pyserial (pip install pyserial)") from None
        self.name = f"serial:{device}:{baud}"
        try:
            self.port = serial.Serial(device, baud, timeout=0, write_timeout=1.0)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise LinkError(f"transport: cannot open serial port {device!r} at {baud} baud ({exc})") from None
        self._serial = serial
        self._closed = False

    def write(self, data: bytes) -> None:
        if self._closed:
            raise LinkError(f"{self.name}: the port is closed")
        try:
            self.port.write(data)
        except (self._serial.SerialException, OSError) as exc:
            raise LinkError(f"{self.name}: cannot send ({exc})") from None

    def read(self, timeout: float) -> bytes:
        if self._closed:
            raise LinkError(f"{self.name}: the port is closed")
        try:
            self.port.timeout = max(timeout, 0.0)
            data = self.port.read(1)
            if data:
                waiting = self.port.in_waiting
                if waiting:
                    data += self.port.read(waiting)
            return data
        except (self._serial.SerialException, OSError) as exc:
            raise LinkError(f"{self.name}: cannot receive ({exc})") from None

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            try:
                self.port.close()
            except Exception:  # noqa: BLE001 - closing a port that failed
                pass


class SimTransport(TcpTransport):
    """A :class:`~magswim.operator.twin.Twin` started for this link, over loopback TCP; closing
    the transport closes the twin (``transport.twin``)."""

    def __init__(self, design=None, *, speedup: float = 1.0, seed: int = 0, **twin_options):
        from .twin import Twin

        self.twin = Twin(design, speedup=speedup, seed=seed, **twin_options)
        try:
            host, port = self.twin.serve_tcp()
            super().__init__(host, port)
        except BaseException:
            self.twin.close()
            raise
        self.design = self.twin.design
        self.name = f"sim ({self.name})"

    def close(self) -> None:
        super().close()
        self.twin.close()


_SPEC_HELP = "'sim', 'tcp:HOST:PORT' or 'serial:DEVICE[:BAUD]' (e.g. serial:/dev/ttyUSB0:115200)"


def parse_spec(spec: str) -> tuple:
    """("sim",) | ("tcp", host, port) | ("serial", device, baud) from a transport spec."""
    if not isinstance(spec, str) or not spec.strip() or len(spec) > 300:
        raise LinkError(f"transport: must be {_SPEC_HELP}; instead received {_quote(spec)}")
    s = spec.strip()
    kind, _, rest = s.partition(":")
    if kind == "sim" and not rest:
        return ("sim",)
    if kind == "tcp" and rest:
        if rest.startswith("["):  # [::1]:5000
            host, _, port = rest[1:].partition("]:")
        else:
            host, _, port = rest.rpartition(":")
        if host and port.isdigit() and 1 <= int(port) <= 65535:
            return ("tcp", host, int(port))
        raise LinkError(f"transport: a tcp transport must be tcp:HOST:PORT with PORT from 1 to 65535; "
                        f"instead received {_quote(spec)}")
    if kind == "serial" and rest:
        device, baud = rest, DEFAULT_BAUD
        head, sep, tail = rest.rpartition(":")
        if sep and tail.isdigit():
            device, baud = head, int(tail)
            if not BAUD_RANGE[0] <= baud <= BAUD_RANGE[1]:
                raise LinkError(f"transport: the baud rate must be from {BAUD_RANGE[0]} to {BAUD_RANGE[1]}; "
                                f"instead received {baud}")
        if device:
            return ("serial", device, baud)
    raise LinkError(f"transport: must be {_SPEC_HELP}; instead received {_quote(spec)}")


def open_transport(spec: str, *, design=None, speedup: float = 1.0, seed: int = 0, timeout: float = 3.0,
                   **twin_options) -> Transport:
    """Open a transport from its spec: "sim" (a new Twin of ``design`` with ``speedup``, ``seed``
    and any other :class:`~magswim.operator.twin.Twin` keyword), "tcp:HOST:PORT" or
    "serial:DEVICE[:BAUD]"."""
    parts = parse_spec(spec)
    if parts[0] == "sim":
        return SimTransport(design, speedup=speedup, seed=seed, **twin_options)
    if parts[0] == "tcp":
        return TcpTransport(parts[1], parts[2], timeout=timeout)
    return SerialTransport(parts[1], parts[2])


# ====================================================================== the link
@dataclass(frozen=True)
class CommandRecord:
    """A command the console sent: ``t`` (wall seconds, time.time()), ``name`` (set_rpm, stop,
    emergency_stop), ``rpm`` (set_rpm only), ``seq`` of its last try, and the robot's answer:
    ``ok`` and ``reason`` (None when no Ack came)."""

    t: float
    name: str
    rpm: float | None
    seq: int
    ok: bool | None
    reason: int | None


def _positive(name: str, value, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)) \
            or not lo <= float(value) <= hi:
        raise LinkError(f"{name}: must be a number of seconds from {lo:g} to {hi:g}; instead received {_quote(value)}")
    return float(value)


class RobotLink:
    """The console's connection to one robot over a :class:`Transport`.

    ``design`` sets the motor limits that :meth:`set_rpm` checks (default: the transport's, for
    the simulator, else the paper prototype). ``history_size``: telemetry frames kept (at 10 Hz,
    36,000 = one hour). States: "closed" (before :meth:`connect` and after :meth:`close`),
    "connected", "link_lost".
    """

    def __init__(self, transport: Transport, *, design=None, heartbeat_s: float = 0.25, link_lost_s: float = 1.5,
                 ack_timeout_s: float = 0.5, retries: int = 3, history_size: int = 36000):
        if not isinstance(transport, Transport):
            raise LinkError(f"transport: must be a magswim Transport (open_transport(spec)); instead received "
                            f"{_quote(transport)}")
        self.transport = transport
        self.heartbeat_s = _positive("heartbeat_s", heartbeat_s, 0.005, 60.0)
        self.link_lost_s = _positive("link_lost_s", link_lost_s, 0.01, 3600.0)
        if self.link_lost_s <= self.heartbeat_s:
            raise LinkError(f"link_lost_s: must be longer than heartbeat_s = {self.heartbeat_s:g} s; "
                            f"instead received {link_lost_s!r}")
        self.ack_timeout_s = _positive("ack_timeout_s", ack_timeout_s, 0.001, 60.0)
        if isinstance(retries, bool) or not isinstance(retries, int) or not 1 <= retries <= 20:
            raise LinkError(f"retries: must be an integer from 1 to 20; instead received {_quote(retries)}")
        self.retries = retries
        if isinstance(history_size, bool) or not isinstance(history_size, int) or not 1 <= history_size <= 10_000_000:
            raise LinkError(f"history_size: must be an integer from 1 to 10000000; instead received {_quote(history_size)}")
        if design is None:
            design = transport.design
        if design is None:
            from ..parameter_sets import design as bundled

            design = bundled("paper-prototype")
        self.design = design
        self.drive = R.Drive.of(design)
        self.max_rpm = self.drive.max_rpm
        self._state = "closed"
        self._lock = threading.RLock()
        self._send_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._decoder = P.Decoder()
        self._guard = P.ReplayGuard()
        self._seq = P.Sequencer()
        self._nonce = itertools.count(1)
        self._history: collections.deque = collections.deque(maxlen=history_size)  # (wall t, Telemetry)
        self._last_rx: float | None = None  # monotonic time of the last telemetry
        self._first = threading.Event()
        self._pending: dict[int, list] = {}  # seq -> [Event, Ack | None]
        self._pings: dict[int, float] = {}
        self._subs: list[Callable] = []
        self._state_subs: list[Callable] = []
        self._command_subs: list[Callable] = []
        self._dead: str | None = None  # why the transport failed
        self.rtt_s: float | None = None
        self._motor_on = False  # the last acknowledged command left the motor running
        self.counters: collections.Counter = collections.Counter()
        self.callback_errors = 0
        self.last_callback_error: BaseException | None = None

    # ------------------------------------------------------------------ lifecycle
    def connect(self, timeout: float = 3.0) -> "RobotLink":
        """Start the link thread and wait (at most ``timeout`` s) for the robot's first telemetry."""
        timeout = _positive("timeout", timeout, 0.01, 600.0)
        if self._stop.is_set():
            raise LinkError(f"connect: this link to {self.transport.name} was closed; make a new RobotLink (and transport)")
        if self._thread is not None:
            raise LinkError(f"connect: the link to {self.transport.name} was already connected (state {self._state}); "
                            "make a new RobotLink to reconnect")
        self._thread = threading.Thread(target=self._run, name="magswim-link", daemon=True)
        self._thread.start()
        self._send(P.ReadStatus())
        if not self._first.wait(timeout):
            why = f" ({self._dead})" if self._dead else ""
            self.close(stop_motor=False)
            raise LinkError(f"connect: no telemetry from {self.transport.name} within {timeout:g} s{why}; "
                            "is the robot on and in range?")
        return self

    def close(self, stop_motor: bool = True) -> None:
        """Stop the motor (unless ``stop_motor=False``; one try, no wait past ack_timeout_s), end
        the thread and close the transport. Idempotent."""
        if self._state == "closed" and self._thread is None:
            self.transport.close()
            return
        if stop_motor and self._motor_on and self._state == "connected" and self._dead is None:
            try:
                self._command(P.Stop(), "stop", None, tries=1)
            except LinkError:
                pass
        self._stop.set()
        t = self._thread
        if t is not None and t is not threading.current_thread():
            t.join(timeout=5.0)
        self._thread = None
        self.transport.close()
        self._set_state("closed")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def state(self) -> str:
        """"connected", "link_lost" or "closed"."""
        return self._state

    # ------------------------------------------------------------------ commands
    def check_rpm(self, rpm) -> float:
        """``rpm`` as a float when the motor can run at it, else :class:`CommandError`."""
        return R.check_rpm(rpm, self.max_rpm, "rpm", CommandError)

    def set_rpm(self, rpm, *, wait: bool = True) -> P.Ack | None:
        """Command the spindle speed. Checked against the motor's limits before sending
        (:class:`CommandError`); with ``wait`` the robot's Ack is returned, a refusal raises
        CommandError and no answer after ``retries`` tries raises :class:`LinkError`."""
        value = self.check_rpm(rpm)
        self._require_open("set_rpm")
        ack = self._command(P.SetSpeed(value), "set_rpm", value, tries=self.retries if wait else 0)
        if not wait:
            self._motor_on = self._motor_on or value > 0
            return None
        if ack is None:
            raise LinkError(f"set_rpm({value:g}): no acknowledgement from {self.transport.name} after {self.retries} "
                            f"tries of {self.ack_timeout_s:g} s (link {self._state})")
        if not ack.ok:
            raise CommandError(f"rpm: the robot refused {value:g} rpm: {ack.reason_text}")
        self._motor_on = value > 0
        return ack

    def stop(self, *, wait: bool = True) -> bool:
        """Stop the motor (and clear a latched emergency stop). True when the robot acknowledged."""
        self._require_open("stop")
        ack = self._command(P.Stop(), "stop", None, tries=self.retries if wait else 0)
        if ack is not None and ack.ok:
            self._motor_on = False
        return bool(ack and ack.ok)

    def emergency_stop(self, *, wait: bool = True) -> bool:
        """Cut the motor and latch (set_rpm is refused until :meth:`stop`). True when acknowledged.
        Without ``wait`` the frame is still sent ``retries`` times, back to back."""
        self._require_open("emergency_stop")
        if not wait:
            for _ in range(self.retries):
                self._command(P.EmergencyStop(), "emergency_stop", None, tries=0)
            return False
        ack = self._command(P.EmergencyStop(), "emergency_stop", None, tries=self.retries)
        if ack is not None and ack.ok:
            self._motor_on = False
        return bool(ack and ack.ok)

    def request_status(self) -> None:
        """Ask for a Telemetry now (it arrives through the subscribers)."""
        self._require_open("request_status")
        self._send(P.ReadStatus())

    def _require_open(self, what: str):
        if self._state == "closed":
            raise LinkError(f"{what}: the link to {self.transport.name} is closed (connect() first)")

    def _command(self, msg, name: str, rpm, tries: int) -> P.Ack | None:
        """Send ``msg``; with tries > 0 wait for its Ack, resending with a new seq up to ``tries``."""
        if tries and threading.current_thread() is self._thread:
            raise LinkError(f"{name}: a callback runs on the link's thread, which must stay free to receive the "
                            "Ack; call it with wait=False there")
        ack, seq = None, -1
        for _ in range(max(tries, 1)):
            slot = [threading.Event(), None]
            seq = self._seq.next()
            if tries:
                with self._lock:
                    self._pending[seq] = slot
            self._send(msg, seq)
            if not tries:
                break
            got = slot[0].wait(self.ack_timeout_s)
            with self._lock:
                self._pending.pop(seq, None)
            if got:
                ack = slot[1]
                break
            self.counters["ack_timeouts"] += 1
        rec = CommandRecord(time.time(), name, rpm, seq, None if ack is None else ack.ok,
                            None if ack is None else ack.reason)
        self._emit(self._command_subs, rec)
        return ack

    def _send(self, msg, seq: int | None = None) -> int:
        seq = self._seq.next() if seq is None else seq
        frame = P.encode(msg, seq)
        with self._send_lock:
            try:
                self.transport.write(frame)
                self.counters["frames_out"] += 1
            except LinkError as exc:
                self.counters["send_errors"] += 1
                self._dead = self._dead or str(exc)
        return seq

    # ------------------------------------------------------------------ telemetry
    def latest(self) -> P.Telemetry | None:
        """The newest telemetry, or None before the first."""
        with self._lock:
            return self._history[-1][1] if self._history else None

    def history(self, seconds: float | None = None) -> list[P.Telemetry]:
        """Telemetry received in the last ``seconds`` of wall time (all that is kept with None), oldest first."""
        return [m for _, m in self.records(seconds)]

    def records(self, seconds: float | None = None) -> list[tuple[float, P.Telemetry]]:
        """(receive time [s, time.time()], telemetry) pairs of the last ``seconds``, oldest first."""
        with self._lock:
            items = list(self._history)
        if seconds is None:
            return items
        cut = time.time() - float(seconds)
        return [(t, m) for t, m in items if t >= cut]

    def alarms(self) -> list[str]:
        """Active alarms, each "code: explanation"; codes: link_lost, low_battery, stalled,
        failsafe, emergency_stop, battery_cutoff."""
        out = []
        now = time.monotonic()
        tel = self.latest()
        if self._state == "link_lost":
            out.append(self._link_lost_text(now, tel))
        if tel is not None:
            drv = self.drive
            if tel.state_of_charge < R.LOW_SOC or tel.battery_V < drv.low_V or tel.has(P.FLAG_LOW_BATTERY):
                out.append(f"low_battery: {tel.state_of_charge * 100:.0f} % state of charge, {tel.battery_V:.2f} V "
                           f"(alarm below {R.LOW_SOC * 100:.0f} % or {drv.low_V:.2f} V)")
            if tel.has(P.FLAG_STALLED):
                out.append("stalled: the motor stalled (load above its torque) and the robot cut the drive; "
                           "lower the speed or clear the load, then set the speed again")
            if tel.has(P.FLAG_FAILSAFE):
                out.append("failsafe: the robot stopped the motor after hearing nothing from the console; "
                           "set the speed again to restart")
            if tel.has(P.FLAG_EMERGENCY):
                out.append("emergency_stop: an emergency stop is latched; stop() clears it")
            if tel.has(P.FLAG_BATTERY_CUTOFF):
                out.append("battery_cutoff: the battery reached its cut-off voltage; the motor is off")
        return out

    def _link_lost_text(self, now: float, tel: P.Telemetry | None) -> str:
        """The link_lost alarm: how long ago, and what the robot was doing at its last telemetry."""
        limit = f"no telemetry for more than {self.link_lost_s:g} s"
        why = f" ({self._dead})" if self._dead else ""
        if self._last_rx is None or tel is None:
            return f"link_lost: link lost: no telemetry ever received ({limit}){why}"
        head = f"link_lost: link lost {now - self._last_rx:.1f} s ago ({limit}){why}"
        if tel.has(P.FLAG_EMERGENCY):
            return f"{head}; the motor was stopped (emergency stop latched)"
        if tel.has(P.FLAG_FAILSAFE):
            return f"{head}; the motor was already stopped by the robot's failsafe"
        if tel.rpm_command > 0:
            return (f"{head}; the robot was running at {tel.rpm_measured:.0f} rpm (command {tel.rpm_command:.0f} rpm), "
                    f"so its failsafe stops it after {ROBOT_FAILSAFE_S:.1f} s without commands; set the speed again "
                    f"once the link is back")
        if tel.rpm_measured >= 1:
            return f"{head}; the motor was stopping (spindle at {tel.rpm_measured:.0f} rpm, no speed commanded)"
        return f"{head}; the motor was stopped"

    # ------------------------------------------------------------------ callbacks
    def subscribe(self, callback: Callable[[P.Telemetry], None]) -> Callable[[], None]:
        """Call ``callback(telemetry)`` for every telemetry (on the link thread); returns an unsubscribe function."""
        return self._add(self._subs, callback)

    def on_state(self, callback: Callable[[str], None]) -> Callable[[], None]:
        """Call ``callback(state)`` on every change of :attr:`state`; returns an unsubscribe function."""
        return self._add(self._state_subs, callback)

    def on_command(self, callback: Callable[[CommandRecord], None]) -> Callable[[], None]:
        """Call ``callback(record)`` for every command sent (after its Ack or its last try)."""
        return self._add(self._command_subs, callback)

    def _add(self, subs: list, callback) -> Callable[[], None]:
        if not callable(callback):
            raise LinkError(f"callback: must be callable; instead received {_quote(callback)}")
        with self._lock:
            subs.append(callback)

        def unsubscribe():
            with self._lock:
                if callback in subs:
                    subs.remove(callback)

        return unsubscribe

    def _emit(self, subs: list, value) -> None:
        with self._lock:
            targets = list(subs)
        for cb in targets:
            try:
                cb(value)
            except Exception as exc:  # noqa: BLE001 - a subscriber's bug must not kill the link
                self.callback_errors += 1
                self.last_callback_error = exc

    def _set_state(self, state: str) -> None:
        with self._lock:
            if state == self._state:
                return
            self._state = state
        self._emit(self._state_subs, state)

    # ------------------------------------------------------------------ the thread
    def _run(self) -> None:
        next_hb = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                nonce = next(self._nonce) % (1 << 32)
                self._pings[nonce] = now
                if len(self._pings) > 64:
                    self._pings.pop(next(iter(self._pings)))
                self._send(P.Ping(nonce))
                next_hb = now + self.heartbeat_s
            if self._state == "connected" and (self._last_rx is None or now - self._last_rx > self.link_lost_s):
                self._set_state("link_lost")
            if self._dead is not None:
                if self._state == "connected":
                    self._set_state("link_lost")
                self._stop.wait(0.05)
                continue
            try:
                data = self.transport.read(min(0.05, max(next_hb - time.monotonic(), 0.0)))
            except LinkError as exc:
                self._dead = str(exc)
                continue
            if data:
                for seq, msg in self._decoder.feed(data):
                    self._on_frame(seq, msg)

    def _on_frame(self, seq: int, msg) -> None:
        if not self._guard.accept(seq):
            self.counters["replays"] += 1
            return
        self.counters["frames_in"] += 1
        if isinstance(msg, P.Telemetry):
            with self._lock:
                self._history.append((time.time(), msg))
                self._last_rx = time.monotonic()
            if self._state != "connected" and not self._stop.is_set():
                self._set_state("connected")
            self._first.set()
            self._emit(self._subs, msg)
        elif isinstance(msg, P.Ack):
            with self._lock:
                slot = self._pending.get(msg.seq)
            if slot is not None:
                slot[1] = msg
                slot[0].set()
            else:
                self.counters["late_acks"] += 1
        elif isinstance(msg, P.Pong):
            sent = self._pings.pop(msg.nonce, None)
            if sent is not None:
                self.rtt_s = time.monotonic() - sent
        else:
            self.counters["unexpected"] += 1

    @property
    def decoder_errors(self) -> dict:
        return dict(self._decoder.errors)


__all__ = ["BAUD_RANGE", "CommandError", "CommandRecord", "LinkError", "RobotLink", "STATES", "SerialTransport",
           "SimTransport", "SocketTransport", "TcpTransport", "Transport", "open_transport", "parse_spec"]
