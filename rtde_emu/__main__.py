"""Command line: ``rtde-emu [--host 127.0.0.1] [--scene PATH] [--cold-boot] ...``.

The only place that exits the process.
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
import tomllib
from pathlib import Path

SUBCOMMANDS = ("cell", "fault", "fleet", "plan", "record", "plot")


def start_camera_early(argv: list[str]) -> None:
    """The wrist camera's render worker, started before this program's imports (about 0.9 s,
    then the build): its own set-up (about 0.8 s of CPU) runs beside them, so the first frame is
    ready about when the ports open instead of a second after (server/camera.py). Reads only
    what the worker draws (``--scene``, ``--robot``, ``--physics``, ``--no-camera``), with the
    light modules that read them; anything it cannot read is left to :func:`parse_args`, and a
    worker started for another scene than the robot's is stopped, not used."""
    if argv[:1] and argv[0] in SUBCOMMANDS or {"-h", "--help", "--version"} & set(argv):
        return
    from rtde_emu.config import DEFAULT_SCENE, scene_path
    from rtde_emu.physics.robots import robot_model
    from rtde_emu.server.camera import start_early

    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--scene", default=None)
    p.add_argument("--robot", default="ur3e")
    p.add_argument("--physics", default="mujoco")
    p.add_argument("--no-camera", action="store_true")
    try:
        a = p.parse_known_args(argv)[0]
        if a.no_camera or a.physics != "mujoco":
            return
        scene = DEFAULT_SCENE if a.scene is None else scene_path(a.scene)
        start_early(scene, robot_model(a.robot).key)
    except (SystemExit, ValueError, argparse.ArgumentTypeError, OSError):
        return  # parse_args says what is wrong


# Only when this module is the program (python -m rtde_emu, or the rtde-emu script), and first
if __name__ == "__main__" or Path(sys.argv[0]).name == "rtde-emu":
    start_camera_early(sys.argv[1:])

# isort: skip - the first import of MuJoCo: this process never renders
import rtde_emu.physics.headless  # noqa: F401  # isort: skip
from rtde_emu import __version__, versions
from rtde_emu.app import run, run_cell
from rtde_emu.config import DEFAULT_SCENE, Config, Ports, builtin_scenes, scene_path
from rtde_emu.physics.robots import MODELS, robot_model
from rtde_emu.physics.scene import CellArm
from rtde_emu.server import output
from rtde_emu.server.tools import ToolOptions
from rtde_emu.state import SOFTWARE_VERSION


