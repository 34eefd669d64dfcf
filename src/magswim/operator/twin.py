"""The digital twin: a simulated robot that speaks the protocol over a real byte stream.

``Twin(design).serve_tcp()`` listens on a loopback TCP port (``serve_pty()``: a pseudo-terminal,
for serial-port code) in a background thread and behaves as the robot's CC2430 would: it
answers commands (:class:`~magswim.operator.protocol.Ack`), heartbeats (``Pong``) and status
requests, sends :class:`~magswim.operator.protocol.Telemetry` at 10 Hz of its own time, and runs
the drive, battery and radio models of :mod:`magswim.operator.robot` with the flap model's load
(:func:`magswim.operator.predict.load_table`).

Two clocks. The robot's physics (spindle, battery, RSSI drift, telemetry period, ``t_ms``) runs
``speedup`` times faster than the wall clock, so a test or a demo can drain a battery in
seconds. Everything about the link is wall-clock time: ``link_timeout_s`` (the failsafe),
``drop_link(seconds)``, and the console's heartbeats, because the console on the other side runs
in real time. Telemetry is sent at 10 x ``speedup`` frames per wall second, at most 100.

Safety behaviour, as the firmware would have it: the motor stops by itself (failsafe flag) when
nothing valid has been heard from the PC for ``link_timeout_s`` while it runs; it does not
restart on its own when the link comes back: the operator sets the speed again. An emergency
stop latches until a Stop. A stall (duty saturated, speed below half the command for 0.2 s)
cuts the drive and sets the stalled flag; so does the battery reaching its cut-off voltage.
"""

from __future__ import annotations

import collections
import math
import os
import random
import selectors
import socket
import threading
import time

from ..errors import MagswimError, _quote
from . import protocol as P
from . import robot as R
from .robot import Drive

#: the largest speedup (the physics runs in at most 2000 substeps per wall step)
MAX_SPEEDUP = 1000.0
#: the longest physics substep [s of robot time]
H_MAX = 0.01
#: loopback host names the twin accepts (it has no authentication: it listens on loopback only)
LOOPBACK = ("127.0.0.1", "localhost", "::1")
#: frames the loss estimate looks back over
LOSS_WINDOW = 100


class TwinError(MagswimError, RuntimeError):
    """The twin cannot do what was asked (a bad argument, or it is already serving)."""


def _number(name: str, value, lo: float, hi: float, unit: str = "", lo_open: bool = False) -> float:
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(float(value))
    if ok:
        v = float(value)
        ok = (lo < v if lo_open else lo <= v) and v <= hi
    if not ok:
        rng = f"{'above' if lo_open else 'from'} {lo:g} {'up ' if lo_open else ''}to {hi:g}"
        raise TwinError(f"{name}: must be a number {rng}{' ' + unit if unit else ''}; instead received {_quote(value)}")
    return float(value)


