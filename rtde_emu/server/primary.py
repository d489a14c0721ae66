"""Ports 30001/30002 (primary, secondary), their read-only copies 30011/30012, and 30013.

Thin adapters over ``protocol.primary``. 0.1 s after connect (``FIRST_MESSAGE_TICKS``): the
version message, then at once the first robot state (with KINEMATICS_INFO and
CONFIGURATION_DATA), then one robot state every 50 ticks (10 Hz), built from the same
controller snapshots RTDE streams. Each message is one transport
write. The primary ports (30001, 30011) also forward every robot message the controller
publishes after the connection was made (text, runtime exception, key, safety mode, popup,
error code); the secondary ports never do.

The writable ports take URScript text through :class:`ScriptIntakeMixin`. In local control
(``--local-control``) the controller refuses a script sent there and publishes error code C210
(controller/policy.py), which every 30001 client gets with the other robot messages, as on the
real controller. The read-only ports discard what they receive.
"""

from __future__ import annotations

import collections
import logging

from rtde_emu import versions
from rtde_emu.controller.policy import Entry, Refusal
from rtde_emu.physics.robots import RobotModel
from rtde_emu.protocol import primary
from rtde_emu.server.base import Hub
from rtde_emu.server.realtime import RealtimeConnection
from rtde_emu.server.script_port import ScriptIntakeMixin
from rtde_emu.state import MessageKind, RobotMessage, RobotState, SafetyMode

log = logging.getLogger(__name__)

STATE_PERIOD_TICKS = 50
"""500 Hz ticks per robot state message: 10 Hz."""
_SAFETY_KINDS = frozenset({MessageKind.SAFETY, MessageKind.ERROR_CODE})
_MOVING_SAFETY = frozenset({SafetyMode.NORMAL, SafetyMode.REDUCED})

FIRST_MESSAGE_TICKS = 50
"""Ticks between connect and the version message: a client that connects, sends a script and
closes at once must close before anything was sent to it, or its kernel resets the connection
and the script can be lost unread (see server/realtime.py)."""


def robot_info(model: RobotModel) -> primary.RobotInfo:
    """KINEMATICS_INFO / CONFIGURATION_DATA contents for a robot model."""
    eps = 0.0523  # PolyScope reports the joint range slightly beyond +-2 pi
    return primary.RobotInfo(
        dh_a=model.dh_a,
        dh_d=model.dh_d,
        dh_alpha=model.dh_alpha,
        dh_theta=model.dh_theta,
        q_min=tuple(q - eps for q in model.q_min),
        q_max=tuple(q + eps for q in model.q_max),
        qd_max=model.qd_max,
        qdd_max=model.qdd_max,
        v_joint_default=model.default_joint_speed,
        a_joint_default=model.default_joint_accel,
        v_tool_default=model.default_tool_speed,
        a_tool_default=model.default_tool_accel,
        robot_type=model.robot_type,
        robot_sub_type=model.robot_sub_type,
    )


class _SharedEncoding:
    """One encoding of each snapshot and each robot message for all 30001/30002 clients.

    Loop thread only. Encoding a robot state for every client separately cost 100 us per
    client and message: 400 clients at 10 Hz took half the loop (bench/storm.py). Entries are
    keyed by the snapshot's and message's identity (they are immutable and shared by all the
    clients of one robot), so robots in one process never mix.
    """

    def __init__(self) -> None:
        self._state: RobotState | None = None
        self._states: dict[tuple[primary.RobotInfo, bool, versions.PrimaryLayout], bytes] = {}
        self._messages: collections.OrderedDict[int, tuple[RobotMessage, bytes]] = (
            collections.OrderedDict()
        )

    def state(self, state: RobotState, info: primary.RobotInfo, *, static: bool,
              layout: versions.PrimaryLayout) -> bytes:  # fmt: skip
        if state is not self._state:
            self._state, self._states = state, {}
        key = (info, static, layout)
        data = self._states.get(key)
        if data is None:
            data = self._states[key] = primary.encode_state(
                state, info, static=static, layout=layout
            )
        return data

    def message(self, m: RobotMessage) -> bytes:
        entry = self._messages.get(id(m))
        if entry is None or entry[0] is not m:
            entry = self._messages[id(m)] = (m, primary.encode(primary.from_robot_message(m)))
            if len(self._messages) > 256:
                self._messages.popitem(last=False)
        return entry[1]