def parse_args(argv: list[str] | None = None) -> Config:
    p = argparse.ArgumentParser(
        prog="rtde-emu",
        description="Universal Robots controller emulator (any UR arm + Robotiq Hand-E on MuJoCo).",
    )
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument(
        "--robot",
        type=_robot,
        default="ur3e",
        metavar="MODEL",
        help="the arm, by URSim's model name (case-insensitive; default ur3e): "
        + ", ".join(MODELS),
    )
    p.add_argument(
        "--scene",
        type=scene_path,
        default=DEFAULT_SCENE,
        help="MJCF scene the arm stands in (or one with its own arm), or a built-in "
        "scene: " + ", ".join(builtin_scenes()),
    )
    p.add_argument(
        "--cold-boot",
        action="store_true",
        help="start powered off (POWER_OFF), like a real controller",
    )
    p.add_argument(
        "--gripper-activated", action="store_true", help="the Hand-E starts activated (STA 3)"
    )
    p.add_argument(
        "--local-control",
        action="store_true",
        help="start in local control (remote commands refused)",
    )
    p.add_argument(
        "--remote-control-disabled",
        action="store_true",
        help="Remote Control disabled in the settings, as on a fresh URSim: "
        "'is in remote control' answers false and no command is refused",
    )
    p.add_argument(
        "--programs",
        type=Path,
        default=None,
        help="folder of PolyScope .urp (and .script) programs for dashboard 'load'",
    )
    p.add_argument(
        "--external-control",
        type=_endpoint,
        default=("127.0.0.1", 50002),
        metavar="HOST:PORT",
        help="where a .urp's External Control node fetches the driver's script "
        "(loopback only; default 127.0.0.1:50002)",
    )
    p.add_argument(
        "--urx-compat",
        action="store_true",
        help="send the 46-byte (3.x) RobotModeData python-urx 0.11 needs for wait=True",
    )
    start = p.add_mutually_exclusive_group()
    start.add_argument(
        "--start-q",
        type=float,
        nargs="+",
        default=None,
        metavar="Q",
        help="boot (and emu reset) joint angles q1 .. q6 in rad instead of the home pose",
    )
    start.add_argument(
        "--start-pose",
        type=float,
        nargs="+",
        default=None,
        metavar="P",
        help="boot TCP pose x y z rx ry rz (m, rad, base frame), solved by IK from the home pose",
    )
    p.add_argument(
        "--installation",
        type=Path,
        default=None,
        metavar="FILE",
        help="a PolyScope .installation (gzip or XML): TCP offset, payload, mounting "
        "(gravity), tool voltage",
    )
    p.add_argument(
        "--physics",
        choices=("mujoco", "kinematic"),
        default="mujoco",
        help="'kinematic' tracks setpoints ideally without MuJoCo (no contact)",
    )
    _add_view_options(p)
    _add_tool_options(p)
    p.add_argument(
        "--polyscope-version",
        type=_version,
        default=None,
        metavar="X.Y.Z",
        help="the controller software, and with it the generation: 3.x CB3 "
        "(PolyScope 3), 5.x e-series (PolyScope 5), 10.x PolyScope X (Robot API on "
        f"--robot-api-port, no dashboard). Default {'.'.join(map(str, SOFTWARE_VERSION[:3]))}"
        " for an e-series arm, "
        f"{'.'.join(map(str, versions.DEFAULT_VERSIONS['cb3'][:3]))} for a CB3 arm",
    )
    p.add_argument(
        "--robot-api-port",
        type=int,
        default=80,
        metavar="PORT",
        help="PolyScope X (10.x) Robot API port (default 80, as on the controller)",
    )
    p.add_argument(
        "--modbus-port",
        type=int,
        default=502,
        metavar="PORT",
        help="TCP port of the Modbus units URScript's modbus_add_signal reaches "
        "(default 502, as the controller; a loopback test unit may use another)",
    )
    p.add_argument(
        "--no-realtime-priority",
        action="store_true",
        help="leave the tick thread at normal OS priority (default: ask for real-time)",
    )
    p.add_argument("--log-level", default="WARNING", help="Python log level (default WARNING)")
    p.add_argument("--version", action="version", version=f"rtde_emu {__version__}")
    a = p.parse_args(argv)
    _check_start(p, a)
    if a.polyscope_version is not None:  # refuse a version the arm cannot run, at start
        try:
            versions.check_fits(a.polyscope_version, MODELS[a.robot].series, MODELS[a.robot].name)
        except versions.VersionError as exc:
            p.error(str(exc))
    logging.basicConfig(
        level=a.log_level.upper(), format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    return Config(
        host=a.host,
        ports=Ports(robot_api=a.robot_api_port),
        robot=a.robot,
        scene=a.scene,
        cold_boot=a.cold_boot,
        gripper_activated=a.gripper_activated,
        local_control=a.local_control,
        remote_control_disabled=a.remote_control_disabled,
        programs_dir=a.programs,
        external_control=a.external_control,
        urx_compat=a.urx_compat,
        physics=a.physics,
        polyscope_version=a.polyscope_version,
        modbus_port=a.modbus_port,
        realtime_priority=not a.no_realtime_priority,
        start_q=tuple(a.start_q) if a.start_q is not None else None,
        start_pose=tuple(a.start_pose) if a.start_pose is not None else None,
        installation=a.installation,
    )


def _check_start(p: argparse.ArgumentParser, a: argparse.Namespace) -> None:
    """--start-q within the arm's limits, --start-pose six numbers, --installation readable:
    refused before anything starts (the pose's IK needs the scene's TCP: checked at build)."""
    from rtde_emu.controller.start_state import StartStateError, check_start_q, read_installation

    try:
        if a.start_q is not None:
            check_start_q(robot_model(a.robot), a.start_q)
        if a.start_pose is not None and (
            len(a.start_pose) != 6 or not all(math.isfinite(v) for v in a.start_pose)
        ):
            raise StartStateError(
                f"--start-pose needs 6 finite numbers x y z rx ry rz, got {a.start_pose}"
            )
        if a.installation is not None:
            read_installation(a.installation)
    except StartStateError as exc:
        p.error(str(exc))


def _robot(text: str) -> str:
    try:
        return robot_model(text).key
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _endpoint(text: str) -> tuple[str, int]:
    """``HOST:PORT`` of the External Control driver (a loopback address)."""
    from rtde_emu.controller.external_control import parse_endpoint

    try:
        return parse_endpoint(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _version(text: str) -> tuple[int, int, int, int]:
    """``3.14.3``, ``5.11.0``, ``10.11.0`` or with a build ``5.11.0.0`` (versions.py)."""
    try:
        return versions.parse_version(text)
    except versions.VersionError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _add_view_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--viewer",
        action="store_true",
        help="open MuJoCo's viewer on the simulation (needs a display)",
    )
    p.add_argument(
        "--no-camera",
        action="store_true",
        help="no offscreen rendering: HTTP 4242 answers 503 for images",
    )


def parse_view_options(argv: list[str] | None = None) -> argparse.Namespace:
    """``--viewer`` and ``--no-camera``: how the world is shown, not what is emulated."""
    p = argparse.ArgumentParser(add_help=False)
    _add_view_options(p)
    return p.parse_known_args(argv)[0]


def _add_tool_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no event lines (clients, programs, modes) on the terminal",
    )
    p.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="CSV",
        help="record the robot's state at 500 Hz to CSV (UR record.py layout)",
    )
    p.add_argument(
        "--record-config",
        type=Path,
        default=None,
        metavar="XML",
        help="fields to record, from a record_configuration.xml (UR's RTDE client)",
    )


