"""The radio protocol: round trips, the CRC, the decoder's robustness, the replay rule."""

import math
import random
import struct

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from magswim.operator import protocol as P

ALL = [
    P.SetSpeed(300.0), P.SetSpeed(0.0), P.SetSpeed(6000.0), P.Stop(), P.EmergencyStop(), P.Ping(0), P.Ping(2**32 - 1),
    P.ReadStatus(),
    P.Telemetry(t_ms=123456, rpm_command=300.0, rpm_measured=281.3, battery_V=3.987, state_of_charge=0.9712,
                rssi_dBm=-60.5, packet_loss=0.0123, motor_current_mA=5.9, flags=P.FLAG_STALLED | P.FLAG_LOW_BATTERY),
    P.Telemetry(t_ms=0, rpm_command=0.0, rpm_measured=0.0, battery_V=0.0, state_of_charge=0.0, rssi_dBm=-150.0,
                packet_loss=1.0, motor_current_mA=6000.0, flags=P.FLAGS_MASK),
    P.Pong(7), P.Ack(5, True, 0), P.Ack(65535, False, P.REASON_OUT_OF_RANGE),
]


def test_crc_is_crc16_ccitt_false():
    assert P.crc16(b"123456789") == 0x29B1  # the catalogue's check value
    assert P.crc16(b"") == 0xFFFF


@pytest.mark.parametrize("msg", ALL, ids=lambda m: type(m).__name__)
def test_every_message_round_trips(msg):
    frame = P.encode(msg, 4242)
    assert len(frame) == P.frame_size(type(msg)) <= P.MAX_FRAME
    assert frame[0] == P.START and frame[1] == P.VERSION and frame[2] == msg.TYPE
    d = P.Decoder()
    assert d.feed(frame) == [(4242, msg)]
    assert not d.errors and d.skipped == 0 and d.buffered == 0


def test_every_message_type_has_a_test_and_fits_a_frame():
    assert {type(m) for m in ALL} == set(P.MESSAGES.values())
    assert max(P.PAYLOAD_SIZE.values()) <= P.MAX_PAYLOAD
    assert P.PAYLOAD_SIZE[P.Telemetry.TYPE] == 20


def test_values_are_fixed_point_little_endian():
    frame = P.encode(P.SetSpeed(300.0), 0x0102)
    assert frame[3:5] == b"\x02\x01"  # seq, little-endian
    assert struct.unpack("<H", frame[6:8])[0] == 3000  # 0.1 rpm steps
    assert P.SetSpeed(300.04).rpm == 300.0 and P.SetSpeed(300.06).rpm == 300.1  # rounded to the wire's step


@pytest.mark.parametrize("msg", ALL, ids=lambda m: type(m).__name__)
def test_crc_catches_every_single_bit_flip(msg):
    frame = P.encode(msg, 77)
    for i in range(len(frame)):
        for bit in range(8):
            bad = bytearray(frame)
            bad[i] ^= 1 << bit
            d = P.Decoder()
            got = d.feed(bytes(bad))
            assert got == [], (i, bit, got)
            assert sum(d.errors.values()) + d.skipped + d.buffered > 0


@pytest.mark.parametrize("kwargs,field", [
    (dict(rpm=-1.0), "SetSpeed.rpm"), (dict(rpm=6000.1), "SetSpeed.rpm"), (dict(rpm=math.nan), "SetSpeed.rpm"),
    (dict(rpm=math.inf), "SetSpeed.rpm"), (dict(rpm="300"), "SetSpeed.rpm"), (dict(rpm=True), "SetSpeed.rpm"),
])
def test_bad_values_are_refused_naming_field_value_and_range(kwargs, field):
    with pytest.raises(P.ProtocolError, match=field) as e:
        P.SetSpeed(**kwargs)
    assert "from 0 to 6000 rpm" in str(e.value) and "instead received" in str(e.value)


def test_other_bad_messages_and_sequence_numbers():
    with pytest.raises(P.ProtocolError, match="Ping.nonce"):
        P.Ping(-1)
    with pytest.raises(P.ProtocolError, match="Ping.nonce"):
        P.Ping(1.5)
    with pytest.raises(P.ProtocolError, match="Ack.reason"):
        P.Ack(1, True, P.REASON_OUT_OF_RANGE)
    with pytest.raises(P.ProtocolError, match="Ack.reason"):
        P.Ack(1, False, P.REASON_OK)
    with pytest.raises(P.ProtocolError, match="Telemetry.state_of_charge"):
        P.Telemetry(0, 0, 0, 3.7, 1.5, -60, 0, 0, 0)
    with pytest.raises(P.ProtocolError, match="Telemetry.flags"):
        P.Telemetry(0, 0, 0, 3.7, 1.0, -60, 0, 0, 0x100)
    for seq in (-1, 65536, 1.0, True, None):
        with pytest.raises(P.ProtocolError, match="seq"):
            P.encode(P.Stop(), seq)
    with pytest.raises(P.ProtocolError, match="message"):
        P.encode("not a message", 0)


