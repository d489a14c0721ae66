"""A scene and an arm composed into one MuJoCo model.

Scenes (``models/scenes/*.xml`` or a user's file) describe the world: table, objects, lights,
cameras. They hold no arm: :func:`scene_mjcf` puts the arm that ``--robot`` names
(:func:`rtde_emu.physics.arm_model.arm_mjcf`) at the scene's origin, the same way MuJoCo's
``<include>`` would: the arm's elements come first in each section, so its joints, motors
and geoms keep their order whatever the scene adds. The arm's physics options
(:data:`~rtde_emu.physics.arm_model.PHYSICS_OPTIONS`) apply unless the scene gives its own
``<option>`` attributes, which win.

A scene that already contains UR's six joints (say a user's file with its own arm) is loaded
as it is; the table's figures still drive the controller.

*Scaled layouts.* A scene drawn for one arm can serve all of them: with
``<custom><numeric name="rtde_emu:layout_reach" data="0.5"/></custom>`` it says it was laid
out for an arm of 0.5 m reach (the UR3e). For an arm of reach R, every top-level element's
horizontal position is scaled by ``R / 0.5``, and so are the horizontal sizes and positions of
the geoms of bodies that do not move (no free joint: tables, painted areas); objects keep
their size and height, cameras and lights move with the scale in all three axes. The
built-in scenes use this, so the cube lies where the arm reaches it and the table is wide
enough for the arm.

*Mounting.* The arm's base goes into the scene's ``<frame name="arm_mount">`` if it has one
(a frame with a position and orientation in the world), else at the world origin. Poses are
reported in the arm's base frame either way.

Relative file names in the scene (meshes, textures, ``<include>``, ``<model>``) resolve
against the scene's folder, as MuJoCo resolves them.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import cast

from rtde_emu.physics.arm_model import PHYSICS_OPTIONS, arm_mjcf
from rtde_emu.physics.plant import ARM_JOINT_NAMES
from rtde_emu.physics.robots import RobotModel

LAYOUT_REACH = "rtde_emu:layout_reach"
ARM_MOUNT = "arm_mount"
"""A ``<frame name="arm_mount" pos=... quat=...>`` in the scene's worldbody is where the arm's
base goes; without one, the arm stands at the scene's origin."""

_MERGED_SECTIONS = ("asset", "default", "contact", "actuator", "sensor", "equality", "tendon")
_SINGLE_SECTIONS = ("compiler", "size", "visual", "statistic")
_FILE_ATTRS = ("file", "meshdir", "texturedir", "assetdir")


class SceneError(ValueError):
    """The scene cannot be read or composed with the arm."""


def _strip_comments(text: str) -> str:
    """Drop XML comments (MuJoCo's parser accepts ``--`` inside them, ElementTree does not)."""
    return re.sub(r"<!--.*?-->", "", text, flags=re.S)


def _read(path: Path) -> ET.Element:
    try:
        return ET.fromstring(_strip_comments(path.read_text(encoding="utf-8")))
    except (OSError, UnicodeDecodeError, ET.ParseError) as exc:
        raise SceneError(f"cannot read scene {path}: {exc}") from exc


def _merge_options(root: ET.Element, defaults: Mapping[str, str]) -> ET.Element:
    """The scene's ``<option>`` (made, first in the file, if it has none): ``defaults``,
    overridden by what the scene sets."""
    opt = root.find("option")
    merged = dict(defaults)
    if opt is not None:
        merged.update(opt.attrib)
        opt.attrib.clear()
    else:
        opt = ET.Element("option")
        root.insert(0, opt)
    opt.attrib.update(merged)
    return opt


def _has_arm(root: ET.Element) -> bool:
    names = {el.get("name") for el in root.iter("joint")}
    return all(n in names for n in ARM_JOINT_NAMES)


def _absolute_files(root: ET.Element, folder: Path) -> None:
    for el in root.iter():
        for attr in _FILE_ATTRS:
            val = el.get(attr)
            if val and not Path(val).is_absolute():
                el.set(attr, str((folder / val).resolve()))


def _numbers(text: str | None) -> list[float]:
    return [float(x) for x in (text or "").split()]


