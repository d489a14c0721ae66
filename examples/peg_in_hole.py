"""Pick the peg up and insert it into the hole with a force-mode spiral search.

Start the emulator with the peg-in-hole scene, then run this program:

    .venv/bin/rtde-emu --scene peg_in_hole
    .venv/bin/python examples/peg_in_hole.py            # or: ... peg_in_hole.py 127.0.0.2

The hole is 1 mm wider than the peg on each side, and the peg is brought over it 2.2 mm off
(as a taught position or a camera would leave it). Pressing down in force mode, the tool
moves in a widening spiral until the peg's tip enters the hole; then x and y follow the
hole's walls (zero force there) while z pushes the peg to the bottom: the search UR's
force-control examples describe, run on the controller as a URScript function. ur_rtde
moves the arm and sends the search, the Hand-E is driven through the Robotiq socket on port
63352, as on a real UR3e with a Robotiq Hand-E.
"""

import sys

import rtde_control
import rtde_receive
from hande_socket import Gripper

ROBOT_IP = sys.argv[1] if len(sys.argv) > 1 else "127.0.0.1"

DOWN = [0.0, 3.14159, 0.0]  # tool orientation (rotation vector): fingers pointing down
PEG = [0.10, -0.30]  # x, y of the peg, metres, in the robot's base frame
HOLE = [-0.10, -0.30]  # x, y of the hole's centre
OFFSET = [0.0020, 0.0010]  # where the peg really arrives: 2.2 mm off the hole's centre
GRIP_Z = 0.045  # fingertips 15 mm below the peg's 60 mm top
SAFE_Z = 0.14  # height for moving around
BLOCK_TOP = 0.030  # the hole block's top surface
PEG_BELOW_TCP = 0.045  # the peg's bottom under the fingertips once grasped
SPEED, ACCEL = 0.25, 1.2  # m/s, m/s^2

PRESS_N = 5.0  # force pressing the peg down while searching
PITCH = 0.0008  # spiral: radius growth per turn (below the 1 mm clearance, so no gap is skipped)
TANGENTIAL = 0.008  # spiral: tool speed along the path, m/s
ENGAGED = 0.001  # the peg's tip has entered the hole once the tool sank this far
DROP = 0.004  # the peg is in when the tool has sunk this far below the block's top
SEARCH_S = 20.0  # give up after this long (robot time)
SETTLE_S = 1.5  # time for an engaged peg to slide in once x/y follow the hole


SEARCH = """\
zero_ftsensor()
contact_z = {contact_z}
a = {pitch} / (2 * 3.14159265359)
theta = 0.0
elapsed = 0.0
rearm = 0.0
found = False
press = [0, 0, -{press}, 0, 0, 0]
force_mode(p[0, 0, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0], press, 2, [0.1, 0.1, 0.02, 1, 1, 1])
while (not found) and elapsed < {search_s}:
  radius = a * theta
  omega = {tangential} / sqrt(radius * radius + a * a)
  vx = a * omega * cos(theta) - radius * omega * sin(theta)
  vy = a * omega * sin(theta) + radius * omega * cos(theta)
  speedl([vx, vy, 0, 0, 0, 0], 0.5, 0.002)
  theta = theta + omega * 0.002
  elapsed = elapsed + 0.002
  if elapsed >= rearm and get_actual_tcp_pose()[2] < contact_z - {engaged}:
    stopl(0.5)
    force_mode(p[0, 0, 0, 0, 0, 0], [1, 1, 1, 0, 0, 0], press, 2, [0.02, 0.02, 0.02, 1, 1, 1])
    settle = 0.0
    while (not found) and settle < {settle_s}:
      sync()
      settle = settle + 0.002
      if get_actual_tcp_pose()[2] < contact_z - {drop}:
        found = True
      end
    end
    elapsed = elapsed + settle
    if not found:
      force_mode(p[0, 0, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0], press, 2, [0.1, 0.1, 0.02, 1, 1, 1])
      rearm = elapsed + 1.0
    end
  end
end
stopl(0.5)
if found:
  sleep(2.0)
end
end_force_mode()
"""
"""The search, as a URScript function run on the controller (see :func:`spiral_search`)."""


def spiral_search(c: "rtde_control.RTDEControlInterface") -> None:
    """Press down in force mode and widen a spiral until the peg's tip enters the hole.

    The search runs on the controller, as UR's force-control examples do: a URScript function
    sent with ``sendCustomScriptFunction``, one ``speedl`` per 2 ms control cycle, so its
    path does not depend on this program's timing. Each time the tool sinks (the tip caught
    the hole), the spiral pauses while x/y follow the hole's walls at zero force and z keeps
    pressing; the peg slides in, or, still wedged after SETTLE_S, is steered on along the
    spiral. Once in, it is pushed home for 2 s, then force mode ends. ur_rtde returns when the
    function has ended and loads its own control script again.
    """
    script = SEARCH.format(
        contact_z=BLOCK_TOP + PEG_BELOW_TCP, pitch=PITCH, press=PRESS_N, search_s=SEARCH_S,
        tangential=TANGENTIAL, engaged=ENGAGED, settle_s=SETTLE_S, drop=DROP,
    )  # fmt: skip
    if not c.sendCustomScriptFunction("spiral_search", script):
        sys.exit("the controller did not run the search")


def main() -> None:
    c = rtde_control.RTDEControlInterface(ROBOT_IP)
    r = rtde_receive.RTDEReceiveInterface(ROBOT_IP)
    gripper = Gripper(ROBOT_IP)
    c.setTcp([0.0, 0.0, 0.150, 0.0, 0.0, 0.0])  # TCP between the Hand-E fingertips

    gripper.activate()
    gripper.move(0)  # open
    c.moveL([*PEG, SAFE_Z, *DOWN], SPEED, ACCEL)  # above the peg
    c.moveL([*PEG, GRIP_Z, *DOWN], SPEED / 2, ACCEL)  # down around it
    if gripper.move(255, force=255) != 2:  # OBJ 2: the fingers stopped on the peg
        sys.exit("the gripper closed on nothing")
    c.moveL([*PEG, SAFE_Z, *DOWN], SPEED, ACCEL)  # lift

    above = [HOLE[0] + OFFSET[0], HOLE[1] + OFFSET[1]]
    c.moveL([*above, SAFE_Z, *DOWN], SPEED, ACCEL)
    c.moveL([*above, BLOCK_TOP + PEG_BELOW_TCP + 0.01, *DOWN], SPEED / 4, ACCEL)  # 1 cm above

    spiral_search(c)
    sunk = BLOCK_TOP + PEG_BELOW_TCP - r.getActualTCPPose()[2]
    if sunk < DROP:
        sys.exit("the spiral search did not find the hole")
    gripper.move(0)  # let go: the peg stays in the hole (or, if it jammed, drops to its bottom)
    pose = r.getActualTCPPose()
    c.moveL([pose[0], pose[1], SAFE_Z, *DOWN], SPEED, ACCEL)
    c.stopScript()
    print(f"peg in the hole (the tool went {sunk * 1000:.1f} mm below the block's top)")


if __name__ == "__main__":
    main()
