"""The MuJoCo model of an arm, generated from its data table (:mod:`rtde_emu.physics.robots`).

One generator serves every arm: no hand-written XML per model. :func:`arm_mjcf` returns the
arm as MJCF text with the Robotiq Hand-E (``models/hande/hande.xml``) on its flange; a scene
gets it through :func:`rtde_emu.physics.scene.load_scene`.

*Kinematics.* The body chain follows the Menagerie UR models: shoulder at ``(0, 0, d1)``; upper
arm at ``(0, shoulder_offset, 0)`` turned by pi/2 about y; forearm at
``(0, -(shoulder_offset - elbow_offset), -a2)``; wrist 1 at ``(0, 0, -a3)`` turned by pi/2
about y; wrist 2 at ``(0, d4 - elbow_offset, 0)``; wrist 3 at
``(0, 0, d5)``; ``tool0`` at ``(0, d6, 0)`` with z out of the flange. The base body is yawed
by pi, so the MJCF world frame is UR's base frame and ``tool0`` equals UR's DH forward
kinematics (the lateral offsets cancel: they only place the geoms). This layout holds for
every UR arm because all of them have UR's DH structure (alpha = pi/2, 0, 0, pi/2, -pi/2, 0;
a1 = a4 = a5 = a6 = 0, d2 = d3 = 0); :func:`arm_mjcf` refuses any other table.

*Masses.* Link masses and centres of mass come from the table (UR's DH article gives the
centres in the DH link frames; they are moved into the body frames with the constant
transform between DH frame k and body k, computed here from the two chains at q = 0). Where
the table has inertia tensors (``link_inertias``, in the DH link frame about the centre of
mass) they are rotated into the body frame; elsewhere each link gets a solid-cylinder estimate
from its mass and the geoms' dimensions.

*Geometry.* Primitive geoms only (cylinders and capsules), sized from the arm's drives: the
UR3e's geometry, its radii scaled by the cube root of the shoulder's torque limit over the
UR3e's for the base, shoulder, upper arm and elbow, and of the wrist's for the wrists (a
joint's housing grows with its gearbox; the arms' offsets are no guide: the UR15's shoulder
offset is smaller than the UR3e's); lengths along the links come from the DH table. For the
UR3e the scales are 1, which reproduces the hand-measured UR3e model that
preceded this generator (docs/arms.md).

*Drives.* One torque motor per joint, ``ctrlrange`` = the arm's joint torque limits. Reflected
rotor inertia (``armature``) and joint damping are not published by UR; they are the UR3e's
guesses (0.04 kg m^2 for base, shoulder and elbow, 0.01 for the wrists; 0.5 Nm s/rad) scaled
by the joint's torque limit over the same joint's on the UR3e.
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rtde_emu.physics.kinematics import fk_frames, is_ur_type
from rtde_emu.physics.plant import ARM_JOINT_NAMES
from rtde_emu.physics.robots import RobotModel

MODELS_DIR = Path(__file__).resolve().parents[1] / "models"
HANDE_XML = MODELS_DIR / "hande" / "hande.xml"
"""The Robotiq Hand-E, attached to every arm's flange with the prefix ``hande_``."""

PHYSICS_OPTIONS = {"timestep": "0.001", "integrator": "implicitfast", "impratio": "10"}
"""The arm's physics options: two 1 ms steps per 2 ms tick (see mujoco_plant.py)."""

_UR3E_TORQUE = (54.0, 54.0, 28.0, 9.0, 9.0, 9.0)

_BODIES = (
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
)
_MOTORS = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")


def check_ur_structure(arm: RobotModel) -> None:
    """Raise ValueError unless ``arm`` has UR's DH structure (``kinematics.fk.ur_structure``)
    without joint offsets (the generator's layout needs both)."""
    if not (is_ur_type(arm) and all(abs(t) < 1e-12 for t in arm.dh_theta)):
        raise ValueError(f"{arm.name}: the DH table does not have UR's structure")