def _fmt(xs: list[float]) -> str:
    return " ".join(repr(round(x, 9)) for x in xs)


def _layout_reach(root: ET.Element) -> float | None:
    for el in root.iter("numeric"):
        if el.get("name") == LAYOUT_REACH:
            vals = _numbers(el.get("data"))
            if len(vals) != 1 or not vals[0] > 0.0:
                raise SceneError(f"{LAYOUT_REACH} needs one positive value (metres)")
            return vals[0]
    return None


def _scale_xy(el: ET.Element, attr: str, k: float, *, z_too: bool = False) -> None:
    vals = _numbers(el.get(attr))
    if not vals:
        return
    n = len(vals) if z_too else min(len(vals), 2)
    el.set(attr, _fmt([v * k if i < n else v for i, v in enumerate(vals)]))


def _scale_fromto(el: ET.Element, k: float) -> None:
    vals = _numbers(el.get("fromto"))
    if len(vals) == 6:
        el.set("fromto", _fmt([v * k if i % 3 != 2 else v for i, v in enumerate(vals)]))


def _scale_layout(worldbody: ET.Element, k: float) -> None:
    """Scale the scene's horizontal layout by ``k`` (see the module text)."""
    for el in list(worldbody):
        if el.tag in ("camera", "light"):
            _scale_xy(el, "pos", k, z_too=True)
        elif el.tag == "body":
            _scale_xy(el, "pos", k)
            moving = el.find("freejoint") is not None or any(
                j.get("type") == "free" for j in el.findall("joint")
            )
            if not moving:
                for g in el.iter("geom"):
                    _scale_xy(g, "pos", k)
                    if g.get("type") in ("box", "plane", "ellipsoid"):
                        _scale_xy(g, "size", k)
                    _scale_fromto(g, k)
                for s in el.iter("site"):
                    _scale_xy(s, "pos", k)
                    if s.get("type") in ("box", "plane", "ellipsoid"):
                        _scale_xy(s, "size", k)
        elif el.tag in ("geom", "site"):
            _scale_xy(el, "pos", k)
            if el.get("type") in ("box", "plane"):
                _scale_xy(el, "size", k)


def scene_mjcf(scene_path: Path | str, arm: RobotModel) -> str | None:
    """The scene with ``arm`` in it, as MJCF text; None when the scene has its own arm.

    Raises:
        SceneError: the scene cannot be read, or its layout numeric is malformed.
    """
    path = Path(scene_path).resolve()
    root = _read(path)
    if root.tag != "mujoco":
        raise SceneError(f"{path} is not an MJCF file (root element <{root.tag}>)")
    if _has_arm(root):
        return None
    _absolute_files(root, path.parent)
    arm_root = ET.fromstring(_strip_comments(arm_mjcf(arm)))

    reach = _layout_reach(root)
    worldbody = root.find("worldbody")
    if worldbody is None:
        worldbody = ET.SubElement(root, "worldbody")
    if reach is not None and abs(arm.reach_m - reach) > 1e-9:
        k = arm.reach_m / reach
        _scale_layout(worldbody, k)
        stat = root.find("statistic")
        if stat is not None:
            _scale_xy(stat, "center", k, z_too=True)
            if stat.get("extent"):
                stat.set("extent", _fmt([float(stat.get("extent", "1")) * k]))

    # options: the arm's, overridden by what the scene sets
    arm_opt = arm_root.find("option")
    opt = _merge_options(root, arm_opt.attrib if arm_opt is not None else PHYSICS_OPTIONS)
    if arm_opt is not None:
        for child in list(arm_opt):
            opt.insert(0, child)

    for tag in _SINGLE_SECTIONS:
        mine = arm_root.find(tag)
        if mine is not None and root.find(tag) is None:
            root.insert(0, mine)
    mount = next((f for f in worldbody.iter("frame") if f.get("name") == ARM_MOUNT), None)
    for tag in (*_MERGED_SECTIONS, "worldbody"):
        mine = arm_root.find(tag)
        if mine is None:
            continue
        theirs = mount if (tag == "worldbody" and mount is not None) else root.find(tag)
        if theirs is None:
            root.append(mine)
            continue
        for i, child in enumerate(list(mine)):
            theirs.insert(i, child)
    return ET.tostring(root, encoding="unicode")


