"""The robot's radio protocol: small binary frames a CC2430-class microcontroller can parse.

Frame (all multi-byte fields little-endian; docs/protocol.md has the tables)::

    0      1        2     3..4      5        6 .. 6+n-1   6+n .. 6+n+1
    START  VERSION  TYPE  SEQ(u16)  LEN (n)  PAYLOAD      CRC-16/CCITT (u16)

``START`` is 0xA5, ``VERSION`` 1. The CRC (CRC-16/CCITT-FALSE: polynomial 0x1021, initial value
0xFFFF, no reflection, no final XOR) covers VERSION to the end of the payload. Every message type
has a fixed payload length; a frame is at most :data:`MAX_FRAME` = 64 bytes. Payload fields are
fixed-point integers (e.g. rpm in 0.1 rpm steps); each field has a range, and a frame whose
field lies outside it is refused.

Messages are frozen dataclasses whose values are checked (and rounded to the wire's resolution)
when they are made, so any message that exists can be encoded. :class:`Decoder` turns a byte
stream back into ``(seq, message)`` pairs: it hunts for the start byte after garbage, refuses
bad versions, types, lengths, CRCs and out-of-range values (counting each in
:attr:`Decoder.errors`), never raises on any input and keeps at most one partial frame between
calls. :class:`ReplayGuard` is the link layer's rule for sequence numbers: a frame whose
sequence number was seen among the last ``window`` accepted frames is ignored.

Pure Python, no numpy, no numba: importable on any machine the console runs on.
"""

from __future__ import annotations

import collections
import math
import numbers
import struct
import threading
from dataclasses import dataclass
from typing import ClassVar

from ..errors import MagswimError, _quote

START = 0xA5
VERSION = 1
#: bytes before the payload: start, version, type, seq (2), length
HEADER = 6
#: CRC bytes after the payload
CRC_SIZE = 2
#: the longest frame [bytes]
MAX_FRAME = 64
#: the longest payload [bytes]
MAX_PAYLOAD = MAX_FRAME - HEADER - CRC_SIZE
#: sequence numbers are 16-bit and wrap
SEQ_MODULO = 1 << 16

# ---------------------------------------------------------------- flags (Telemetry.flags)
FLAG_STALLED = 0x01  # the motor stalled (load above the available torque); the drive was cut
FLAG_LOW_BATTERY = 0x02  # state of charge below 20 % or terminal voltage below 3.4 V
FLAG_FAILSAFE = 0x04  # the robot stopped the motor itself: it heard nothing from the PC for link_timeout_s
FLAG_EMERGENCY = 0x08  # an emergency stop is latched (a Stop command clears it)
FLAG_BATTERY_CUTOFF = 0x10  # the battery reached its cut-off voltage: the motor is off
FLAG_NAMES = {FLAG_STALLED: "stalled", FLAG_LOW_BATTERY: "low_battery", FLAG_FAILSAFE: "failsafe",
              FLAG_EMERGENCY: "emergency_stop", FLAG_BATTERY_CUTOFF: "battery_cutoff"}
FLAGS_MASK = sum(FLAG_NAMES)

# ---------------------------------------------------------------- Ack reasons
REASON_OK = 0
REASON_OUT_OF_RANGE = 1  # SetSpeed above the motor's maximum speed
REASON_EMERGENCY_LATCHED = 2  # SetSpeed while an emergency stop is latched (send Stop first)
REASON_BATTERY_CUTOFF = 3  # SetSpeed while the battery is at its cut-off voltage
REASON_UNSUPPORTED = 4  # a message the robot does not act on
REASONS = {REASON_OK: "ok", REASON_OUT_OF_RANGE: "rpm above the motor's maximum speed",
           REASON_EMERGENCY_LATCHED: "emergency stop latched (send stop to clear it)",
           REASON_BATTERY_CUTOFF: "battery at its cut-off voltage", REASON_UNSUPPORTED: "message not supported"}


class ProtocolError(MagswimError, ValueError):
    """A message or frame value is not allowed (the message names the field, the value and the range)."""