class Twin:
    """A simulated robot speaking the protocol (see the module's docstring).

    Parameters: ``design`` (default: the paper prototype), ``seed`` (the radio's random numbers),
    ``speedup`` (robot time per wall time, 0 < speedup <= 1000), ``link_timeout_s`` (wall
    seconds of silence that trigger the failsafe), ``rssi_dBm`` (mean signal strength),
    ``state_of_charge`` (the battery at start), ``load_table`` (a
    :class:`~magswim.operator.predict.LoadTable` instead of solving the model).
    """

    def __init__(self, design=None, *, seed: int = 0, speedup: float = 1.0, link_timeout_s: float = 1.0,
                 rssi_dBm: float = R.RSSI_MEAN_DBM, state_of_charge: float = 1.0, load_table=None):
        from ..design import Design

        if design is None:
            from ..parameter_sets import design as bundled

            design = bundled("paper-prototype")
        if not isinstance(design, Design):
            raise TwinError(f"design: must be a magswim Design; instead received {_quote(design)}")
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise TwinError(f"seed: must be an integer; instead received {_quote(seed)}")
        self.design = design
        self.speedup = _number("speedup", speedup, 0.0, MAX_SPEEDUP, lo_open=True)
        self.link_timeout_s = _number("link_timeout_s", link_timeout_s, 0.0, 3600.0, "s", lo_open=True)
        self._soc0 = _number("state_of_charge", state_of_charge, 0.0, 1.0)
        self._rssi_mean = _number("rssi_dBm", rssi_dBm, -150.0, 20.0, "dBm")
        self.drive = Drive.of(design)
        if load_table is None:
            from .predict import load_table as solve

            load_table = solve(design)
        self.table = load_table
        self._rng = random.Random(seed)
        self._lock = threading.RLock()
        # robot state (robot time)
        self._t = 0.0
        self._omega = 0.0
        self._cmd = 0.0  # commanded spindle speed [rad/s]
        self._charge = 0.0  # charge drawn [C]
        self._current = self.drive.electronics_A  # battery current [A]
        self._motor_current = 0.0  # [A]
        self._stall_timer = 0.0
        self._stalled = self._failsafe = self._estop = self._cutoff = False
        self._extra_load = 0.0
        self._rssi_drift = 0.0
        # link state (wall time)
        self._drop_until = 0.0
        self._last_heard: float | None = None
        self._decoder = P.Decoder()
        self._guard = P.ReplayGuard()
        self._seq = P.Sequencer()
        self._loss = collections.deque(maxlen=LOSS_WINDOW)
        self._last_pc_seq: int | None = None
        self.counters: collections.Counter = collections.Counter()
        # io
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._listener: socket.socket | None = None
        self._client: socket.socket | None = None
        self._pty: tuple[int, int] | None = None
        self.address = None
        self.error: BaseException | None = None

    # ------------------------------------------------------------------ serving
    def serve_tcp(self, host: str = "127.0.0.1", port: int = 0) -> tuple[str, int]:
        """Listen on a loopback TCP port (0: any free one) in a background thread; (host, port)."""
        if host not in LOOPBACK:
            raise TwinError(f"host: must be a loopback address ({', '.join(LOOPBACK)}): the twin has no "
                            f"authentication; instead received {_quote(host)}")
        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise TwinError(f"port: must be an integer from 0 to 65535 (0: any free port); instead received {_quote(port)}")
        self._check_idle()
        family = socket.AF_INET6 if host == "::1" else socket.AF_INET
        addr = "127.0.0.1" if host == "localhost" else host
        s = socket.socket(family, socket.SOCK_STREAM)
        try:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind((addr, port))
            s.listen(2)
            s.setblocking(False)
        except OSError as exc:
            s.close()
            raise TwinError(f"port: cannot listen on {addr}:{port} ({exc.strerror or exc})") from None
        self._listener = s
        self.address = tuple(s.getsockname()[:2])
        self._start()
        return self.address

    def serve_pty(self) -> str:
        """Serve on a pseudo-terminal (POSIX); the path of its device, to open as a serial port."""
        if not hasattr(os, "openpty"):
            raise TwinError("serve_pty: this system has no pseudo-terminals (os.openpty); use serve_tcp")
        self._check_idle()
        import tty

        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        self._pty = (master, slave)
        self.address = os.ttyname(slave)
        self._start()
        return self.address

    def _check_idle(self):
        if self._thread is not None:
            raise TwinError(f"the twin is already serving on {self.address}; make another Twin for a second port")

    def _start(self):
        self._last_heard = None
        self._thread = threading.Thread(target=self._run, name="magswim-twin", daemon=True)
        self._thread.start()

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def close(self) -> None:
        """Stop the thread and close every socket and descriptor (idempotent)."""
        self._stop.set()
        t = self._thread
        if t is not None and t is not threading.current_thread():
            t.join(timeout=5.0)
        self._close_io()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _close_io(self):
        for s in (self._client, self._listener):
            if s is not None:
                try:
                    s.close()
                except OSError:
                    pass
        self._client = self._listener = None
        if self._pty is not None:
            for fd in self._pty:
                try:
                    os.close(fd)
                except OSError:
                    pass
            self._pty = None

    # ------------------------------------------------------------------ controls (fault injection)
    def drop_link(self, seconds: float) -> None:
        """A radio outage: every frame in both directions is lost for ``seconds`` of wall time."""
        s = _number("seconds", seconds, 0.0, 3600.0, "s")
        with self._lock:
            self._drop_until = time.monotonic() + s

    def set_rssi(self, mean_dBm: float) -> None:
        """Move the mean signal strength (the robot swims away from the antenna, say)."""
        m = _number("mean_dBm", mean_dBm, -150.0, 20.0, "dBm")
        with self._lock:
            self._rssi_mean = m

    def set_extra_load(self, torque_Nm: float) -> None:
        """Add a load torque at the spindle [N m] (a jammed flap, a hand on the rotor)."""
        v = _number("torque_Nm", torque_Nm, 0.0, 1.0, "N m")
        with self._lock:
            self._extra_load = v

    def state(self) -> dict:
        """A snapshot of the robot (SI; robot time ``t_s``)."""
        with self._lock:
            return {"t_s": self._t, "rpm": self._omega * 60 / (2 * math.pi), "rpm_command": self._cmd * 60 / (2 * math.pi),
                    "charge_drawn_C": self._charge, "state_of_charge": self._soc(), "current_A": self._current,
                    "motor_current_A": self._motor_current, "battery_V": self._voltage(), "flags": self._flags(),
                    "rssi_dBm": self._rssi(), "extra_load_Nm": self._extra_load, "counters": dict(self.counters)}

    # ------------------------------------------------------------------ models
    def _soc(self) -> float:
        return min(max(self._soc0 - self._charge / self.drive.capacity_C, 0.0), 1.0)

    def _voltage(self) -> float:
        return self.drive.terminal_voltage(self._soc(), self._current)

    def _rssi(self) -> float:
        return self._rssi_mean + self._rssi_drift

    def _flags(self) -> int:
        f = 0
        if self._stalled:
            f |= P.FLAG_STALLED
        soc = self._soc()
        if soc < R.LOW_SOC or self._voltage() < self.drive.low_V:
            f |= P.FLAG_LOW_BATTERY
        if self._failsafe:
            f |= P.FLAG_FAILSAFE
        if self._estop:
            f |= P.FLAG_EMERGENCY
        if self._cutoff:
            f |= P.FLAG_BATTERY_CUTOFF
        return f

    def _load(self, omega: float) -> float:
        return self.table.mean_torque(omega / (2 * math.pi)) + self._extra_load

    def _accel(self, duty_of, omega: float) -> float:
        d = duty_of(omega)
        return (self.drive.motor_torque(d, omega) - self._load(omega)) / self.drive.inertia

    def _advance(self, dt: float, now: float) -> None:
        """Advance the robot by ``dt`` seconds of robot time (and check the link timeout at ``now``)."""
        if self._last_heard is not None and now - self._last_heard > self.link_timeout_s:
            self._guard.reset()  # the PC may have restarted its sequence counter
            if self._cmd > 0:  # the failsafe: nothing heard for link_timeout_s
                self._cmd = 0.0
                self._failsafe = True
                self.counters["failsafe"] += 1
        if dt <= 0:
            return
        a = math.exp(-dt / R.RSSI_TAU_S)
        self._rssi_drift = self._rssi_drift * a + R.RSSI_DRIFT_DB * math.sqrt(max(1 - a * a, 0.0)) * self._rng.gauss(0, 1)
        n = max(1, min(2000, math.ceil(dt / H_MAX)))
        h = dt / n
        for _ in range(n):
            self._step(h)
        self._t += dt

    def _implicit_omega(self, duty_of, w: float, h: float) -> float:
        """The spindle speed after ``h`` s by a backward-Euler step of ``J w' = T_m - T_load``.

        Solves ``g(x) = x - w - h a(x) = 0`` (``a`` the acceleration; ``g`` rises with ``x``
        because the motor torque falls with the speed) by a bracketed Newton iteration. Unlike
        an explicit or exponential-Euler step this is stable for any ``h``, however short the
        spindle's time constants (``J omega_0 / T_s`` and the speed loop's, ``1 + K`` times
        shorter) and wherever the speed loop's duty clamp sits: the speed relaxes monotonically
        to the steady speed and never overshoots across the clamp (docs/protocol.md)."""
        drv = self.drive

        def g(x):
            return x - w - h * self._accel(duty_of, x)

        g0 = g(0.0)
        if g0 >= 0:
            return 0.0  # the load holds the spindle at rest
        hi = max(w, drv.no_load_omega) * 1.01 + 1.0  # beyond the no-load speed the motor brakes
        ghi = g(hi)
        while ghi < 0:  # an extra load cannot push it faster, but guard against it all the same
            hi *= 2.0
            ghi = g(hi)
        lo = 0.0
        x = min(max(w, lo), hi)
        tol = 1e-10 * drv.no_load_omega
        eps = 1e-7 * drv.no_load_omega
        for _ in range(100):
            gx = g(x)
            if gx == 0:
                return x
            if gx < 0:
                lo = x
            else:
                hi = x
            if hi - lo < tol:
                break
            slope = (g(x + eps) - gx) / eps
            x_new = x - gx / slope if slope > 0 else 0.5 * (lo + hi)
            if not lo < x_new < hi:
                x_new = 0.5 * (lo + hi)
            if abs(x_new - x) < tol:
                x = x_new
                break
            x = x_new
        return x

    def _step(self, h: float) -> None:
        drv = self.drive
        w_cmd = self._cmd

        def duty_of(w):
            return drv.duty(w_cmd, w)

        w = self._omega
        w_new = self._implicit_omega(duty_of, w, h)
        torque = drv.motor_torque(duty_of(w_new), w_new)
        soc = self._soc()
        i_motor = drv.motor_current(torque, w_new, soc) if soc > 0 else 0.0
        i = drv.electronics_A + i_motor if soc > 0 else 0.0
        self._charge += i * h
        self._omega = w_new
        self._current, self._motor_current = i, i_motor
        # stall protection
        if w_cmd > 0 and duty_of(w_new) >= 1.0 and w_new < R.STALL_FRACTION * w_cmd:
            self._stall_timer += h
            if self._stall_timer >= R.STALL_TIME_S:
                self._stalled = True
                self._cmd = 0.0
                self.counters["stall"] += 1
        else:
            self._stall_timer = 0.0
        if self._cmd > 0 and (self._soc() <= 0 or self._voltage() < drv.cutoff_V):
            self._cutoff = True
            self._cmd = 0.0

    # ------------------------------------------------------------------ protocol
    def telemetry(self) -> P.Telemetry:
        """The Telemetry the robot would send now."""
        with self._lock:
            jitter = R.RSSI_JITTER_DB * self._rng.gauss(0, 1)
            clamp = lambda v, lo, hi: min(max(v, lo), hi)  # noqa: E731
            to_rpm = 60 / (2 * math.pi)
            loss = (sum(1 for ok in self._loss if not ok) / len(self._loss)) if self._loss else 0.0
            return P.Telemetry(
                t_ms=int(self._t * 1000) % (1 << 32), rpm_command=clamp(self._cmd * to_rpm, 0, 6000),
                rpm_measured=clamp(self._omega * to_rpm, 0, 6000), battery_V=clamp(self._voltage(), 0, 60),
                state_of_charge=self._soc(), rssi_dBm=clamp(self._rssi() + jitter, -150, 20), packet_loss=loss,
                motor_current_mA=clamp(self._motor_current * 1e3, 0, 6000), flags=self._flags())

    def _lost(self, now: float) -> bool:
        return now < self._drop_until or self._rng.random() < R.loss_probability(self._rssi())

    def _receive(self, seq: int, msg, now: float) -> None:
        if self._lost(now):
            self.counters["lost_in"] += 1
            return
        if not self._guard.accept(seq):
            self.counters["replays"] += 1
            return
        self.counters["frames_in"] += 1
        self._last_heard = now
        if self._last_pc_seq is not None:
            gap = (seq - self._last_pc_seq - 1) % P.SEQ_MODULO
            if gap < 1000:  # a larger jump: the PC restarted its counter, not a loss
                self._loss.extend([False] * min(gap, LOSS_WINDOW))
        self._last_pc_seq = seq
        self._loss.append(True)
        if isinstance(msg, P.SetSpeed):
            if msg.rpm > self.drive.max_rpm * (1 + 1e-9) + 1e-9:
                reason = P.REASON_OUT_OF_RANGE
            elif self._estop:
                reason = P.REASON_EMERGENCY_LATCHED
            elif self._cutoff:
                reason = P.REASON_BATTERY_CUTOFF
            else:
                reason = P.REASON_OK
                self._cmd = msg.rpm * 2 * math.pi / 60
                self._failsafe = self._stalled = False
                self._stall_timer = 0.0
            self._send(P.Ack(seq, reason == P.REASON_OK, reason), now)
        elif isinstance(msg, P.Stop):
            self._cmd = 0.0
            self._estop = self._failsafe = self._stalled = False
            self._send(P.Ack(seq, True), now)
        elif isinstance(msg, P.EmergencyStop):
            self._cmd = 0.0
            self._estop = True
            self._send(P.Ack(seq, True), now)
        elif isinstance(msg, P.Ping):
            self._send(P.Pong(msg.nonce), now)
        elif isinstance(msg, P.ReadStatus):
            self._send(self.telemetry(), now)
        else:  # a robot -> PC message sent to the robot
            self.counters["unexpected"] += 1

    def _send(self, msg, now: float) -> None:
        if self._lost(now):
            self.counters["lost_out"] += 1
            return
        frame = P.encode(msg, self._seq.next())
        try:
            if self._client is not None:
                self._client.send(frame)  # a partial send truncates one frame: the PC's decoder resyncs
            elif self._pty is not None:
                os.write(self._pty[0], frame)
            else:
                return
            self.counters["frames_out"] += 1
        except (BlockingIOError, InterruptedError):
            self.counters["send_full"] += 1  # nobody reads: the frame is lost, as on the radio
        except OSError:
            self._drop_client()

    def _drop_client(self):
        if self._client is not None:
            try:
                self._sel.unregister(self._client)
            except (KeyError, ValueError):
                pass
            try:
                self._client.close()
            except OSError:
                pass
            self._client = None

    def _new_link(self, now: float):
        self._decoder.reset()
        self._guard.reset()
        self._loss.clear()
        self._last_pc_seq = None
        self._last_heard = now

    # ------------------------------------------------------------------ the thread
    def _run(self) -> None:
        sel = self._sel = selectors.DefaultSelector()
        try:
            if self._listener is not None:
                sel.register(self._listener, selectors.EVENT_READ, "listen")
            if self._pty is not None:
                sel.register(self._pty[0], selectors.EVENT_READ, "pty")
            period = max(0.1 / self.speedup, 0.01)
            last = time.monotonic()
            next_tel = last + period
            while not self._stop.is_set():
                now = time.monotonic()
                for key, _ in sel.select(max(0.0, min(next_tel - now, 0.01))):
                    self._on_readable(key, time.monotonic())
                now = time.monotonic()
                with self._lock:
                    self._advance((now - last) * self.speedup, now)
                    last = now
                    if now >= next_tel:
                        next_tel = next_tel + period if now - next_tel < period else now + period
                        if self._client is not None or self._pty is not None:
                            self._send(self.telemetry(), now)
        except BaseException as exc:  # noqa: BLE001 - kept for close() and tests; the thread ends
            self.error = exc
        finally:
            try:
                sel.close()
            except Exception:  # noqa: BLE001
                pass
            self._close_io()

    def _on_readable(self, key, now: float) -> None:
        if key.data == "listen":
            try:
                conn, _ = self._listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            with self._lock:
                self._drop_client()  # the newest console takes over the radio
                conn.setblocking(False)
                conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                self._client = conn
                self._sel.register(conn, selectors.EVENT_READ, "client")
                self._new_link(now)
                self.counters["connections"] += 1
            return
        try:
            if key.data == "client":
                data = self._client.recv(4096) if self._client is not None else b""
                if not data:
                    with self._lock:
                        self._drop_client()
                    return
            else:
                data = os.read(self._pty[0], 4096)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            with self._lock:
                if key.data == "client":
                    self._drop_client()
            return
        with self._lock:
            for seq, msg in self._decoder.feed(data):
                self._receive(seq, msg, now)


__all__ = ["LOOPBACK", "MAX_SPEEDUP", "Twin", "TwinError"]