@dataclass(frozen=True, slots=True)
class CellArm:
    """One arm of a cell: its model, name (the prefix of its names: ``left`` -> ``left/``) and
    base pose in the world (metres; yaw about the world z in radians)."""

    arm: RobotModel
    name: str
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw: float = 0.0

    @property
    def prefix(self) -> str:
        return f"{self.name}/"


def cell_mjcf(scene_path: Path | str, arms: list[CellArm]) -> tuple[str, dict[str, bytes]]:
    """A cell: the scene with every arm in it at its base pose, each under its own prefix.

    Returns the MJCF text and the files it refers to (one generated model per arm), for
    ``MjModel.from_xml_string(text, files)``. The arms come through MuJoCo's own
    ``<attach prefix=...>``, so every name of an arm (joints, motors, sites, the Hand-E's, the
    wrist camera) starts with its prefix. The scene is used as its positions say (a layout
    numeric is not applied: a cell file places its arms itself). The arms' physics options
    apply unless the scene gives its own.

    Raises:
        SceneError: the scene cannot be read, already has an arm, or two arms share a name.
    """
    path = Path(scene_path).resolve()
    root = _read(path)
    if root.tag != "mujoco":
        raise SceneError(f"{path} is not an MJCF file (root element <{root.tag}>)")
    if _has_arm(root):
        raise SceneError(f"{path} has an arm of its own; a cell's scene holds none")
    names = [a.name for a in arms]
    if not arms or len(set(names)) != len(names):
        raise SceneError(f"a cell needs arms with distinct names, got {names}")
    for n in names:
        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_-]*", n):
            raise SceneError(f"arm name {n!r}: letters, digits, '-' and '_' only")
    _absolute_files(root, path.parent)
    _merge_options(root, PHYSICS_OPTIONS)
    compiler = root.find("compiler")
    if compiler is None:
        compiler = ET.Element("compiler")
        root.insert(0, compiler)
    compiler.set("angle", "radian")
    compiler.set("autolimits", "true")
    asset = root.find("asset")
    if asset is None:
        asset = ET.SubElement(root, "asset")
    worldbody = root.find("worldbody")
    if worldbody is None:
        worldbody = ET.SubElement(root, "worldbody")
    files: dict[str, bytes] = {}
    for i, a in enumerate(arms):
        fname = f"rtde_emu_arm_{a.name}.xml"
        files[fname] = arm_mjcf(a.arm).encode()
        ET.SubElement(asset, "model", name=f"arm_{a.name}", file=fname)
        frame = ET.Element("frame", pos=_fmt(list(a.pos)), euler=_fmt([0.0, 0.0, a.yaw]))
        ET.SubElement(frame, "attach", model=f"arm_{a.name}", body="base", prefix=a.prefix)
        worldbody.insert(i, frame)
    return ET.tostring(root, encoding="unicode"), files


def cell_spec(scene_path: Path | str, arms: list[CellArm], me: str) -> str:
    """A cell as one JSON line (for the render worker of arm ``me``), see :func:`cell_from_spec`."""
    import json

    return json.dumps(
        {
            "scene": str(Path(scene_path).resolve()),
            "me": me,
            "arms": [
                {"name": a.name, "robot": a.arm.key, "pos": list(a.pos), "yaw": a.yaw} for a in arms
            ],
        }
    )


def cell_from_spec(spec: str) -> tuple[Path, list[CellArm], str]:
    """The scene, the arms and the arm's own name from :func:`cell_spec`'s text."""
    import json

    from rtde_emu.physics.robots import robot_model

    d = json.loads(spec)
    arms = [
        CellArm(
            robot_model(a["robot"]),
            a["name"],
            cast("tuple[float, float, float]", tuple(float(v) for v in a["pos"])),
            float(a["yaw"]),
        )
        for a in d["arms"]
    ]
    return Path(d["scene"]), arms, str(d["me"])
