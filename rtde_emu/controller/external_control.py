"""The External Control URCap's program node: fetch the driver's script when a program plays.

Theory of operation
-------------------
UR's ROS drivers and C++ client library start their control script through the External
Control URCap: a PolyScope program holds the URCap's node, and when the program is played the
URCap connects to the remote PC (installation settings "Host IP" and "Custom port", 50002 by
default), sends ``request_program\\n`` and reads back the URScript the driver's ScriptSender
serves. That script becomes part of the program (header at the top, control loop where the node
is; see :func:`rtde_emu.script.urp.splice_external_control`).

The emulator does the same with the endpoint given by ``--external-control HOST:PORT``
(default ``127.0.0.1:50002``):

* **Loopback only.** The host must be a loopback address (127.0.0.0/8, ::1, ``localhost``), the
  emulator's rule for every outbound channel (controller/script_sockets.py): a program never
  reaches the network. Any other host is refused when the option is parsed.
* **Never in the tick.** :func:`request_program` blocks (connect, send, read) and runs on a
  worker thread started by the controller; the tick only starts the compiled result.
* **How much is read.** The URCap reads one line, then whatever is already buffered; the
  driver writes the whole script in one go and keeps the socket open. Here: everything that
  arrives until the peer closes or stays silent for :data:`IDLE_S` after the first byte, within
  :data:`READ_DEADLINE_S` and :data:`MAX_SCRIPT_BYTES`.
* **Failure** is what the URCap does: the program still runs, as a popup telling why the remote
  PC could not be reached (``Receive program failed``), then it ends.
"""

from __future__ import annotations

import socket
import time

from rtde_emu.controller.script_sockets import client_socket, resolve_loopback

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 50002
REQUEST = b"request_program\n"
CONNECT_TIMEOUT_S = 5.0  # the URCap's connect timeout
IDLE_S = 0.3
READ_DEADLINE_S = 10.0
MAX_SCRIPT_BYTES = 8 << 20


def parse_endpoint(text: str) -> tuple[str, int]:
    """``HOST:PORT`` (``[::1]:PORT`` for IPv6) -> ``(host, port)``.

    Raises:
        ValueError: malformed, port out of range, or a host that is not loopback.
    """
    host, sep, port_text = text.strip().rpartition(":")
    if not sep or not host:
        raise ValueError(f"expected HOST:PORT, got {text!r}")
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"port {port_text!r} is not a number") from None
    if not 0 < port < 65536:
        raise ValueError(f"port {port} is out of range")
    resolved = resolve_loopback(host.strip("[]"), None)
    if isinstance(resolved, str):
        raise ValueError(resolved)
    return resolved[0], port


def failure_script(host: str, port: int, reason: str) -> str:
    """The script the URCap runs when the remote PC cannot be reached."""
    text = (
        f"The connection to the remote PC at {host}:{port} could not be established. "
        f"Reason: {reason}"
    )
    text = text.replace("\\", "/").replace('"', "'")
    return f'popup("{text}", "Receive program failed", False, True, blocking=True)\nsync()\n'


def request_program(host: str, port: int) -> str:
    """Ask the driver at ``host:port`` for its script (blocking; call it off the tick).

    Returns the script text, or :func:`failure_script` when the driver cannot be reached or
    sends nothing.
    """
    resolved = resolve_loopback(host, None)
    if isinstance(resolved, str):
        return failure_script(host, port, resolved)
    addr, family = resolved
    try:
        with client_socket(family) as sock:
            sock.settimeout(CONNECT_TIMEOUT_S)
            sock.connect((addr, port))
            sock.sendall(REQUEST)
            data = _read_script(sock)
    except OSError as exc:
        return failure_script(host, port, exc.strerror or str(exc))
    if not data.strip():
        return failure_script(host, port, "the remote PC sent no program")
    return data.decode("utf-8", "replace")


def _read_script(sock: socket.socket) -> bytes:
    data = bytearray()
    deadline = time.monotonic() + READ_DEADLINE_S
    while len(data) < MAX_SCRIPT_BYTES:
        left = deadline - time.monotonic()
        if left <= 0:
            break
        sock.settimeout(min(left, IDLE_S) if data else left)
        try:
            chunk = sock.recv(65536)
        except TimeoutError:
            break
        if not chunk:
            break
        data += chunk
    return bytes(data[:MAX_SCRIPT_BYTES])
