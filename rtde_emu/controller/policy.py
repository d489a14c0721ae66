"""Local and remote control: which client entries may start things on the robot.

Theory of operation
-------------------
An e-series controller with Remote Control enabled in its settings is either in *remote
control* (network clients command the robot) or in *local control* (the pendant does; the
emulator's ``--local-control``). In local control:

* URScript text and the primary interface's control lines (``power on``, ``set robotmode
  run`` ...) sent to 30001, 30002 or 30003 are refused. The controller reports it as error code
  C210 on the primary interface (ROBOT_COMM, WARNING level), so every 30001 client and the log
  see it: 30002 and 30003 have no message channel of their own.
* The dashboard's remote-only commands (``load``, ``play``, ``power on`` ... marked in
  ``protocol.dashboard.COMMANDS``) are answered with the dashboard's refusal line; nothing is
  published (the reply is the client's answer).
* RTDE (30004) is not affected: it starts no programs, and its registers and outputs stay
  writable in local control, as on the real controller.

With Remote Control disabled in the settings (URSim's default, ``--remote-control-disabled``)
nothing is refused, and ``is in remote control`` answers false.

Every entry asks :meth:`ControlPolicy.refusal`, through :meth:`Controller.admit`, before it
hands anything to the controller; the servers only translate the answer into their channel.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

LOCAL_CONTROL_CODE = 210
"""C210: a script or command from a remote connection while the robot is in local control."""
LOCAL_CONTROL_TEXT = "The robot is in local control: script from a remote connection refused"


class Entry(enum.Enum):
    """Where a client's request enters the controller."""

    PRIMARY = "primary (30001)"
    SECONDARY = "secondary (30002)"
    REALTIME = "realtime (30003)"
    SCRIPT_OVERFLOW = "script port over its connection limit (30001-30003)"
    DASHBOARD = "dashboard (29999)"

    @property
    def reports_on_primary(self) -> bool:
        """Refusals from this entry are published as C210 for the primary interface."""
        return self is not Entry.DASHBOARD


@dataclass(frozen=True, slots=True)
class Refusal:
    """Why the controller will not take a request (the servers translate it)."""

    entry: Entry
    what: str  # the request, for the log: "script 120 bytes", "play", "power on"
    code: int = LOCAL_CONTROL_CODE
    text: str = LOCAL_CONTROL_TEXT

    @property
    def published(self) -> bool:
        """Also published as a robot message (error code C210), seen by every 30001 client."""
        return self.entry.reports_on_primary


class ControlPolicy:
    """The local/remote control state and the one decision made from it."""

    def __init__(self, *, remote_control: bool = True, enabled: bool = True) -> None:
        self.remote_control = remote_control
        self.enabled = enabled  # Settings > System > Remote Control
        # the dashboard's operational mode: "MANUAL" or "AUTOMATIC" once set, "NONE" when the
        # password-protected setting decides (UR: "clear operational mode")
        self.operational_mode = "NONE"

    def set_operational_mode(self, mode: str) -> bool:
        """``set operational mode manual|automatic``; False for any other mode."""
        if mode.lower() not in ("manual", "automatic"):
            return False
        self.operational_mode = mode.upper()
        return True

    @property
    def in_remote_control(self) -> bool:
        """What the dashboard's ``is in remote control`` answers."""
        return self.remote_control and self.enabled

    def refusal(self, entry: Entry, what: str) -> Refusal | None:
        """None if ``what`` from ``entry`` may go ahead, else why not."""
        if self.remote_control or not self.enabled:
            return None
        return Refusal(entry, what)