def _f(x: float) -> str:
    """A number as MJCF text: shortest repr, no ``-0``."""
    v = float(x)
    if v == 0.0:
        return "0"
    return repr(round(v, 12))


def _v(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


def _quat_mul(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def _quat_mat(q: NDArray[np.float64]) -> NDArray[np.float64]:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


_Q_ID = np.array([1.0, 0.0, 0.0, 0.0])
_Q_Y90 = np.array([1.0, 0.0, 1.0, 0.0]) / math.sqrt(2.0)  # MJCF quat "1 0 1 0"
_Q_YAW_PI = np.array([0.0, 0.0, 0.0, 1.0])  # MJCF quat "0 0 0 1"


def _chain(arm: RobotModel) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Each body's (pos, quat) relative to its parent, base first, then the six links."""
    a, d = arm.dh_a, arm.dh_d
    lateral = arm.shoulder_offset - arm.elbow_offset
    return [
        (np.zeros(3), _Q_YAW_PI),
        (np.array([0.0, 0.0, d[0]]), _Q_ID),
        (np.array([0.0, arm.shoulder_offset, 0.0]), _Q_Y90),
        (np.array([0.0, -lateral, -a[1]]), _Q_ID),
        (np.array([0.0, 0.0, -a[2]]), _Q_Y90),
        (np.array([0.0, d[3] - arm.elbow_offset, 0.0]), _Q_ID),
        (np.array([0.0, 0.0, d[4]]), _Q_ID),
    ]


def dh_to_body(arm: RobotModel) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """For links 1..6: (R, t) with ``x_body = R @ x_dh + t`` (constant: both ride the link)."""
    chain = _chain(arm)
    rot = np.eye(3)
    pos = np.zeros(3)
    world: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
    for p, q in chain:
        pos = pos + rot @ p
        rot = rot @ _quat_mat(q)
        world.append((rot.copy(), pos.copy()))
    frames = fk_frames(arm, [0.0] * 6)
    out = []
    for k in range(6):
        rb, pb = world[k + 1]
        f = frames[k]
        r = rb.T @ f[:3, :3]
        t = rb.T @ (f[:3, 3] - pb)
        out.append((r, t))
    return out


def _cyl_inertia(mass: float, r: float, length: float) -> tuple[float, float, float]:
    """Solid cylinder along z: (ixx, iyy, izz) about its centre."""
    ixx = mass * (3.0 * r * r + length * length) / 12.0
    return ixx, ixx, 0.5 * mass * r * r


def geometry_scales(arm: RobotModel) -> tuple[float, float]:
    """(big joints, wrists): the factors on the UR3e's geom radii (see the module text)."""
    big = (arm.torque_max[1] / _UR3E_TORQUE[1]) ** (1.0 / 3.0)
    wrist = (arm.torque_max[4] / _UR3E_TORQUE[4]) ** (1.0 / 3.0)
    return big, wrist


def wrist_1_drive(arm: RobotModel) -> tuple[float, float]:
    """The wrist 1 drive's extent along the forearm's y: from the UR3e's 30 mm (scaled) behind
    the joint to 5 mm short of the wrist 2 drive (UR3e: -0.030 .. 0.067)."""
    _, sw = geometry_scales(arm)
    return -0.03 * sw, arm.dh_d[3] - arm.elbow_offset - 0.032 * sw - 0.005


def _scaled_torque(arm: RobotModel, j: int) -> float:
    return arm.torque_max[j] / _UR3E_TORQUE[j]


@lru_cache(maxsize=32)
def arm_mjcf(arm: RobotModel, *, hande: bool = True) -> str:
    """The arm (and, with ``hande``, the Hand-E on its flange) as one MJCF document.

    Names: bodies ``base``, ``shoulder_link`` ... ``wrist_3_link``; joints and motors as UR
    names them (``shoulder_pan_joint`` / ``shoulder_pan`` ...); sites ``base``, ``tool0`` and
    ``tcp`` (the centre between the Hand-E's fingertips, 150 mm out of the flange; the flange
    itself without the Hand-E); camera ``wrist_camera``.
    """
    check_ur_structure(arm)
    a, d = arm.dh_a, arm.dh_d
    sb, sw = geometry_scales(arm)
    w1_lo, w1_hi = wrist_1_drive(arm)
    # the base casting ends 10 mm below the shoulder lift drive, or as low as a flat base
    # allows on arms whose shoulder sits low (CB3 UR5: d1 = 89 mm)
    base_top = max(d[0] - 0.045 * sb - 0.010, 0.03 * sb)
    pan_lo = max(-0.065 * sb, 0.025 * sb - d[0])  # the pan drive stops above the base foot
    l2, l3 = -a[1], -a[2]
    key = arm.key
    chain = _chain(arm)
    rt = dh_to_body(arm)

    # geoms per body: (xml, radius, length) of the main geom for the inertia estimate
    geoms: list[list[str]] = [[] for _ in range(7)]
    main: list[tuple[float, float]] = [(0.0, 0.0)] * 7
    geoms[0] = [
        f'<geom name="base_foot" class="dark" size="{_v(0.064 * sb, 0.01 * sb)}" '
        f'pos="{_v(0, 0, 0.01 * sb)}"/>',
        # up to 10 mm below the shoulder lift drive
        f'<geom name="base_body" class="cap" size="{_v(0.048 * sb, (base_top - 0.02 * sb) / 2)}" '
        f'pos="{_v(0, 0, (base_top + 0.02 * sb) / 2)}"/>',
    ]
    geoms[1] = [
        f'<geom name="shoulder_pan" class="link" type="cylinder" '
        f'size="{_v(0.045 * sb, (0.030 * sb - pan_lo) / 2)}" '
        f'pos="{_v(0, 0, (0.030 * sb + pan_lo) / 2)}"/>',
        f'<geom name="shoulder_cap" class="cap" size="{_v(0.0455 * sb, 0.006 * sb)}" '
        f'pos="{_v(0, 0, 0.034 * sb)}"/>',
    ]
    main[1] = (0.045 * sb, 0.095 * sb)
    geoms[2] = [
        f'<geom name="shoulder_lift" class="cap" size="{_v(0.045 * sb, 0.05 * sb)}" '
        f'pos="{_v(0, -0.005 * sb, 0)}" quat="1 -1 0 0"/>',
        f'<geom name="upper_arm" class="link" size="{_f(0.035 * sb)}" '
        f'fromto="{_v(0, 0, 0.05 * sb, 0, 0, l2 - 0.04855 * sb)}"/>',
        f'<geom name="elbow_upper" class="cap" size="{_v(0.040 * sb, 0.045 * sb)}" '
        f'pos="{_v(0, -0.005 * sb, l2)}" quat="1 -1 0 0"/>',
    ]
    main[2] = (0.035 * sb, l2)
    geoms[3] = [
        f'<geom name="elbow_fore" class="cap" size="{_v(0.038 * sb, 0.038 * sb)}" '
        f'pos="{_v(0, 0.005 * sb, 0)}" quat="1 -1 0 0"/>',
        f'<geom name="forearm" class="link" size="{_f(0.030 * sb)}" '
        f'fromto="{_v(0, 0, 0.045 * sb, 0, 0, l3 - 0.0382 * sb)}"/>',
        # the wrist 1 drive sits in the forearm's end, reaching to 5 mm short of wrist 2
        f'<geom name="wrist_1" class="cap" size="{_v(0.032 * sw, (w1_hi - w1_lo) / 2)}" '
        f'pos="{_v(0, (w1_hi + w1_lo) / 2, l3)}" quat="1 -1 0 0"/>',
    ]
    main[3] = (0.030 * sb, l3)
    main[4] = (0.032 * sw, 0.097 * sw)
    geoms[5] = [
        f'<geom name="wrist_2" class="cap" size="{_v(0.032 * sw, 0.0375 * sw)}" '
        f'pos="{_v(0, 0, 0.0125 * sw)}"/>',
    ]
    main[5] = (0.032 * sw, 0.075 * sw)
    geoms[6] = [
        f'<geom name="wrist_3" class="cap" size="{_v(0.032 * sw, 0.034 * sw)}" '
        f'pos="{_v(0, 0.002 * sw, 0)}" quat="1 -1 0 0"/>',
        f'<geom name="tool_flange" class="flange" size="{_v(0.0315 * sw, 0.0145 * sw)}" '
        f'pos="{_v(0, d[5] - 0.0145 * sw, 0)}" quat="1 -1 0 0"/>',
    ]
    main[6] = (0.032 * sw, 0.068 * sw)

    def inertial(k: int) -> str:
        """Link k (1..6): mass, centre of mass and inertia in body k's frame."""
        mass = arm.link_masses[k - 1]
        r, t = rt[k - 1]
        com_dh = np.asarray(arm.link_coms[k - 1] if arm.link_coms else (0.0, 0.0, 0.0))
        com = r @ com_dh + t
        if arm.link_inertias:
            ixx, iyy, izz, ixy, ixz, iyz = arm.link_inertias[k - 1]
            i_dh = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
            i_b = r @ i_dh @ r.T
            if abs(i_b[0, 1]) + abs(i_b[0, 2]) + abs(i_b[1, 2]) < 1e-12:
                spec = f'diaginertia="{_v(i_b[0, 0], i_b[1, 1], i_b[2, 2])}"'
            else:
                six = (i_b[0, 0], i_b[1, 1], i_b[2, 2], i_b[0, 1], i_b[0, 2], i_b[1, 2])
                spec = f'fullinertia="{_v(*six)}"'
        else:
            rad, length = main[k]
            ixx, iyy, izz = _cyl_inertia(mass, rad, max(length, 2 * rad))
            # the estimate's long axis is the body's z for the upper arm and forearm, y for
            # the wrists' drives (their geoms are turned onto y)
            if k in (2, 3, 5):
                spec = f'diaginertia="{_v(ixx, iyy, izz)}"'
            else:
                spec = f'diaginertia="{_v(ixx, izz, iyy)}"'
        return f'<inertial mass="{_f(mass)}" pos="{_v(*com)}" {spec}/>'

    def joint(k: int) -> str:
        j = k - 1
        cls = "size1" if j < 3 else "size0"
        axis = ' axis="0 0 1"' if j in (0, 4) else ""
        if j == 5 and arm.wrist3_unlimited:
            rng = ' limited="false"'
        else:
            rng = f' range="{_v(arm.q_min[j], arm.q_max[j])}"'
        arm_ = (0.04 if j < 3 else 0.01) * _scaled_torque(arm, j)
        damp = 0.5 * _scaled_torque(arm, j)
        return (
            f'<joint name="{ARM_JOINT_NAMES[j]}" class="{cls}"{axis}{rng} '
            f'armature="{_f(arm_)}" damping="{_f(damp)}"/>'
        )

    def quat_attr(q: NDArray[np.float64]) -> str:
        if np.allclose(q, _Q_ID):
            return ""
        if np.allclose(q, _Q_Y90):
            return ' quat="1 0 1 0"'
        return f' quat="{_v(*q)}"'

    tool = [
        f'<site name="tool0" pos="{_v(0, d[5], 0)}" quat="1 -1 0 0" size="0.005" group="4"/>',
        f'<frame pos="{_v(0, d[5], 0)}" quat="1 -1 0 0">',
    ]
    if hande:
        tool += [
            "  <!-- Hand-E TCP: centre of the fingertips, 150 mm out of the flange -->",
            '  <site name="tcp" pos="0 0 0.150" size="0.005" rgba="1 0.3 0.1 1" group="4"/>',
            "  <!-- Robotiq wrist camera on the coupling ring, looking along tool z;",
            "       image up is tool -x (the side away from the camera) -->",
            '  <geom name="wrist_camera_housing" class="dark" type="box"',
            '        size="0.0125 0.018 0.011" pos="0.049 0 0.011"/>',
            '  <camera name="wrist_camera" pos="0.049 0 0.023" xyaxes="0 -1 0 -1 0 0" fovy="58"/>',
            '  <attach model="hande" body="body" prefix="hande_"/>',
        ]
    else:
        tool += ['  <site name="tcp" pos="0 0 0" size="0.005" rgba="1 0.3 0.1 1" group="4"/>']
    tool.append("</frame>")

    # nest the bodies
    inner = tool
    for k in range(6, 0, -1):
        p, q = chain[k]
        body = [
            f'<body name="{_BODIES[k - 1]}" pos="{_v(*p)}"{quat_attr(q)}>',
            "  " + inertial(k),
            "  " + joint(k),
            *("  " + g for g in geoms[k]),
            *("  " + line for line in inner),
            "</body>",
        ]
        inner = body
    base_mass = arm.base_mass
    # the UR3e's base estimate (a 2 kg cylinder), scaled by mass and size
    bixx = 0.0030 * base_mass / 2.0 * sb * sb
    bizz = 0.0041 * base_mass / 2.0 * sb * sb
    base = [
        "<!-- yaw by pi: makes the MJCF world frame equal to UR's base frame -->",
        f'<body name="base" quat="0 0 0 1" childclass="{key}">',
        f'  <inertial mass="{_f(base_mass)}" pos="{_v(0, 0, 0.04 * sb)}" '
        f'diaginertia="{_v(bixx, bixx, bizz)}"/>',
        "  <!-- UR base frame as a site, so poses can be read relative to it in any scene -->",
        '  <site name="base" quat="0 0 0 1" size="0.005" group="4"/>',
        *("  " + g for g in geoms[0]),
        *("  " + line for line in inner),
        "</body>",
    ]
    motors = [
        f'<motor name="{_MOTORS[j]}" class="{key}" joint="{ARM_JOINT_NAMES[j]}" '
        f'ctrlrange="{_v(-arm.torque_max[j], arm.torque_max[j])}"/>'
        for j in range(6)
    ]
    hande_asset = f'<model name="hande" file="{HANDE_XML}"/>' if hande else ""
    ind = "\n      "
    return f"""<!--
  {arm.name} generated by rtde_emu.physics.arm_model from its data table (physics/robots.py).
  Sources of the figures: {arm.sources or "see physics/robots.py"}
-->
<mujoco model="{key}">
  <compiler angle="radian" autolimits="true"/>
  <option {" ".join(f'{k}="{v}"' for k, v in PHYSICS_OPTIONS.items())}/>
  <asset>
    <material name="ur_link" rgba="0.80 0.82 0.84 1"/>
    <material name="ur_cap" rgba="0.33 0.52 0.70 1"/>
    <material name="ur_dark" rgba="0.18 0.19 0.21 1"/>
    <material name="ur_flange" rgba="0.62 0.64 0.66 1"/>
    {hande_asset}
  </asset>
  <default>
    <default class="{key}">
      <joint axis="0 1 0"/>
      <default class="size1"/>
      <default class="size0"/>
      <default class="link">
        <geom type="capsule" material="ur_link" contype="1" conaffinity="1" condim="3"
              friction="0.6 0.005 0.0001"/>
        <default class="cap"><geom type="cylinder" material="ur_cap"/></default>
        <default class="dark"><geom type="cylinder" material="ur_dark"/></default>
        <default class="flange"><geom type="cylinder" material="ur_flange"/></default>
      </default>
    </default>
  </default>
  <worldbody>
      {ind.join(base)}
  </worldbody>
  <contact>
    <!-- the shoulder housing rests on the base casting; the shoulder lift drive, coaxial with
         its joint, sits on it too on arms with a low shoulder; the wrist 2 drive is mounted
         against the wrist 1 drive at the forearm's end: none of these pairs can meet
         otherwise than they are built -->
    <exclude body1="base" body2="shoulder_link"/>
    <exclude body1="base" body2="upper_arm_link"/>
    <exclude body1="forearm_link" body2="wrist_2_link"/>
  </contact>
  <actuator>
      {ind.join(motors)}
  </actuator>
</mujoco>
"""
