"""Frozen emulator configuration: where to listen, what to simulate."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parent / "models"
"""The Hand-E model and the scenes, shipped inside the package (package data); the arms are
generated from their data tables (physics/arm_model.py)."""
SCENES_DIR = MODELS_DIR / "scenes"
DEFAULT_SCENE = SCENES_DIR / "default.xml"


def scene_path(text: str) -> Path:
    """``--scene``: a path to an MJCF file, or the name of a scene that comes with the package.

    A file that exists wins; otherwise ``pick_and_place`` (or ``pick_and_place.xml``) names
    ``SCENES_DIR/pick_and_place.xml``, so an installed wheel's scenes need no path. Anything else
    is returned as given and fails to load with the plant's own message.
    """
    path = Path(text)
    if path.exists() or path.parent != Path("."):
        return path
    builtin = SCENES_DIR / (path.name if path.suffix == ".xml" else f"{path.name}.xml")
    return builtin if builtin.is_file() else path


def builtin_scenes() -> list[str]:
    """Names of the scenes that come with the package, for help texts."""
    return sorted(p.stem for p in SCENES_DIR.glob("*.xml"))


@dataclass(frozen=True, slots=True, kw_only=True)
class Ports:
    """TCP ports of a UR e-series controller (and the Robotiq URCap server)."""

    dashboard: int = 29999
    primary: int = 30001
    secondary: int = 30002
    realtime: int = 30003
    rtde: int = 30004
    primary_read_only: int = 30011
    secondary_read_only: int = 30012
    realtime_read_only: int = 30013
    gripper: int = 63352
    camera: int = 4242  # Robotiq wrist camera HTTP server (also the world endpoint and live view)
    robot_api: int = 80  # PolyScope X (10.x) Robot API, HTTP/JSON (server/robot_api.py)


@dataclass(frozen=True, slots=True, kw_only=True)
class Config:
    """Everything the app needs to build one emulated robot.

    ``host`` defaults to loopback: other addresses (``0.0.0.0`` in a container, ``127.0.0.N`` for
    several robots on one machine) must be asked for explicitly.
    """

    host: str = "127.0.0.1"
    ports: Ports = field(default_factory=Ports)
    tick_hz: int = 500
    scene: Path = DEFAULT_SCENE
    robot: str = "ur3e"  # --robot: URSim's model name of the arm (physics/robots.py)
    cold_boot: bool = False
    gripper_activated: bool = False
    local_control: bool = False
    remote_control_disabled: bool = False  # URSim's default setting: reports false, refuses nothing
    programs_dir: Path | None = None
    # where the External Control URCap node of a .urp fetches the driver's script (loopback only)
    external_control: tuple[str, int] = ("127.0.0.1", 50002)
    urx_compat: bool = False  # 46-byte RobotModeData on 30001/30002 for python-urx 0.11
    physics: str = "mujoco"  # or "kinematic": ideal tracking without MuJoCo
    # None: the arm's default (versions.py: 5.23.0 e-series, 3.15.8 CB3)
    polyscope_version: tuple[int, int, int, int] | None = None
    modbus_port: int = 502  # where URScript's modbus_* signals reach their units (loopback)
    realtime_priority: bool = True  # ask the OS to run the tick thread first (controller/runner)
    # the start state (controller/start_state.py): boot joints instead of the home pose, or a
    # TCP pose solved by IK from home; a PolyScope .installation (TCP, payload, mounting)
    start_q: tuple[float, ...] | None = None
    start_pose: tuple[float, ...] | None = None
    installation: Path | None = None

    @property
    def period_s(self) -> float:
        return 1.0 / self.tick_hz
