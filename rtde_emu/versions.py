"""Controller generations and what exists from which software version: the one version table.

Theory of operation
-------------------
UR ships three controller generations, told apart by the software's major version (URSim
ships them the same way, ``scripts/start_ursim.sh`` in UR's client library):

==============  =========  ==========================================================
generation      versions   what differs on the wire
==============  =========  ==========================================================
CB3             3.x        PolyScope 3: 125 Hz controller; primary robot state without
                           the e-series sub-packages (10..13), RobotModeData 46 bytes,
                           AdditionalInfo 8; realtime 30003 1044/1060/1108/1116 bytes by
                           range; the 3.x RTDE catalogue; setUserRole/getUserRole
e-series        5.x        PolyScope 5 (the emulator's reference layouts)
PolyScope X     10.x       the 5.x wire protocols on 30001-30004, no dashboard server on
                           29999: the Robot API (HTTP/JSON) replaces it
==============  =========  ==========================================================

Every version-dependent behaviour is a row here, read by the codecs (primary, realtime,
RTDE, dashboard) and by the tests; nothing else compares version numbers.

:class:`Since` is one availability row: the first CB3, e-series and PolyScope X version that
has a thing (``None``: that generation never has it). A row with no PolyScope X entry follows
its e-series entry through :data:`POLYSCOPE_X_TRACKS` (which 5.x release each 10.x release
carries the features of), so the 5.x catalogue is written once.

Sources: UR's client library (``DashboardClientImplG5``'s per-command minimum versions for CB3
and e-series; its script template's paired 5.x/10.x feature versions: optimove 5.21.0/10.8.0,
direct_torque 5.23.0/10.11.0, friction scales 5.25.1/10.12.1; RTDE fields "from 5.26.0 and
10.13.0"; the Robot API ``3.1.4`` commands "from PolyScope 10.12.0"), python-urx 0.11 (RobotModeData
46 bytes since 3.2), the realtime length table in the shared protocol notes. Where a row is
inferred, its comment says so.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import TypeVar

__all__ = [
    "DEFAULT_VERSIONS",
    "Generation",
    "POLYSCOPE_X_TRACKS",
    "Since",
    "VersionError",
    "check_fits",
    "controller_hz",
    "default_version",
    "generation_of",
    "parse_version",
    "primary_layout",
    "realtime_length",
    "robot_api_version",
    "serves_dashboard",
]

Version = tuple[int, ...]
_T = TypeVar("_T")


class VersionError(ValueError):
    """A software version that does not exist, or does not fit the arm."""


class Generation(enum.StrEnum):
    CB3 = "cb3"
    E_SERIES = "e-series"
    POLYSCOPE_X = "polyscopex"  # URSim's and UR's CI's folder name


_MAJOR = {3: Generation.CB3, 5: Generation.E_SERIES, 10: Generation.POLYSCOPE_X}


def parse_version(text: str) -> tuple[int, int, int, int]:
    """``3.14.3``, ``5.9.4``, ``10.11.0`` or with a build number ``5.11.0.0``."""
    try:
        parts = [int(x) for x in text.strip().split(".")]
    except ValueError:
        parts = []
    if not 3 <= len(parts) <= 4 or min(parts) < 0:
        raise VersionError(f"expected a version like 5.11.0, got {text!r}")
    if parts[0] not in _MAJOR:
        raise VersionError(
            f"no UR controller runs software {text}: CB3 runs 3.x, e-series 5.x, PolyScope X 10.x"
        )
    parts += [0] * (4 - len(parts))
    return (parts[0], parts[1], parts[2], parts[3])


def generation_of(version: Version) -> Generation:
    try:
        return _MAJOR[version[0]]
    except KeyError:
        raise VersionError(f"no UR controller runs software {version[0]}.x") from None


DEFAULT_VERSIONS: dict[str, tuple[int, int, int, int]] = {
    "cb3": (3, 15, 8, 0),
    "e-series": (5, 23, 0, 0),
}
"""Software an arm runs when ``--polyscope-version`` is not given, by the arm's ``series``.
e-series arms: 5.23.0 (the emulator's default since before generations). CB3 arms: 3.15.8,
the newest CB3 release and what URSim's ``ursim_cb3:latest`` image is (UR's CI matrix checks
CB3 models on 3.15.8)."""


def default_version(series: str) -> tuple[int, int, int, int]:
    return DEFAULT_VERSIONS[series]


def check_fits(version: Version, series: str, model: str = "") -> Generation:
    """The generation of ``version``; raises :class:`VersionError` if the arm cannot run it.

    A CB3 arm (UR3, UR5, UR10) runs PolyScope 3 only; an e-series or UR-series arm runs
    PolyScope 5 or PolyScope X, never 3.x (as URSim's start script refuses the mix).
    """
    gen = generation_of(version)
    arm = f"the {model} " if model else "this "
    text = ".".join(str(n) for n in version[:3])
    if series == "cb3" and gen is not Generation.CB3:
        raise VersionError(
            f"{arm}arm is a CB3 arm: it runs PolyScope 3.x (e.g. 3.14.3 or 3.15.8), not {text}; "
            "for PolyScope 5 or PolyScope X choose an e-series arm (e.g. --robot ur5e)"
        )
    if series != "cb3" and gen is Generation.CB3:
        raise VersionError(
            f"{arm}arm is an {series} arm: it runs PolyScope 5.x or PolyScope X 10.x, not {text}; "
            "for PolyScope 3 choose a CB3 arm (--robot ur3, ur5 or ur10)"
        )
    return gen


# ------------------------------------------------------------------ availability rows

POLYSCOPE_X_TRACKS: tuple[tuple[Version, Version], ...] = (
    ((10, 0, 0), (5, 18, 0)),
    ((10, 8, 0), (5, 21, 0)),
    ((10, 11, 0), (5, 23, 0)),
    ((10, 12, 0), (5, 24, 0)),
    ((10, 12, 1), (5, 25, 1)),
    ((10, 13, 0), (5, 26, 0)),
)
"""PolyScope X release -> the PolyScope 5 release whose features it has (rows in order; a 10.x
version takes the last row at or below it). Anchored on the pairs UR's client library names
(5.21.0/10.8.0, 5.23.0/10.11.0, 5.25.1/10.12.1, 5.26.0/10.13.0); 10.0 -> 5.18 and 10.12.0 ->
5.24 are inferred from the release dates."""


def _v3(version: Version) -> Version:
    """(major, minor, bugfix): shorter versions padded with zeros, the build dropped."""
    return (tuple(version[:3]) + (0, 0, 0))[:3]


def e_series_equivalent(version: Version) -> Version:
    """The 5.x release a PolyScope X ``version`` carries the features of."""
    return _at(POLYSCOPE_X_TRACKS, version)


_UNSET: Version = (-1,)


@dataclass(frozen=True, slots=True)
class Since:
    """First version per generation that has a thing; ``None``: never on that generation.

    ``polyscope_x`` left unset follows ``e_series`` through :data:`POLYSCOPE_X_TRACKS`.
    """

    cb3: Version | None = None
    e_series: Version | None = (5, 0, 0)
    polyscope_x: Version | None = _UNSET

    def available(self, version: Version | None) -> bool:
        """Whether software ``version`` has it (``None``: no version restriction)."""
        if version is None:
            return True
        v = _v3(version)
        gen = generation_of(v)
        if gen is Generation.CB3:
            return self.cb3 is not None and v >= _v3(self.cb3)
        if gen is Generation.E_SERIES:
            return self.e_series is not None and v >= _v3(self.e_series)
        if self.polyscope_x is not _UNSET:
            return self.polyscope_x is not None and v >= _v3(self.polyscope_x)
        return self.e_series is not None and e_series_equivalent(v) >= _v3(self.e_series)


ALL = Since(cb3=(1, 0, 0), e_series=(5, 0, 0))
"""In every release of every generation."""


# ------------------------------------------------------------------ per protocol


def controller_hz(version: Version) -> int:
    """Controller cycle rate: the realtime stream's and RTDE's highest rate (CB3 125 Hz)."""
    return 125 if generation_of(version) is Generation.CB3 else 500


def serves_dashboard(version: Version) -> bool:
    """Port 29999 exists on CB3 and e-series; PolyScope X has the Robot API instead."""
    return generation_of(version) is not Generation.POLYSCOPE_X


# realtime 30003: message length by version range (the layout is one table, cut at the end)
_REALTIME_LENGTHS: tuple[tuple[Version, int], ...] = (
    ((3, 0, 0), 1044),  # up to "V actual"
    ((3, 2, 0), 1060),  # + digital outputs, program state
    ((3, 5, 0), 1108),  # + elbow position and velocity
    ((3, 10, 0), 1116),  # + safety status
    ((5, 0, 0), 1220),  # 5.x / 10.x: + reserved, payload mass, CoG, inertia
)
"""First version -> realtime message length. CB3 ranges from the realtime guide's version
classes (shared notes §3.3). The e-series emulation sends 1220 from 5.0 on: the 5.x release in
which 1116 became 1220 is not documented, and every 5.x client reads the size field."""


def _at(table: tuple[tuple[Version, _T], ...], version: Version) -> _T:
    """The value of the last row of ``table`` (first versions, in order) at or below
    ``version``; the first row's below them all."""
    v = _v3(version)
    found = table[0][1]
    for since, value in table:
        if v >= since:
            found = value
    return found


def realtime_length(version: Version) -> int:
    return _at(_REALTIME_LENGTHS, version)


@dataclass(frozen=True, slots=True)
class PrimaryLayout:
    """What a ROBOT_STATE message holds on a given software version.

    ``order``: sub-package types in URSim's order; ``robot_mode_size`` and
    ``additional_info_size``: packageSize of RobotModeData and AdditionalInfo.
    """

    order: tuple[int, ...]
    robot_mode_size: int
    additional_info_size: int


_E_ORDER = (0, 1, 4, 5, 9, 3, 2, 6, 7, 8, 10, 11, 12)
_PRIMARY: tuple[tuple[Version, PrimaryLayout], ...] = (
    # 3.0/3.1: RobotModeData without targetSpeedFractionLimit (38, python-urx's 3.0 layout)
    ((3, 0, 0), PrimaryLayout((0, 1, 4, 5, 9, 3, 2, 6, 7, 8), 38, 8)),
    # 3.2 .. 3.15: 46-byte RobotModeData (python-urx: "It's 46 bytes in 3.2"); AdditionalInfo
    # without the 5.x trailing reserved byte; no SafetyData, ToolCommInfo, ToolModeInfo (e-series
    # tool and safety hardware) nor SingularityInfo
    ((3, 2, 0), PrimaryLayout((0, 1, 4, 5, 9, 3, 2, 6, 7, 8), 46, 8)),
    ((5, 0, 0), PrimaryLayout(_E_ORDER, 47, 9)),
    ((5, 9, 0), PrimaryLayout((*_E_ORDER, 13), 47, 9)),  # SingularityInfo new in 5.9
)
"""First version -> the primary robot-state layout (PolyScope X: the 5.x layout it tracks)."""


def primary_layout(version: Version, *, urx_compat: bool = False) -> PrimaryLayout:
    """The ROBOT_STATE layout of ``version``.

    ``urx_compat`` (``--urx-compat``) keeps a 5.x robot's sub-packages but sends the 46-byte
    3.x RobotModeData python-urx 0.11 needs (it takes any other size for a pre-3.0 robot).
    """
    v = _v3(version)
    if generation_of(v) is Generation.POLYSCOPE_X:
        v = e_series_equivalent(v)
    layout = _at(_PRIMARY, v)
    if urx_compat and layout.robot_mode_size == 47:
        layout = PrimaryLayout(layout.order, 46, layout.additional_info_size)
    return layout


_ROBOT_API: tuple[tuple[Version, str], ...] = (
    ((10, 0, 0), "3.0.0"),
    ((10, 12, 0), "3.1.4"),
    ((10, 13, 0), "3.2.0"),
)
"""PolyScope X release -> the Robot API version its ``openapi.json`` reports. UR's client library
enables program list/upload/download, control and operational mode, robot and safety mode
from Robot API 3.1.4, "PolyScope 10.12.0 or higher"; the other numbers are inferred."""


def robot_api_version(version: Version) -> str:
    return _at(_ROBOT_API, version)