def parse_tool_options(argv: list[str] | None = None) -> ToolOptions:
    """``--quiet``, ``--record`` and ``--record-config``: what the terminal shows and records."""
    p = argparse.ArgumentParser(add_help=False)
    _add_tool_options(p)
    a = p.parse_known_args(argv)[0]
    return ToolOptions(quiet=a.quiet, record=a.record, record_config=a.record_config)


def dashboard_command(prog: str, host: str, line: str) -> int:
    """Send one dashboard command to a running emulator, print the reply; exit status 1 if it
    failed, 2 if the emulator cannot be reached."""
    import socket

    try:
        with socket.create_connection((host, 29999), timeout=5) as sock, sock.makefile("rb") as f:
            f.readline()  # greeting
            sock.sendall(line.encode() + b"\n")
            reply = f.readline().decode(errors="replace").rstrip("\n")
    except OSError as exc:
        print(f"{prog}: cannot reach {host}:29999: {exc}", file=sys.stderr)
        return 2
    print(reply)
    return 1 if reply.startswith(("Failed", "Recording failed")) else 0


def record_main(argv: list[str]) -> int:
    """``rtde-emu record [--host H] start [NAME] | stop``: a recording in a running emulator."""
    p = argparse.ArgumentParser(
        prog="rtde-emu record",
        description="Start or stop a CSV recording in a running rtde-emu (dashboard "
        "'emu record start|stop'). NAME is a file name in the emulator's recording folder.",
    )
    p.add_argument("--host", default="127.0.0.1", help="the emulator's address (default 127.0.0.1)")
    p.add_argument("action", choices=("start", "stop"))
    p.add_argument("name", nargs="?", default="", help="file name (default rtde-emu-DATE-TIME.csv)")
    a = p.parse_args(argv)
    return dashboard_command("rtde-emu record", a.host, f"emu record {a.action} {a.name}".strip())


