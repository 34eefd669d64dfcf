"""Operating the robot: the paper's PC interface (Sec. IV), made for today.

- :mod:`~magswim.operator.protocol`: the framed binary radio protocol (messages, CRC, decoder,
  the replay rule).
- :mod:`~magswim.operator.twin`: the digital twin, a simulated robot speaking the protocol over
  loopback TCP or a pseudo-terminal.
- :mod:`~magswim.operator.link`: transports and :class:`RobotLink`, the console's connection
  (commands checked against the motor's limits, heartbeat, telemetry history, alarms).
- :mod:`~magswim.operator.predict`: the flap model's predictions at a commanded speed.
- :mod:`~magswim.operator.session`: session logs to CSV, and their replay.

Importing this package loads no numba: the flap model is solved (through
:func:`magswim.simulate`) only when a twin or a predictor first needs its load. docs/protocol.md
describes the protocol and the twin's models.
"""

from .link import CommandError, CommandRecord, LinkError, RobotLink, Transport, open_transport
from .predict import ModelError, ModelPredictor
from .protocol import (Ack, Decoder, EmergencyStop, Ping, Pong, ProtocolError, ReadStatus, ReplayGuard, SetSpeed,
                       Stop, Telemetry, encode)
from .session import Replayer, SessionError, SessionLog, replay
from .twin import Twin, TwinError

__all__ = [
    "Ack", "CommandError", "CommandRecord", "Decoder", "EmergencyStop", "LinkError", "ModelError", "ModelPredictor",
    "Ping", "Pong", "ProtocolError", "ReadStatus", "Replayer", "ReplayGuard", "RobotLink", "SessionError",
    "SessionLog", "SetSpeed", "Stop", "Telemetry", "Transport", "Twin", "TwinError", "encode", "open_transport",
    "replay",
]
