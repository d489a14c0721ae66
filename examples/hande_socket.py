"""The Robotiq Hand-E through the gripper's socket server on the robot (port 63352), as the
Robotiq URCap serves it on a real UR: one text command per line, one reply per command.

Shared by the examples (``from hande_socket import Gripper``; run them from anywhere, Python
puts this folder on the path).
"""

import socket
import time


class Gripper:
    """The Robotiq Hand-E, through the gripper's socket server on the robot (port 63352)."""

    def __init__(self, ip: str) -> None:
        self.sock = socket.create_connection((ip, 63352), timeout=2.0)

    def command(self, text: str) -> str:
        self.sock.sendall(text.encode() + b"\n")
        return self.sock.recv(1024).decode().strip()

    def get(self, name: str) -> int:
        return int(self.command("GET " + name).split()[1])

    def activate(self) -> None:
        self.command("SET ACT 1")
        self.command("SET GTO 1")
        while self.get("STA") != 3:  # 3: activation finished
            time.sleep(0.1)

    def move(self, position: int, force: int = 100) -> int:
        """Go to ``position`` (0 open .. 255 closed); returns OBJ (2: holding an object)."""
        self.command(f"SET FOR {force}")
        self.command("SET SPE 128")
        self.command(f"SET POS {position}")
        time.sleep(0.1)
        while (obj := self.get("OBJ")) == 0:  # 0: still moving
            time.sleep(0.05)
        return obj
