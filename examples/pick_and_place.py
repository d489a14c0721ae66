"""Pick the red cube up and put it down in the green place area.

Start the emulator with the pick-and-place scene, then run this program:

    .venv/bin/rtde-emu --scene pick_and_place
    .venv/bin/python examples/pick_and_place.py            # or: ... pick_and_place.py 127.0.0.2

The arm moves with ur_rtde (pip install ur-rtde), the Hand-E gripper is driven through the
Robotiq socket on port 63352, exactly as on a real UR3e with a Robotiq Hand-E.
"""

import sys

import rtde_control
from hande_socket import Gripper

ROBOT_IP = sys.argv[1] if len(sys.argv) > 1 else "127.0.0.1"

DOWN = [0.0, 3.14159, 0.0]  # tool orientation (rotation vector): fingers pointing down
CUBE = [0.0, -0.30]  # x, y of the red cube, metres, in the robot's base frame
TARGET = [-0.22, -0.18]  # x, y of the centre of the green place area
GRIP_Z = 0.008  # fingertips 8 mm above the table: the pads cover the 30 mm cube
SAFE_Z = 0.12  # height for moving around
SPEED, ACCEL = 0.25, 1.2  # m/s, m/s^2


robot = rtde_control.RTDEControlInterface(ROBOT_IP)
gripper = Gripper(ROBOT_IP)
robot.setTcp([0.0, 0.0, 0.150, 0.0, 0.0, 0.0])  # TCP between the Hand-E fingertips

gripper.activate()
gripper.move(0)  # open

robot.moveL([*CUBE, SAFE_Z, *DOWN], SPEED, ACCEL)  # above the cube
robot.moveL([*CUBE, GRIP_Z, *DOWN], SPEED / 2, ACCEL)  # down around it
if gripper.move(255) != 2:  # close: OBJ 2 means the fingers stopped on the cube
    sys.exit("the gripper closed on nothing")
robot.moveL([*CUBE, SAFE_Z, *DOWN], SPEED, ACCEL)  # lift

robot.moveL([*TARGET, SAFE_Z, *DOWN], SPEED, ACCEL)  # above the place area
robot.moveL([*TARGET, GRIP_Z + 0.002, *DOWN], SPEED / 2, ACCEL)  # down to the table
gripper.move(0)  # open: the cube stays there
robot.moveL([*TARGET, SAFE_Z, *DOWN], SPEED, ACCEL)  # back up

robot.stopScript()
print("cube placed at", TARGET)