def _frame(typ, payload, seq=1, version=P.VERSION, length=None):
    body = bytes([version, typ, seq & 0xFF, seq >> 8, len(payload) if length is None else length]) + payload
    crc = P.crc16(body)
    return bytes([P.START]) + body + bytes([crc & 0xFF, crc >> 8])


def test_decoder_refuses_bad_version_type_length_and_range_counting_each():
    d = P.Decoder()
    good = P.encode(P.Ping(9), 3)
    data = (_frame(P.Ping.TYPE, b"\0\0\0\0", version=2) + _frame(0x7F, b"") + _frame(P.Ping.TYPE, b"\0\0\0")
            + _frame(P.SetSpeed.TYPE, struct.pack("<H", 60001))  # 6000.1 rpm: CRC holds, range does not
            + _frame(P.Ack.TYPE, struct.pack("<HBB", 1, 2, 0))  # ok must be 0 or 1
            + good)
    assert d.feed(data) == [(3, P.Ping(9))]
    assert d.errors["version"] >= 1 and d.errors["type"] >= 1 and d.errors["length"] >= 1
    assert d.errors["range"] == 2
    assert d.buffered == 0


def test_decoder_survives_garbage_truncation_and_concatenation():
    rng = random.Random(1)
    frames = [(i, m) for i, m in enumerate(ALL * 5)]
    stream = bytearray()
    for seq, m in frames:
        stream += bytes(rng.randrange(256) for _ in range(rng.randrange(0, 30)))  # garbage between frames
        stream += P.encode(m, seq)
    d = P.Decoder()
    got = []
    i = 0
    while i < len(stream):  # random chunks: frames split anywhere, several in one chunk
        n = rng.randrange(1, 100)
        got += d.feed(bytes(stream[i:i + n]))
        assert d.buffered < P.MAX_FRAME
        i += n
    real = [g for g in got if g in frames]
    assert real == frames  # every frame found, in order (garbage may at most add a CRC-colliding extra)
    # a truncated frame yields nothing, and the next whole frame is still found
    d = P.Decoder()
    whole = P.encode(ALL[8], 1)
    assert d.feed(whole[:-3]) == []
    assert d.feed(P.encode(P.Stop(), 2)) == [(2, P.Stop())]


def test_decoder_never_raises_and_bounds_its_buffer():
    d = P.Decoder()
    assert d.feed(b"") == []
    assert d.feed(bytes([P.START]) * 100_000) == []
    assert d.buffered < P.MAX_FRAME
    assert d.feed(bytes(range(256)) * 4000) == []
    assert d.buffered < P.MAX_FRAME
    for bad in (None, "text", 12, [1, 2], object()):
        assert d.feed(bad) == []
    assert d.errors["input"] == 5
    assert d.feed(memoryview(P.encode(P.Stop(), 9))) == [(9, P.Stop())]


@settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck), database=None)
@given(st.lists(st.one_of(st.binary(max_size=80), st.sampled_from([P.encode(m, 5) for m in ALL])), max_size=12),
       st.integers(min_value=1, max_value=64))
def test_decoder_on_any_bytes(parts, chunk):
    stream = b"".join(parts)
    d = P.Decoder()
    out = []
    for i in range(0, len(stream), chunk):
        out += d.feed(stream[i:i + chunk])
        assert d.buffered < P.MAX_FRAME
    for seq, m in out:  # whatever came out is a valid message that encodes back to a frame
        assert isinstance(m, P.Message)
        assert P.Decoder().feed(P.encode(m, seq)) == [(seq, m)]


def test_replay_guard_ignores_a_sequence_number_seen_in_its_window():
    g = P.ReplayGuard(window=4)
    assert g.accept(1) and g.accept(2)
    assert not g.accept(1) and g.replays == 1  # the same frame twice: the second is ignored
    for s in (3, 4, 5, 6):
        assert g.accept(s)
    assert g.accept(1)  # 1 has left the window of 4
    g.reset()
    assert g.accept(6)
    with pytest.raises(P.ProtocolError):
        P.ReplayGuard(window=0)


def test_sequencer_wraps():
    s = P.Sequencer(65534)
    assert [s.next() for _ in range(3)] == [65534, 65535, 0]


def test_flag_names_and_message_table():
    assert P.flag_names(P.FLAG_FAILSAFE | P.FLAG_EMERGENCY) == ["failsafe", "emergency_stop"]
    table = {r["name"]: r for r in P.message_table()}
    assert table["Telemetry"]["payload_bytes"] == 20
    assert [f["name"] for f in table["Telemetry"]["fields"]][:3] == ["t_ms", "rpm_command", "rpm_measured"]