def flag_names(flags: int) -> list[str]:
    """The names of the bits set in a Telemetry ``flags`` value."""
    return [name for bit, name in FLAG_NAMES.items() if flags & bit]


# ---------------------------------------------------------------- CRC-16/CCITT-FALSE
def _crc_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


_CRC_TABLE = _crc_table()


def crc16(data, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (polynomial 0x1021, init 0xFFFF; ``crc16(b"123456789") == 0x29B1``)."""
    t = _CRC_TABLE
    for b in data:
        crc = ((crc << 8) & 0xFFFF) ^ t[(crc >> 8) ^ b]
    return crc


# ---------------------------------------------------------------- message fields
@dataclass(frozen=True)
class Field:
    """One payload field: struct code, fixed-point divisor (value = raw / div), range, unit."""

    name: str
    code: str  # struct code: B H h I
    div: int  # 0: an integer field (no scaling); 1..: value = raw / div
    lo: float
    hi: float
    unit: str
    doc: str

    @property
    def step(self) -> float:
        return 1.0 / self.div if self.div else 1.0


def _check(cls_name: str, f: Field, value):
    """The value of field ``f`` checked (and rounded to the wire's step), or ProtocolError."""
    where = f"{cls_name}.{f.name}"
    unit = f" {f.unit}" if f.unit else ""
    if f.code == "?":
        if not isinstance(value, bool):
            raise ProtocolError(f"{where}: must be True or False; instead received {_quote(value)}")
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        kind = "an integer" if not f.div else "a number"
        raise ProtocolError(f"{where}: must be {kind} from {f.lo:g} to {f.hi:g}{unit}; instead received {_quote(value)}")
    if not f.div:
        if not isinstance(value, numbers.Integral) or not f.lo <= value <= f.hi:
            raise ProtocolError(f"{where}: must be an integer from {f.lo:g} to {f.hi:g}{unit}; "
                                f"instead received {_quote(value)}")
        return int(value)
    v = float(value)
    if not math.isfinite(v) or not f.lo <= v <= f.hi:
        raise ProtocolError(f"{where}: must be a number from {f.lo:g} to {f.hi:g}{unit} (steps of {f.step:g}); "
                            f"instead received {_quote(value)}")
    return round(v * f.div) / f.div


class Message:
    """Base of every message: ``TYPE`` (the frame's type byte) and ``FIELDS`` (the payload)."""

    TYPE: ClassVar[int]
    FIELDS: ClassVar[tuple[Field, ...]] = ()
    #: "pc" (PC -> robot) or "robot" (robot -> PC)
    SENDER: ClassVar[str]

    def __post_init__(self):
        for f in self.FIELDS:
            object.__setattr__(self, f.name, _check(type(self).__name__, f, getattr(self, f.name)))
        self._check_more()

    def _check_more(self) -> None:
        pass

    @classmethod
    def _struct(cls) -> struct.Struct:
        return _STRUCTS[cls]

    def payload(self) -> bytes:
        vals = []
        for f in self.FIELDS:
            v = getattr(self, f.name)
            vals.append(int(v) if not f.div else int(round(v * f.div)))
        return self._struct().pack(*vals)

    @classmethod
    def from_payload(cls, payload: bytes) -> "Message":
        raw = cls._struct().unpack(payload)
        kw = {}
        for f, r in zip(cls.FIELDS, raw):
            if f.code == "?":
                if r not in (0, 1):
                    raise ProtocolError(f"{cls.__name__}.{f.name}: must be 0 or 1 on the wire; instead received {r}")
                kw[f.name] = bool(r)
            else:
                kw[f.name] = r / f.div if f.div else r
        return cls(**kw)


_RPM = dict(div=10, lo=0.0, hi=6000.0, unit="rpm")


@dataclass(frozen=True)
class SetSpeed(Message):
    """PC -> robot: run the spindle at ``rpm`` (answered by :class:`Ack`)."""

    rpm: float
    TYPE: ClassVar[int] = 0x01
    SENDER: ClassVar[str] = "pc"
    FIELDS: ClassVar = (Field("rpm", "H", doc="commanded spindle speed", **_RPM),)


@dataclass(frozen=True)
class Stop(Message):
    """PC -> robot: stop the motor (and clear a latched emergency stop; answered by :class:`Ack`)."""

    TYPE: ClassVar[int] = 0x02
    SENDER: ClassVar[str] = "pc"


@dataclass(frozen=True)
class EmergencyStop(Message):
    """PC -> robot: cut the motor now and latch: SetSpeed is refused until a Stop (answered by :class:`Ack`)."""

    TYPE: ClassVar[int] = 0x03
    SENDER: ClassVar[str] = "pc"


@dataclass(frozen=True)
class Ping(Message):
    """PC -> robot: heartbeat; the robot answers :class:`Pong` with the same nonce."""

    nonce: int
    TYPE: ClassVar[int] = 0x04
    SENDER: ClassVar[str] = "pc"
    FIELDS: ClassVar = (Field("nonce", "I", 0, 0, 2**32 - 1, "", "echoed in the Pong"),)


@dataclass(frozen=True)
class ReadStatus(Message):
    """PC -> robot: ask for a :class:`Telemetry` now."""

    TYPE: ClassVar[int] = 0x05
    SENDER: ClassVar[str] = "pc"


@dataclass(frozen=True)
class Telemetry(Message):
    """Robot -> PC: the robot's state, sent at 10 Hz and on :class:`ReadStatus`."""

    t_ms: int
    rpm_command: float
    rpm_measured: float
    battery_V: float
    state_of_charge: float
    rssi_dBm: float
    packet_loss: float
    motor_current_mA: float
    flags: int
    TYPE: ClassVar[int] = 0x81
    SENDER: ClassVar[str] = "robot"
    FIELDS: ClassVar = (
        Field("t_ms", "I", 0, 0, 2**32 - 1, "ms", "robot clock (wraps after 49.7 days)"),
        Field("rpm_command", "H", doc="speed the motor is commanded to", **_RPM),
        Field("rpm_measured", "H", doc="measured spindle speed (back-EMF)", **_RPM),
        Field("battery_V", "H", 1000, 0.0, 60.0, "V", "battery terminal voltage"),
        Field("state_of_charge", "H", 10000, 0.0, 1.0, "1", "battery state of charge"),
        Field("rssi_dBm", "h", 10, -150.0, 20.0, "dBm", "received signal strength of the PC's frames"),
        Field("packet_loss", "H", 10000, 0.0, 1.0, "1", "fraction of the PC's frames lost, last 100 expected"),
        Field("motor_current_mA", "H", 10, 0.0, 6000.0, "mA", "motor current drawn from the battery"),
        Field("flags", "H", 0, 0, FLAGS_MASK, "", "status bits (FLAG_*)"),
    )

    def _check_more(self) -> None:
        if self.flags & ~FLAGS_MASK:
            raise ProtocolError(f"Telemetry.flags: must use only the bits {FLAGS_MASK:#x}; instead received {self.flags:#x}")

    @property
    def flag_names(self) -> list[str]:
        return flag_names(self.flags)

    def has(self, flag: int) -> bool:
        return bool(self.flags & flag)


@dataclass(frozen=True)
class Pong(Message):
    """Robot -> PC: answer to :class:`Ping`."""

    nonce: int
    TYPE: ClassVar[int] = 0x82
    SENDER: ClassVar[str] = "robot"
    FIELDS: ClassVar = (Field("nonce", "I", 0, 0, 2**32 - 1, "", "the Ping's nonce"),)


@dataclass(frozen=True)
class Ack(Message):
    """Robot -> PC: a command was carried out (``ok``) or refused (``reason``, :data:`REASONS`)."""

    seq: int
    ok: bool
    reason: int = REASON_OK
    TYPE: ClassVar[int] = 0x83
    SENDER: ClassVar[str] = "robot"
    FIELDS: ClassVar = (
        Field("seq", "H", 0, 0, SEQ_MODULO - 1, "", "sequence number of the command answered"),
        Field("ok", "?", 0, 0, 1, "", "carried out"),
        Field("reason", "B", 0, 0, max(REASONS), "", "why not (REASON_*); 0 when ok"),
    )

    def _check_more(self) -> None:
        if self.ok != (self.reason == REASON_OK):
            raise ProtocolError(f"Ack.reason: must be 0 exactly when ok is True; instead received ok={self.ok}, "
                                f"reason={self.reason}")

    @property
    def reason_text(self) -> str:
        return REASONS.get(self.reason, f"reason {self.reason}")


#: every message type, by its type byte
MESSAGES: dict[int, type[Message]] = {c.TYPE: c for c in (SetSpeed, Stop, EmergencyStop, Ping, ReadStatus,
                                                         Telemetry, Pong, Ack)}
_STRUCTS = {c: struct.Struct("<" + "".join("B" if f.code == "?" else f.code for f in c.FIELDS)) for c in MESSAGES.values()}
#: payload length of each type
PAYLOAD_SIZE = {t: _STRUCTS[c].size for t, c in MESSAGES.items()}
assert max(PAYLOAD_SIZE.values()) <= MAX_PAYLOAD
_START_BYTE = bytes([START])


def encode(msg: Message, seq: int) -> bytes:
    """The frame of ``msg`` with sequence number ``seq`` (0 to 65535)."""
    if not isinstance(msg, Message) or type(msg) not in _STRUCTS:
        raise ProtocolError(f"message: must be one of {', '.join(c.__name__ for c in MESSAGES.values())}; "
                            f"instead received {_quote(msg)}")
    if isinstance(seq, bool) or not isinstance(seq, numbers.Integral) or not 0 <= seq < SEQ_MODULO:
        raise ProtocolError(f"seq: must be an integer from 0 to {SEQ_MODULO - 1}; instead received {_quote(seq)}")
    payload = msg.payload()
    body = bytes([VERSION, msg.TYPE, seq & 0xFF, seq >> 8, len(payload)]) + payload
    crc = crc16(body)
    return _START_BYTE + body + bytes([crc & 0xFF, crc >> 8])


def frame_size(msg_type: type[Message]) -> int:
    """Bytes in a frame of ``msg_type``."""
    return HEADER + PAYLOAD_SIZE[msg_type.TYPE] + CRC_SIZE


class Decoder:
    """Bytes in, ``(seq, message)`` out. Never raises on any input; keeps at most one partial frame.

    ``errors`` counts refused frames by reason: ``version``, ``type``, ``length`` (not the type's
    payload length), ``crc``, ``range`` (a CRC-valid frame with a value outside its field's
    range), and ``input`` (``feed`` given something that is not bytes). ``skipped`` counts bytes
    dropped while hunting for a start byte; ``frames`` the frames decoded. After a refused frame
    the hunt restarts one byte after its start byte, so a real frame hidden behind a false start
    is still found.
    """

    #: bytes a feed processes at a time (bounds the working buffer for a huge input)
    CHUNK = 4096

    def __init__(self):
        self._buf = bytearray()
        self.errors: collections.Counter = collections.Counter()
        self.skipped = 0
        self.frames = 0

    @property
    def buffered(self) -> int:
        """Bytes held back waiting for the rest of a frame (always < MAX_FRAME)."""
        return len(self._buf)

    def reset(self) -> None:
        """Forget a partial frame (after a reconnect)."""
        self._buf.clear()

    def feed(self, data) -> list[tuple[int, Message]]:
        """Decode ``data`` (bytes, bytearray or memoryview) after what earlier feeds left."""
        try:
            view = memoryview(data).cast("B")
        except (TypeError, ValueError):
            self.errors["input"] += 1
            return []
        out: list[tuple[int, Message]] = []
        for k in range(0, len(view), self.CHUNK):
            self._buf += view[k:k + self.CHUNK]
            self._scan(out)
        return out

    def _scan(self, out) -> None:
        buf = self._buf
        n = len(buf)
        i = 0
        while True:
            j = buf.find(_START_BYTE, i)
            if j < 0:
                self.skipped += n - i
                i = n
                break
            self.skipped += j - i
            i = j
            if n - i < HEADER:
                break
            ver, typ, ln = buf[i + 1], buf[i + 2], buf[i + 5]
            if ver != VERSION:
                self.errors["version"] += 1
                i += 1
                continue
            cls = MESSAGES.get(typ)
            if cls is None:
                self.errors["type"] += 1
                i += 1
                continue
            if ln != PAYLOAD_SIZE[typ]:
                self.errors["length"] += 1
                i += 1
                continue
            end = i + HEADER + ln + CRC_SIZE
            if n < end:
                break
            if crc16(memoryview(buf)[i + 1:i + HEADER + ln]) != buf[end - 2] | (buf[end - 1] << 8):
                self.errors["crc"] += 1
                i += 1
                continue
            try:
                msg = cls.from_payload(bytes(buf[i + HEADER:i + HEADER + ln]))
            except (ProtocolError, struct.error, ValueError, TypeError):
                self.errors["range"] += 1
                i = end  # a genuine frame (its CRC holds) with a value out of range: skip it whole
                continue
            out.append((buf[i + 3] | (buf[i + 4] << 8), msg))
            self.frames += 1
            i = end
        del buf[:i]


class ReplayGuard:
    """The sequence-number rule: a frame whose sequence number is among the last ``window``
    accepted ones is a replay (a duplicate from the radio, or a recorded frame sent again) and is
    ignored. ``reset()`` after a reconnect or a silence longer than the link timeout (the peer
    may have restarted its counter)."""

    def __init__(self, window: int = 64):
        if isinstance(window, bool) or not isinstance(window, int) or not 1 <= window <= 4096:
            raise ProtocolError(f"window: must be an integer from 1 to 4096; instead received {_quote(window)}")
        self.window = window
        self._recent: collections.deque = collections.deque()
        self._seen: set[int] = set()
        self.replays = 0

    def accept(self, seq: int) -> bool:
        """True (and remember ``seq``) when ``seq`` was not seen in the window; False for a replay."""
        if seq in self._seen:
            self.replays += 1
            return False
        self._recent.append(seq)
        self._seen.add(seq)
        if len(self._recent) > self.window:
            self._seen.discard(self._recent.popleft())
        return True

    def reset(self) -> None:
        self._recent.clear()
        self._seen.clear()


class Sequencer:
    """Sequence numbers for one sender: 0, 1, ..., 65535, 0, ... (thread-safe enough: one lock)."""

    def __init__(self, start: int = 0):
        self._next = int(start) % SEQ_MODULO
        self._lock = threading.Lock()

    def next(self) -> int:
        with self._lock:
            s = self._next
            self._next = (s + 1) % SEQ_MODULO
            return s


def message_table() -> list[dict]:
    """Every message and field (for docs and the web app): type, sender, payload size, fields."""
    rows = []
    for t, c in MESSAGES.items():
        rows.append({"type": t, "name": c.__name__, "sender": c.SENDER, "payload_bytes": PAYLOAD_SIZE[t],
                     "fields": [{"name": f.name, "wire": f.code, "step": f.step, "lo": f.lo, "hi": f.hi,
                                 "unit": f.unit, "doc": f.doc} for f in c.FIELDS]})
    return rows


__all__ = [
    "Ack", "CRC_SIZE", "Decoder", "EmergencyStop", "FLAGS_MASK", "FLAG_BATTERY_CUTOFF", "FLAG_EMERGENCY", "FLAG_FAILSAFE",
    "FLAG_LOW_BATTERY", "FLAG_NAMES", "FLAG_STALLED", "HEADER", "MAX_FRAME", "MAX_PAYLOAD", "MESSAGES", "Message",
    "PAYLOAD_SIZE", "Ping", "Pong", "ProtocolError", "REASONS", "REASON_BATTERY_CUTOFF", "REASON_EMERGENCY_LATCHED",
    "REASON_OK", "REASON_OUT_OF_RANGE", "REASON_UNSUPPORTED", "ReadStatus", "ReplayGuard", "SEQ_MODULO", "START",
    "Sequencer", "SetSpeed", "Stop", "Telemetry", "VERSION", "crc16", "encode", "flag_names", "frame_size",
    "message_table",
]