FAULTS = (
    "protective-stop",
    "safeguard-stop",
    "safeguard-reset",
    "emergency-stop",
    "emergency-release",
    "drop-connections",
    "delay-rtde",
    "reset",
    "push",
)


def fault_main(argv: list[str]) -> int:
    """``rtde-emu fault [--host H] KIND [ARG]``: inject a fault into a running emulator
    (``reset``: the robot back to its start state, clients connected).

    Sends the dashboard's ``emu KIND [ARG]`` command (protocol/dashboard.py EMULATOR_COMMANDS)
    and prints the reply; exit status 1 if the emulator refused.
    """
    p = argparse.ArgumentParser(
        prog="rtde-emu fault", description="Inject a fault into a running rtde-emu."
    )
    p.add_argument("--host", default="127.0.0.1", help="the emulator's address (default 127.0.0.1)")
    p.add_argument("kind", choices=FAULTS)
    p.add_argument(
        "arg",
        nargs="*",
        default=[],
        help="reason text for stops; for drop-connections the port group "
        "(rtde, realtime, primary, secondary, gripper, dashboard, all); "
        "for delay-rtde the stall in seconds; for push FX FY FZ [TX TY TZ] [SECONDS] "
        "(a wrench on the TCP, base frame)",
    )
    a = p.parse_args(argv)  # negative numbers (push -20 0 0) are values to argparse
    line = f"emu {a.kind.replace('-', ' ')} {' '.join(a.arg)}".strip()
    return dashboard_command("rtde-emu fault", a.host, line)


CELL_HELP = """A cell: several arms in one MuJoCo world, each a full robot on its own address.

  rtde-emu cell CELL.toml [robot options for every arm]
  rtde-emu cell --arm ur5e@127.0.0.2:-0.5,0,0,0 --arm ur3e@127.0.0.3:0.5,0,0,180 [--scene S]
                [robot options for every arm]

--arm MODEL@HOST:X,Y,Z,YAW puts an arm's base at (X, Y, Z) metres in the world, turned by YAW
degrees about z; arms are named arm1, arm2, ... A cell file (TOML) says the same and more:

  scene = "default"                      # a built-in scene or a path (relative to the file)
  options = ["--gripper-activated"]      # rtde-emu options for every arm
  [[arm]]
  name = "left"                          # the prefix of its names in the world ("left/...")
  robot = "ur5e"
  host = "127.0.0.2"
  pos = [-0.5, 0.0, 0.0]
  yaw = 0                                # degrees
  options = ["--cold-boot"]              # this arm's own options
"""


def _cell_arm(text: str, n: int) -> tuple[CellArm, str]:
    try:
        model, rest = text.split("@", 1)
        host, _, pose = rest.partition(":")
        vals = [float(v) for v in pose.split(",")] if pose else [0.0, 0.0, 0.0, 0.0]
        if len(vals) != 4:
            raise ValueError("give X,Y,Z,YAW")
        arm = robot_model(model)
    except ValueError as exc:
        raise SystemExit(f"rtde-emu cell: --arm {text!r}: MODEL@HOST:X,Y,Z,YAW ({exc})") from None
    return CellArm(arm, f"arm{n}", (vals[0], vals[1], vals[2]), math.radians(vals[3])), host