_SHARED = _SharedEncoding()


class PrimaryConnection(ScriptIntakeMixin):
    """30001: version, 10 Hz state, every robot message, script intake."""

    name = "primary"
    entry = Entry.PRIMARY
    robot_messages = True
    read_only = False

    def __init__(self, hub: Hub, *, urx_compat: bool = False) -> None:
        super().__init__(hub)
        self.urx_compat = urx_compat
        # what the state message holds on this software version (versions.py)
        self.layout = versions.primary_layout(
            hub.controller.software_version, urx_compat=urx_compat
        )
        self.info = robot_info(hub.controller.model)
        self._next_step = 0
        self._seq = 0
        self.dropped = 0

    def on_connect(self) -> None:
        c = self.controller
        self._seq = c.last_message_seq
        self._greeted = False
        self._next_step = c.snapshot().step + FIRST_MESSAGE_TICKS
        self.hub.subscribe(self, every_ticks=STATE_PERIOD_TICKS)

    def on_snapshot(self, state: RobotState) -> None:
        if not self._greeted:
            if state.step < self._next_step:
                return
            self._greet(state)
        if self.robot_messages and self.controller.last_message_seq > self._seq:
            # only what happened up to this snapshot: a message from a later tick would go out
            # beside state that does not show it yet
            msgs = [
                m
                for m in self.controller.drain_messages(self._seq)
                if m.timestamp < state.timestamp
            ]
            bracket = not self.paused and any(m.kind in _SAFETY_KINDS for m in msgs)
            if bracket and state.safety_mode not in _MOVING_SAFETY:
                # a stop: the state that shows it goes out before its messages, and after them
                # when the stop is over, so a client never acts on one source while the other is
                # stale (UR's client library reacts to a stop's error code by checking
                # RobotModeData, and to "not protective stopped" there by checking the safety
                # message)
                self._write_state(state)
            if msgs:
                self._seq = msgs[-1].seq
                if self.paused:  # the client does not read: its buffer must not grow
                    self.dropped += len(msgs)
                else:
                    for m in msgs:  # one write per message: naive clients parse one per read
                        self.write(_SHARED.message(m))
            if bracket:
                self._write_state(state)
                return
        if state.step < self._next_step:
            return
        if self.paused:
            self._next_step = state.step + STATE_PERIOD_TICKS
            self.dropped += 1
            return
        self._write_state(state)

    def _write_state(self, state: RobotState) -> None:
        self._next_step = state.step + STATE_PERIOD_TICKS
        self.write(_SHARED.state(state, self.info, static=False, layout=self.layout))

    def _greet(self, state: RobotState) -> None:
        """The version message, then at once the first state (with the static parts)."""
        self._greeted = True
        self.write(primary.encode_version(state.timestamp, self.controller.software_version))
        self.write(_SHARED.state(state, self.info, static=True, layout=self.layout))
        self._next_step = state.step + STATE_PERIOD_TICKS

    def data_received(self, data: bytes) -> None:
        if self.read_only:
            return
        super().data_received(data)

    def eof_received(self) -> bool | None:
        if self.read_only:
            return None
        return super().eof_received()

    def _refused(self, refusal: Refusal) -> None:
        # the controller publishes C210 in the next tick; it reaches this client with the
        # robot messages of that tick's snapshot, after the version message, which therefore
        # goes out now rather than FIRST_MESSAGE_TICKS after connect
        if not self._greeted:
            self._greet(self.controller.snapshot())
        super()._refused(refusal)


class SecondaryConnection(PrimaryConnection):
    """30002: version and 10 Hz state only; script intake."""

    name = "secondary"
    entry = Entry.SECONDARY
    robot_messages = False


class PrimaryReadOnlyConnection(PrimaryConnection):
    """30011: like 30001, script text ignored."""

    name = "primary-ro"
    read_only = True


class SecondaryReadOnlyConnection(SecondaryConnection):
    """30012: like 30002, script text ignored."""

    name = "secondary-ro"
    read_only = True


class RealtimeReadOnlyConnection(RealtimeConnection):
    """30013: the 500 Hz realtime stream of 30003; script text ignored."""

    name = "realtime-ro"

    def data_received(self, data: bytes) -> None:
        return None

    def eof_received(self) -> bool | None:
        return None
