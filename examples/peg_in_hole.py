"""Pick the peg up and insert it into the hole with a force-mode spiral search.

Start the emulator with the peg-in-hole scene, then run this program:

    .venv/bin/rtde-emu --scene peg_in_hole
    .venv/bin/python examples/peg_in_hole.py            # or: ... peg_in_hole.py 127.0.0.2

The hole is 1 mm wider than the peg on each side, and the peg is brought over it 2.2 mm off
(as a taught position or a camera would leave it). Pressing down in force mode, the tool
moves in a widening spiral until the peg's tip enters the hole; then x and y follow the
hole's walls (zero force there) while z pushes the peg to the bottom: the search UR's
force-control examples describe. ur_rtde moves the arm, the Hand-E is driven
through the Robotiq socket on port 63352, as on a real UR3e with a Robotiq Hand-E.
"""

import math
import sys
import time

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
SEARCH_S = 30.0  # give up after this long
SETTLE_S = 1.5  # time for an engaged peg to slide in once x/y follow the hole


def spiral_search(
    c: "rtde_control.RTDEControlInterface", r: "rtde_receive.RTDEReceiveInterface"
) -> bool:
    """Press down in force mode and widen a spiral until the tool sinks: True once the peg is in.

    Each time the peg's tip catches the hole, the spiral pauses while x/y follow the walls
    (:func:`_slide_in`); a peg that stays wedged is steered on along the spiral. Force mode
    stays on afterwards (still pressing down) until ``forceModeStop``.
    """
    contact_z = BLOCK_TOP + PEG_BELOW_TCP
    a = PITCH / (2 * math.pi)  # radius = a * theta
    start = last = time.monotonic()
    theta = 0.0
    _press(c)
    rearm = start  # when a caught tip may pause the spiral again
    while last - start < SEARCH_S:
        t = c.initPeriod()
        radius = a * theta
        omega = TANGENTIAL / math.hypot(radius, a)  # constant speed along the spiral
        vx = a * omega * math.cos(theta) - radius * omega * math.sin(theta)
        vy = a * omega * math.sin(theta) + radius * omega * math.cos(theta)
        c.speedL([vx, vy, 0.0, 0.0, 0.0, 0.0], 0.5, 0.0)
        if last >= rearm and r.getActualTCPPose()[2] < contact_z - ENGAGED:
            c.speedStop(0.5)
            time.sleep(0.02)  # as in _press: one command per controller cycle
            if _slide_in(c, r, contact_z):
                return True
            _press(c)  # wedged: steer on, and leave it a second before pausing again
            rearm = time.monotonic() + 1.0
        c.waitPeriod(t)
        now = time.monotonic()
        theta += omega * (now - last)
        last = now
    c.speedStop(0.5)
    return False


def _press(c: "rtde_control.RTDEControlInterface") -> None:
    """Force mode for the spiral: z presses down, x/y/rotations follow the speed commands."""
    task_frame = [0.0] * 6  # base frame
    compliant = [0, 0, 1, 0, 0, 0]
    wrench = [0.0, 0.0, -PRESS_N, 0.0, 0.0, 0.0]
    limits = [0.1, 0.1, 0.02, 1.0, 1.0, 1.0]  # z at most 2 cm/s
    c.forceMode(task_frame, compliant, wrench, 2, limits)
    # ur_rtde hands force mode and speed commands to the control script without waiting for
    # them to be taken, and the controller reads its input registers once per 2 ms cycle: two
    # commands in one cycle and only the last one counts. Give force mode a few cycles first.
    time.sleep(0.02)


def _slide_in(
    c: "rtde_control.RTDEControlInterface", r: "rtde_receive.RTDEReceiveInterface", contact_z: float
) -> bool:
    """The tip is in: stop steering and let x/y follow the hole's walls (zero force there)
    while z keeps pressing, so that a peg caught on the rim centres itself instead of being
    dragged along it. True once the tool has sunk DROP below the block's top."""
    wrench = [0.0, 0.0, -PRESS_N, 0.0, 0.0, 0.0]
    limits = [0.02, 0.02, 0.02, 1.0, 1.0, 1.0]
    c.forceMode([0.0] * 6, [1, 1, 1, 0, 0, 0], wrench, 2, limits)
    deadline = time.monotonic() + SETTLE_S
    while time.monotonic() < deadline:
        if r.getActualTCPPose()[2] < contact_z - DROP:
            return True
        time.sleep(0.01)
    return False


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

    c.zeroFtSensor()
    inserted = spiral_search(c, r)
    if inserted:
        time.sleep(2.0)  # still in force mode: the peg is pushed home, straight down
    c.forceModeStop()
    if not inserted:
        sys.exit("the spiral search did not find the hole")
    sunk = BLOCK_TOP + PEG_BELOW_TCP - r.getActualTCPPose()[2]
    gripper.move(0)  # let go: the peg stays in the hole (or, if it jammed, drops to its bottom)
    pose = r.getActualTCPPose()
    c.moveL([pose[0], pose[1], SAFE_Z, *DOWN], SPEED, ACCEL)
    c.stopScript()
    print(f"peg in the hole (the tool went {sunk * 1000:.1f} mm below the block's top)")


if __name__ == "__main__":
    main()