def _cell_file(
    path: Path, extra: list[str]
) -> tuple[Path, list[CellArm], list[str], list[list[str]], list[str]]:
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise SystemExit(f"rtde-emu cell: cannot read {path}: {exc}") from None
    scene: Path = DEFAULT_SCENE
    if "scene" in doc:
        s = str(doc["scene"])
        scene = (path.parent / s).resolve() if s.endswith(".xml") else scene_path(s)
    arms: list[CellArm] = []
    hosts: list[str] = []
    per_arm: list[list[str]] = []
    for i, a in enumerate(doc.get("arm", []), start=1):
        try:
            model = robot_model(str(a.get("robot", "ur3e")))
            pos = [float(v) for v in a.get("pos", (0.0, 0.0, 0.0))]
            if len(pos) != 3:
                raise ValueError("pos needs three numbers")
            yaw = math.radians(float(a.get("yaw", 0.0)))
            arms.append(
                CellArm(model, str(a.get("name", f"arm{i}")), (pos[0], pos[1], pos[2]), yaw)
            )
        except (ValueError, TypeError, AttributeError) as exc:
            raise SystemExit(f"rtde-emu cell: {path}: arm {i}: {exc}") from None
        hosts.append(str(a.get("host", f"127.0.0.{1 + i}")))
        per_arm.append([str(o) for o in a.get("options", [])])
    common = [str(o) for o in doc.get("options", [])] + extra
    return scene, arms, hosts, per_arm, common


def cell_main(argv: list[str]) -> int:
    """``rtde-emu cell``: see :data:`CELL_HELP`."""
    if not argv or argv[0] in ("-h", "--help"):
        print(CELL_HELP)
        return 0 if argv else 2
    if argv[0].endswith(".toml"):
        scene, arms, hosts, per_arm, common = _cell_file(Path(argv[0]), argv[1:])
    else:
        scene = DEFAULT_SCENE
        arms, hosts, per_arm = [], [], []
        rest = list(argv)
        while "--arm" in rest:
            i = rest.index("--arm")
            if i + 1 >= len(rest):
                raise SystemExit("rtde-emu cell: --arm needs MODEL@HOST:X,Y,Z,YAW")
            arm, host = _cell_arm(rest[i + 1], len(arms) + 1)
            arms.append(arm)
            hosts.append(host)
            per_arm.append([])
            del rest[i : i + 2]
        if "--scene" in rest:
            i = rest.index("--scene")
            if i + 1 >= len(rest):
                raise SystemExit("rtde-emu cell: --scene needs a scene")
            scene = scene_path(rest[i + 1])
            del rest[i : i + 2]
        common = rest
    if not arms:
        raise SystemExit("rtde-emu cell: no arm (give --arm or a cell file with [[arm]])")
    if len(set(hosts)) != len(hosts):
        raise SystemExit(f"rtde-emu cell: every arm needs its own address, got {hosts}")
    configs = [
        parse_args([*common, *extra, "--host", host, "--robot", arm.arm.key])
        for arm, host, extra in zip(arms, hosts, per_arm, strict=True)
    ]
    view = parse_view_options(common)
    return run_cell(scene, arms, configs, camera=not view.no_camera)


def main(argv: list[str] | None = None) -> None:
    args = sys.argv[1:] if argv is None else argv
    if args[:1] == ["cell"]:  # these subcommands are SUBCOMMANDS (no early camera)
        output.install()  # a long-running server: its output must never hold it
        sys.exit(cell_main(args[1:]))
    if args[:1] == ["fault"]:
        sys.exit(fault_main(args[1:]))
    if args[:1] == ["fleet"]:
        from rtde_emu.fleet import main as fleet_main

        sys.exit(fleet_main(args[1:]))
    if args[:1] == ["plan"]:
        from rtde_emu.plan import main as plan_main

        sys.exit(plan_main(args[1:]))
    if args[:1] == ["record"]:
        sys.exit(record_main(args[1:]))
    if args[:1] == ["plot"]:
        from rtde_emu.plot import main as plot_main

        sys.exit(plot_main(args[1:]))
    output.install()  # before logging takes sys.stderr: see server/output.py
    view = parse_view_options(args)
    tools = parse_tool_options(args)
    sys.exit(run(parse_args(args), viewer=view.viewer, camera=not view.no_camera, tools=tools))


if __name__ == "__main__":
    main()
