"""The robot's start state: the pose and the installation it boots with, and returns to on reset.

Theory of operation
-------------------
A controller boots in a *start state*: joints (the home pose, ``--start-q`` or the IK
solution of ``--start-pose``), TCP offset, payload (mass and centre of gravity), the
gravity direction of its mounting and the tool output voltage. The scene may give TCP and
payload (``rtde_emu:tcp``, ``rtde_emu:payload``, physics/mujoco_plant.py); a PolyScope
``.installation`` (``--installation``) overrides them. :func:`resolve_start` computes the
start state once, before the first tick; ``emu reset`` (``Controller.reset``) puts the robot
back into it.

*The installation file.* PolyScope 5 saves ``<name>.installation`` as gzipped XML (PolyScope
3 too); this module reads gzip and plain XML. Elements read, as in UR's own files (UR's client
library's ``tests/resources/dockerursim/programs/{e-series,cb3}/default.installation``,
PolyScope 5.1 and 3.12):

* ``TCPSettings`` (PolyScope 3) or ``com.ur.view.tcp.domain.TCPSettingsImpl`` (5.x): attribute
  ``activePose`` names the active TCP among ``availablePoses/tcp`` (``name``, ``offset="x, y,
  z, rx, ry, rz"``); ``toolPayload`` is the payload mass in kg.
* the payload's centre of gravity: an attribute ``toolPayloadCenterOfGravity`` (or
  ``centerOfGravity``) of the TCP settings, or a ``PayloadSettings`` element with ``Payload``
  entries (``name``, ``mass``, ``centerOfGravity``; the one named by ``activePayload``, else the
  one with ``defaultPayload="true"``), as later PolyScope 5 versions keep named payloads. UR's
  public sample files have no centre of gravity, so these names are not checked against a
  file saved by PolyScope: a file without them boots with the centre of gravity at the flange.
* mounting: ``WorldtoMarshal`` (under ``GeomFeatures`` or ``Features``) with ``baseAngle`` and
  ``tiltAngle`` in radians. The gravity direction in the base frame (what URScript's
  ``set_gravity`` sets and RTDE's ``target_gravity`` shows) is taken as the world's up,
  ``(0, 0, 9.82)``, seen from a base tilted by ``tiltAngle`` after a rotation ``baseAngle``
  about its own z: ``9.82 (sin t sin b, sin t cos b, cos t)``. Floor (tilt 0) and ceiling
  (tilt pi) mounts are unambiguous; for a wall mount the axis convention of PolyScope's
  mounting screen is not publicly documented and this is the emulator's reading. The
  simulation's own gravity stays the scene's.
* tool output voltage: attribute ``toolOutputVoltage`` of ``<Installation>`` (5.x: ``0``,
  ``12``, ``24``) or of ``ToolCommSettings`` (3.x: ``ZERO``, ``TWELVE``, ``TWENTY_FOUR``).
* I/O names: ``IOs/*Names`` (``value="a, , c"``): kept for the banner and tools; nothing else
  uses them.

Everything else (safety settings, URCap contributions, features) is ignored. A file that is
not gzip or XML, whose root is not ``<Installation>``, that has a DOCTYPE (PolyScope writes
none), or whose values above are malformed (not six numbers, not finite, a negative mass, an
active TCP it does not define) is refused with a message naming the file and what is wrong.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from rtde_emu.physics import kinematics as kin
from rtde_emu.physics.robots import RobotModel

GRAVITY = 9.82
"""m/s^2, the magnitude PolyScope writes into ``set_gravity`` (and URScript's default)."""
MAX_INSTALLATION_BYTES = 16 * 1024 * 1024
_VOLTAGE_NAMES = {"ZERO": 0, "TWELVE": 12, "TWENTY_FOUR": 24, "0": 0, "12": 12, "24": 24}


class StartStateError(ValueError):
    """A start pose or installation the robot cannot boot with (the message says why)."""


@dataclass(frozen=True, slots=True)
class Installation:
    """What an ``.installation`` file gives the robot (None: the file does not say)."""

    source: str
    tcp_name: str | None = None
    tcp: tuple[float, ...] | None = None
    payload_mass: float | None = None
    payload_cog: tuple[float, float, float] | None = None
    mounting: tuple[float, float] | None = None  # (baseAngle, tiltAngle), rad
    tool_voltage: int | None = None
    io_names: dict[str, dict[int, str]] = field(default_factory=dict)

    @property
    def gravity(self) -> tuple[float, float, float] | None:
        """The gravity direction ``set_gravity`` takes for this mounting (None: not given)."""
        if self.mounting is None:
            return None
        return gravity_of_mounting(*self.mounting)


@dataclass(frozen=True, slots=True)
class StartState:
    """The state a controller boots in and ``emu reset`` returns to (beyond the defaults)."""

    q: tuple[float, ...]
    tcp: tuple[float, ...] = (0.0,) * 6
    payload: float = 0.0
    payload_cog: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gravity: tuple[float, float, float] = (0.0, 0.0, GRAVITY)
    tool_voltage: int = 24
    installation: Installation | None = None
    payload_declared: bool = False  # by the scene or the installation (else: the tool's own)


def gravity_of_mounting(base_angle: float, tilt_angle: float) -> tuple[float, float, float]:
    """``set_gravity`` direction of a base rotated by ``base_angle`` and tilted by
    ``tilt_angle`` (radians; see the module docstring for the convention)."""
    st, ct = math.sin(tilt_angle), math.cos(tilt_angle)
    sb, cb = math.sin(base_angle), math.cos(base_angle)
    g = (GRAVITY * st * sb, GRAVITY * st * cb, GRAVITY * ct)
    return tuple(0.0 if abs(v) < 1e-12 else v for v in g)  # type: ignore[return-value]


# ---------------------------------------------------------------------- joints and poses
def check_start_q(
    model: RobotModel, q: Sequence[float], what: str = "--start-q"
) -> tuple[float, ...]:
    """Six finite joint angles within ``model``'s joint limits, else :class:`StartStateError`."""
    values = list(q)
    if len(values) != 6:
        raise StartStateError(f"{what} needs 6 joint angles (rad), got {len(values)}")
    try:
        v = [float(x) for x in values]
    except (TypeError, ValueError):
        raise StartStateError(f"{what}: not numbers: {values}") from None
    if not all(math.isfinite(x) for x in v):
        raise StartStateError(f"{what}: joint angles must be finite, got {v}")
    for i, x in enumerate(v):
        if i == 5 and model.wrist3_unlimited:
            continue
        lo, hi = model.q_min[i], model.q_max[i]
        if not lo - 1e-9 <= x <= hi + 1e-9:
            raise StartStateError(
                f"{what}: joint {i} ({x:g} rad) is outside the {model.name}'s limits "
                f"[{lo:g}, {hi:g}] rad"
            )
    return tuple(v)


def solve_start_pose(
    model: RobotModel, pose: Sequence[float], tcp: Sequence[float], home: Sequence[float]
) -> tuple[float, ...]:
    """The joints that put the TCP at ``pose`` (base frame), nearest the home pose."""
    p = list(pose)
    if len(p) != 6 or not all(math.isfinite(float(x)) for x in p):
        raise StartStateError(f"--start-pose needs 6 finite numbers x y z rx ry rz, got {p}")
    q = kin.ik_nearest(model, [float(x) for x in p], list(home), tcp=list(tcp))
    text = "p[" + ", ".join(f"{float(x):g}" for x in p) + "]"
    if q is None:
        raise StartStateError(
            f"--start-pose {text} is not reachable by the {model.name} "
            f"(reach {model.reach_m:g} m) with TCP offset {list(tcp)}: no inverse kinematics "
            "solution"
        )
    return check_start_q(model, q.tolist(), f"--start-pose {text}")


def resolve_start(
    model: RobotModel,
    home: Sequence[float],
    *,
    start_q: Sequence[float] | None = None,
    start_pose: Sequence[float] | None = None,
    installation: Installation | None = None,
    scene_tcp: Sequence[float] | None = None,
    scene_payload: Sequence[float] | None = None,
) -> StartState:
    """The start state: installation over scene over defaults; joints from ``start_q``, the
    IK of ``start_pose`` (with the start TCP) or ``home``."""
    if start_q is not None and start_pose is not None:
        raise StartStateError("give --start-q or --start-pose, not both")
    inst = installation
    tcp = tuple(float(v) for v in scene_tcp) if scene_tcp is not None else (0.0,) * 6
    payload, cog = 0.0, (0.0, 0.0, 0.0)
    declared = scene_payload is not None or (
        installation is not None and installation.payload_mass is not None
    )
    if scene_payload is not None:
        payload = float(scene_payload[0])
        cog = (float(scene_payload[1]), float(scene_payload[2]), float(scene_payload[3]))
    gravity: tuple[float, float, float] = (0.0, 0.0, GRAVITY)
    voltage = 24
    if inst is not None:
        tcp = inst.tcp if inst.tcp is not None else tcp
        payload = inst.payload_mass if inst.payload_mass is not None else payload
        cog = inst.payload_cog if inst.payload_cog is not None else cog
        gravity = inst.gravity if inst.gravity is not None else gravity
        voltage = inst.tool_voltage if inst.tool_voltage is not None else voltage
    if start_q is not None:
        q = check_start_q(model, start_q)
    elif start_pose is not None:
        q = solve_start_pose(model, start_pose, tcp, home)
    else:
        q = tuple(float(v) for v in home)
    return StartState(q=q, tcp=tcp, payload=payload, payload_cog=cog, gravity=gravity,
                      tool_voltage=voltage, installation=inst,
                      payload_declared=declared)  # fmt: skip


# ---------------------------------------------------------------------- .installation
def read_installation(path: Path | str) -> Installation:
    """Parse a PolyScope ``.installation`` file (gzip or plain XML)."""
    p = Path(path)
    try:
        with p.open("rb") as f:
            data = f.read(MAX_INSTALLATION_BYTES + 1)
    except OSError as exc:
        raise StartStateError(f"cannot read installation {p}: {exc.strerror or exc}") from None
    return parse_installation(data, str(p))


def parse_installation(data: bytes, source: str = "installation") -> Installation:
    """Parse the bytes of an ``.installation`` file; :class:`StartStateError` if it is bad."""

    def bad(why: str) -> StartStateError:
        return StartStateError(f"installation {source}: {why}")

    if data[:2] == b"\x1f\x8b":
        try:
            d = zlib.decompressobj(16 + zlib.MAX_WBITS)
            data = d.decompress(data, MAX_INSTALLATION_BYTES + 1)
        except zlib.error as exc:
            raise bad(f"broken gzip data ({exc})") from None
        if not d.eof and len(data) <= MAX_INSTALLATION_BYTES:
            raise bad("truncated gzip data")
    if len(data) > MAX_INSTALLATION_BYTES:
        raise bad(f"larger than {MAX_INSTALLATION_BYTES // (1024 * 1024)} MB")
    head = data.lstrip()[:1]
    if head != b"<":
        raise bad("neither gzip nor XML (a PolyScope .installation is gzipped XML)")
    if b"<!DOCTYPE" in data or b"<!ENTITY" in data:
        raise bad("has a DOCTYPE or entity declarations, which PolyScope never writes")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise bad(f"not well-formed XML ({exc})") from None
    if root.tag != "Installation":
        raise bad(f"the root element is <{root.tag}>, not <Installation>")

    tcp_name, tcp, mass, cog = _tcp_and_payload(root, bad)
    return Installation(
        source=source,
        tcp_name=tcp_name,
        tcp=tcp,
        payload_mass=mass,
        payload_cog=cog,
        mounting=_mounting(root, bad),
        tool_voltage=_tool_voltage(root, bad),
        io_names=_io_names(root),
    )


def _numbers(text: str, n: int, what: str, bad) -> tuple[float, ...]:
    parts = [t.strip() for t in text.replace(";", ",").split(",")]
    try:
        values = tuple(float(t) for t in parts)
    except ValueError:
        raise bad(f"{what} {text!r} is not {n} comma-separated numbers") from None
    if len(values) != n:
        raise bad(f"{what} {text!r} has {len(values)} values, not {n}")
    if not all(math.isfinite(v) for v in values):
        raise bad(f"{what} {text!r} is not finite")
    return values


def _mass(text: str, what: str, bad) -> float:
    (m,) = _numbers(text, 1, what, bad)
    if m < 0:
        raise bad(f"{what} {text!r} is negative")
    return m


def _tcp_and_payload(root: ET.Element, bad):
    settings = [e for e in root if e.tag == "TCPSettings" or e.tag.endswith("TCPSettingsImpl")]
    tcp_name = tcp = mass = cog = None
    if len(settings) > 1:
        raise bad(f"{len(settings)} TCP settings elements, expected one")
    if settings:
        ts = settings[0]
        poses = [e for e in ts.iter("tcp")]
        active = ts.get("activePose")
        if active is None and len(poses) == 1:
            active = poses[0].get("name")
        chosen = [e for e in poses if e.get("name") == active]
        if active is not None and not chosen:
            names = ", ".join(repr(e.get("name")) for e in poses) or "none"
            raise bad(f"the active TCP {active!r} is not among its TCPs ({names})")
        if chosen:
            offset = chosen[0].get("offset")
            if offset is None:
                raise bad(f"TCP {active!r} has no offset")
            tcp_name, tcp = active, _numbers(offset, 6, f"TCP {active!r} offset", bad)
        if ts.get("toolPayload") is not None:
            mass = _mass(ts.get("toolPayload", ""), "toolPayload", bad)
        for name in ("toolPayloadCenterOfGravity", "centerOfGravity"):
            if ts.get(name) is not None:
                cog = _numbers(ts.get(name, ""), 3, name, bad)
                break
    payloads = [e for e in root if e.tag == "PayloadSettings"]
    if payloads:
        entries = [e for e in payloads[0].iter() if e.tag in ("Payload", "payload")]
        active = payloads[0].get("activePayload")
        if active is not None:
            chosen = [e for e in entries if e.get("name") == active]
        else:
            chosen = [e for e in entries if (e.get("defaultPayload") or "").lower() == "true"]
        if len(entries) == 1 and not chosen and active is None:
            chosen = entries
        if active is not None and not chosen:
            raise bad(f"the active payload {active!r} is not among its payloads")
        if len(chosen) > 1:
            raise bad("more than one default payload")
        if chosen:
            e = chosen[0]
            label = f"payload {e.get('name', '')!r}"
            if e.get("mass") is not None:
                mass = _mass(e.get("mass", ""), f"{label} mass", bad)
            text = e.get("centerOfGravity") or e.get("cog")
            if text is not None:
                cog = _numbers(text, 3, f"{label} centre of gravity", bad)
    return tcp_name, tcp, mass, cog


def _mounting(root: ET.Element, bad) -> tuple[float, float] | None:
    found: list[ET.Element] = []
    for top in root:
        if top.tag in ("GeomFeatures", "Features"):
            found.extend(top.iter("WorldtoMarshal"))
    if not found:
        return None
    m = found[0]
    base = _numbers(m.get("baseAngle", "0"), 1, "mounting baseAngle", bad)[0]
    tilt = _numbers(m.get("tiltAngle", "0"), 1, "mounting tiltAngle", bad)[0]
    return base, tilt


def _tool_voltage(root: ET.Element, bad) -> int | None:
    text = root.get("toolOutputVoltage")
    if text is None:
        comm = root.find("ToolCommSettings")
        text = comm.get("toolOutputVoltage") if comm is not None else None
    if text is None:
        return None
    key = text.strip().upper()
    if key not in _VOLTAGE_NAMES:
        raise bad(f"toolOutputVoltage {text!r} is not 0, 12 or 24 V")
    return _VOLTAGE_NAMES[key]


def _io_names(root: ET.Element) -> dict[str, dict[int, str]]:
    ios = root.find("IOs")
    out: dict[str, dict[int, str]] = {}
    if ios is None:
        return out
    for e in ios:
        if not e.tag.endswith("Names"):
            continue
        names = {i: n.strip() for i, n in enumerate((e.get("value") or "").split(",")) if n.strip()}
        if names:
            out[e.tag] = names
    return out


def describe(state: StartState, home: Sequence[float]) -> str | None:
    """One banner line for a start state that differs from the defaults, else None."""
    parts = []
    if any(abs(a - b) > 1e-12 for a, b in zip(state.q, home, strict=True)):
        parts.append(f"q {_vector(state.q)}")
    inst = state.installation
    if inst is not None:
        bits = [Path(inst.source).name]
        if inst.tcp is not None:
            name = f"{inst.tcp_name} " if inst.tcp_name else ""
            bits.append(f"TCP {name}{_vector(inst.tcp)}")
        if inst.payload_mass is not None:
            bits.append(f"payload {inst.payload_mass:g} kg")
        if inst.mounting is not None:
            bits.append(f"gravity {_vector(state.gravity)}")
        n = sum(len(v) for v in inst.io_names.values())
        if n:
            bits.append(f"{n} I/O names")
        parts.append("installation " + ", ".join(bits))
    return "; ".join(parts) if parts else None


def _vector(values: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:.4g}" for v in values) + "]"
