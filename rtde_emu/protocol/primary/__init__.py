"""Primary (30001) and secondary (30002) client interfaces, PolyScope 5.x: sans-IO codec.

The package's modules: :mod:`.wire` (type numbers, headers, the sub-package tables),
:mod:`.messages` (the message classes and :func:`encode`), :mod:`.state` (snapshot ->
messages, what the server sends) and :mod:`.parser` (the client-side reader). The package
re-exports their public names, so callers use one namespace (``primary.encode_state``,
``primary.decode_all`` ...).

Theory of operation
-------------------
The controller writes binary messages; a client writes URScript text (handled by
:mod:`rtde_emu.protocol.script_intake`, re-exported here). Every message starts with a 5-byte
header, big-endian like everything else::

    int32  messageSize   (total length, these 4 bytes included)
    uint8  messageType   16 ROBOT_STATE, 20 ROBOT_MESSAGE, 25 PROGRAM_STATE_MESSAGE ...

A ROBOT_STATE message is a sequence of sub-packages, each with its own 5-byte header
(``int32 packageSize`` counting itself, ``uint8 packageType``). :data:`LAYOUTS` holds every
5.x sub-package as data: UR's field names and one precompiled ``struct.Struct`` each, so the
sizes are fixed by the table (RobotModeData 47 bytes, JointData 251, ... see
``PACKAGE_SIZES``). A ROBOT_MESSAGE carries ``uint64 timestamp, int8 source,
uint8 robotMessageType`` and then the sub-type's payload; strings at the end of a message run
to its end (no length prefix, no NUL).

Connection sequence on 30001/30002 (what :func:`encode_version` and :func:`encode_state`
serve): the version message first, then a ROBOT_STATE at 10 Hz. KINEMATICS_INFO and
CONFIGURATION_DATA go in the first state message of a connection (UR: "sent when leaving
initializing mode and/or if the kinematics configuration is changed"). Robot messages (text,
runtime exceptions, key, safety mode, popup, error code) go to 30001 only.

Invariants this package owns:

* every message it encodes is shorter than :data:`MAX_MESSAGE` (2000 bytes: python-urx drops
  longer ones and re-syncs on garbage); the whole first state message is 1393 bytes;
* the parser is the mirror of the encoder: :class:`PrimaryParser` turns bytes (whole, byte by
  byte, with trailing bytes) back into the same frozen dataclasses; incomplete input is
  ``NEED_DATA``, a size field below 5 or above :data:`MAX_PARSE` is a fatal
  :class:`~rtde_emu.protocol.errors.ProtocolError`;
* what a state message holds depends on the software version, and only through
  :func:`rtde_emu.versions.primary_layout` (one table for 3.0, 3.2, 5.0 and 5.9):
  a CB3 (3.x) sends the sub-packages 0-9 with the 46-byte RobotModeData (38 bytes before 3.2)
  and an 8-byte AdditionalInfo; ``urx_compat`` is the 5.x layout with the 46-byte
  RobotModeData for python-urx 0.11, which picks its layout by size and fails on 47.
  :data:`VARIANTS` holds the shorter sub-packages, keyed by (type, packageSize).

Sources: UR "Primary/Secondary Client Interface" (SW 5.9/5.10), URSim 5.8 and 5.24 captures
in ur_client_library's tests, a real 5.11 robot's bytes (UR forum).
"""

from __future__ import annotations

from rtde_emu.protocol.primary.messages import (
    ErrorCodeMessage,
    KeyMessage,
    PopupMessage,
    PrimaryMessage,
    RobotStateMessage,
    RuntimeExceptionMessage,
    SafetyModeMessage,
    SubPackage,
    TextMessage,
    UnknownMessage,
    UnknownRobotMessage,
    VersionMessage,
    encode,
)
from rtde_emu.protocol.primary.parser import (
    MAX_PARSE,
    NEED_DATA,
    PrimaryParser,
    Signal,
    decode_all,
)
from rtde_emu.protocol.primary.state import (
    RobotInfo,
    encode_state,
    encode_version,
    from_robot_message,
    state_packages,
)
from rtde_emu.protocol.primary.wire import (
    ADDITIONAL_INFO_3X,
    HEADER,
    LAYOUTS,
    MASTERBOARD_EUROMAP,
    MAX_MESSAGE,
    PACKAGE_SIZES,
    ROBOT_MODE_30,
    ROBOT_MODE_COMPAT,
    VARIANTS,
    MessageSource,
    MessageType,
    PackageLayout,
    PackageType,
    ReportLevel,
    RobotMessageType,
)
from rtde_emu.protocol.script_intake import (
    BareScript,
    ControlLine,
    ScriptProgram,
    ScriptReceiver,
)

__all__ = [
    "ADDITIONAL_INFO_3X",
    "HEADER",
    "LAYOUTS",
    "MASTERBOARD_EUROMAP",
    "MAX_MESSAGE",
    "MAX_PARSE",
    "NEED_DATA",
    "PACKAGE_SIZES",
    "ROBOT_MODE_30",
    "ROBOT_MODE_COMPAT",
    "VARIANTS",
    "BareScript",
    "ControlLine",
    "ErrorCodeMessage",
    "KeyMessage",
    "MessageSource",
    "MessageType",
    "PackageLayout",
    "PackageType",
    "PopupMessage",
    "PrimaryMessage",
    "PrimaryParser",
    "ReportLevel",
    "RobotInfo",
    "RobotMessageType",
    "RobotStateMessage",
    "RuntimeExceptionMessage",
    "SafetyModeMessage",
    "ScriptProgram",
    "ScriptReceiver",
    "Signal",
    "SubPackage",
    "TextMessage",
    "UnknownMessage",
    "UnknownRobotMessage",
    "VersionMessage",
    "decode_all",
    "encode",
    "encode_state",
    "encode_version",
    "from_robot_message",
    "state_packages",
]
