"""The wrist camera's render worker: a child process that draws frames of the scene.

Theory of operation
-------------------
Rendering a 640x480 frame takes tens of milliseconds with Mesa's software rasteriser, far more
than a 2 ms tick, so it happens in a separate **process** that owns its own copy of the scene
and its OpenGL context (:mod:`rtde_emu.physics.render`). The HTTP adapter hands it a
:class:`~rtde_emu.controller.world.WorldSnapshot` (a copy of ``qpos`` taken between two ticks)
and gets JPEG bytes back over a pipe (length-prefixed JSON header + payload). The worker runs
at a lower CPU priority than the emulator.

*Warm before it is asked.* The worker's start costs about 0.8 s of CPU (NumPy and MuJoCo
imports ~0.3 s, the GL and MuJoCo render contexts ~0.4 s, llvmpipe compiling its shaders at the
first draw ~0.05 s), more than a client waits for its first frame. So it is started with the
HTTP process, not at the first request: the emulator starts it beside that process, which
takes it over (:meth:`RenderWorker.adopt`, server/http_process.py); else the process starts it
itself (:meth:`RenderWorker.launch`). Started as a program (``rtde-emu``), the emulator starts
it earlier still, before its own imports (about 0.9 s: :func:`start_early`), and the HTTP
process is handed that one (:func:`take_early`). The worker draws one frame for nothing
(``SceneRenderer.warm_up``) before it says it is ready, and a request finds it waiting. This
module imports neither NumPy nor GL nor asyncio: the worker imports what it draws with, and the
emulator, which starts it, nothing it does not need.

*No GL.* ``probe()`` only checks that a GL platform library is installed; ``start()`` tries
each backend of ``GL_BACKENDS`` (EGL, then OSMesa) until one renders. If none can, ``error``
says why and frames raise :class:`RuntimeError`.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Protocol

from rtde_emu.physics.render import GL_BACKENDS
from rtde_emu.server import framing

if TYPE_CHECKING:  # asyncio: imported by the HTTP process's frames, not by the worker
    import asyncio

    from rtde_emu.controller.world import WorldSnapshot

WORKER_START_TIMEOUT_S = 30.0
MAX_FRAME_BYTES = 16 * 1024 * 1024  # a JPEG reply, read whole by the event loop
MAX_MESSAGE_HEADER_BYTES = 16 * 1024
WORKER_LIMITS = {"max_header": MAX_MESSAGE_HEADER_BYTES, "max_payload": MAX_FRAME_BYTES}
JPEG_QUALITY = 85


class _Process(Protocol):
    """A worker process: a :class:`subprocess.Popen` of this process's, or one handed over."""

    pid: int
    stdin: IO[bytes] | None
    stdout: IO[bytes] | None

    def kill(self) -> None: ...

    def wait(self, timeout: float | None = None) -> int | None: ...


class RenderWorker:
    """A child process that renders frames of the scene (see the module docstring).

    ``start()`` blocks until a backend works or all failed; ``frame()`` blocks for one frame.
    Both are meant for worker threads, never the event loop or the tick thread.
    """

    def __init__(
        self,
        scene: Path | None,
        *,
        robot: str = "ur3e",
        cell: str | None = None,
        off_reason: str = "no MuJoCo scene",
    ) -> None:
        self.scene = None if scene is None else Path(scene).resolve()
        self.robot = robot
        self.cell = cell  # physics/scene.py cell_spec: this arm's camera in a cell
        self.backend: str | None = None
        self.renderer_name = ""
        self.error: str | None = "the camera is starting" if scene else off_reason
        self.ready = threading.Event()
        self._proc: _Process | None = None
        # the process started for a backend and not yet greeted (launch(), start())
        self._starting: tuple[str, _Process] | None = None
        self._closed = False
        self._probed = False
        self._lock = threading.Lock()
        self._start_lock = threading.Lock()
        self._pipes: tuple[asyncio.StreamReader, asyncio.WriteTransport] | None = None
        self._alock: asyncio.Lock | None = None

    @property
    def available(self) -> bool:
        return self._proc is not None and self.error is None

    def probe(self) -> str | None:
        """Cheap start-up check (no process): the reason rendering cannot work, or None.

        Looks for the GL platform libraries only; whether they really render is found out by
        :meth:`start`.
        """
        if self.scene is None:
            self.ready.set()
            return self.error
        if not any(_gl_library_present(b) for b in gl_backends()):
            chosen = os.environ.get("MUJOCO_GL")
            self.error = (
                f"no OpenGL for offscreen rendering (MUJOCO_GL={chosen})"
                if chosen
                else "no OpenGL for offscreen rendering (neither libEGL nor libOSMesa is installed)"
            )
            self.ready.set()
            return self.error
        return None

    def launch(self) -> str | None:
        """:meth:`probe`, then start the worker process of the first GL backend and return at
        once, without waiting for it: it comes up beside whatever the caller does next, and
        :meth:`start` later waits for its greeting. Returns the probe's reason, or None.
        Once is enough: later calls start none, nor does a call after :meth:`adopt`."""
        with self._start_lock:
            if self.ready.is_set():
                return self.error
            if self._probed:
                return None
            self._probed = True
            reason = self.probe()
            if reason is not None:
                handed, self._starting = self._starting, None
                if handed is not None:  # of no use: it has no GL library to draw with
                    _stop(handed[1])
                return reason
            backends = gl_backends()
            if self._starting is None and backends:
                proc = self._popen(backends[0])
                if not isinstance(proc, str):
                    self._starting = (backends[0], proc)
            return None

    def start(self) -> None:
        """Start the worker (once; later calls return at once). Blocks until it is known."""
        with self._start_lock:
            if not self.ready.is_set():
                self._start()

    def _start(self) -> None:
        try:
            if self.scene is None:
                return
            if self._closed:
                self.error = "the camera is closed"
                return
            reasons = []
            for backend in gl_backends():
                proc = self._worker_for(backend)
                ok, reason = (False, proc) if isinstance(proc, str) else self._greet(backend, proc)
                if ok:
                    self.error = None
                    return
                reasons.append(f"{backend}: {reason}")
            if not reasons:
                reasons.append(f"MUJOCO_GL={os.environ.get('MUJOCO_GL')}")
            text = "no OpenGL for offscreen rendering (" + "; ".join(reasons) + ")"
            self.error = " ".join(text.split())  # one line
        finally:
            self.ready.set()

    def _worker_for(self, backend: str) -> _Process | str:
        """The process :meth:`launch` started for ``backend``, else a new one; or why none."""
        starting, self._starting = self._starting, None
        if starting is not None:
            if starting[0] == backend:
                self._starting = starting
                return starting[1]
            _stop(starting[1])  # launched for a backend no longer chosen (MUJOCO_GL)
        if self._closed:
            return "closed while starting"
        proc = self._popen(backend)
        if not isinstance(proc, str):
            self._starting = (backend, proc)
        return proc

    def _popen(self, backend: str) -> subprocess.Popen[bytes] | str:
        """The worker process for ``backend``, started; or why it could not be."""
        assert self.scene is not None, "started only with a scene"
        return spawn_worker(self.scene, self.robot, self.cell, backend)

    def adopt(self, backend: str, pid: int, stdin_fd: int, stdout_fd: int) -> None:
        """Take over a worker process for ``backend`` that another process started
        (:func:`spawn_worker`) and handed over with the ends of its pipes: the emulator starts
        the HTTP process's worker beside that process (server/http_process.py). :meth:`start`
        waits for its greeting as for one :meth:`launch` started."""
        with self._start_lock:
            if self._starting is None and not self.ready.is_set():
                self._starting = (backend, _Handed(pid, stdin_fd, stdout_fd))

    def _greet(self, backend: str, proc: _Process) -> tuple[bool, str]:
        """Wait for ``proc``'s first message: ready to draw, or why it cannot."""
        timer = threading.Timer(WORKER_START_TIMEOUT_S, proc.kill)
        timer.start()
        try:
            hello, _ = framing.read_blocking(proc.stdout, **WORKER_LIMITS)  # type: ignore[arg-type]
        except (OSError, ValueError, EOFError) as exc:
            hello = {"ok": False, "error": f"worker exited ({exc or 'no reply'})"}
        finally:
            timer.cancel()
            self._starting = None
        if hello.get("ok") and self._closed:
            hello = {"ok": False, "error": "closed while starting"}
        if not hello.get("ok"):
            _stop(proc)
            return False, str(hello.get("error"))
        self._proc = proc
        self.backend = backend
        self.renderer_name = str(hello.get("renderer", ""))
        return True, ""

    def _ready(self, qpos: bytes | None) -> _Process:
        """The worker process for one frame of ``qpos``, or the reason there is none."""
        proc = self._proc
        if proc is None or self.error is not None:
            raise RuntimeError(self.error or "the camera is unavailable")
        if qpos is None:
            raise RuntimeError("no MuJoCo scene to render")
        return proc

    def frame(
        self, snap: WorldSnapshot, *, camera: str, kind: str, width: int, height: int
    ) -> bytes:
        """One JPEG of the world in ``snap``.

        Raises:
            RuntimeError: the camera is unavailable, or the worker failed.
            ValueError: the worker rejected the request (unknown camera, size out of range).
        """
        proc = self._ready(snap.qpos)
        header = {"camera": camera, "kind": kind, "width": width, "height": height}
        with self._lock:
            try:
                framing.write_blocking(proc.stdin, header, snap.qpos)  # type: ignore[arg-type]
                reply, payload = framing.read_blocking(proc.stdout, **WORKER_LIMITS)  # type: ignore[arg-type]
            except (OSError, ValueError, EOFError) as exc:
                self.error = f"the render worker stopped ({exc})"
                proc.kill()
                raise RuntimeError(self.error) from exc
        if not reply.get("ok"):
            raise ValueError(str(reply.get("error")))
        return payload

    async def frame_async(
        self,
        qpos: bytes | None,
        *,
        camera: str,
        kind: str,
        width: int,
        height: int,
        timeout: float = 10.0,
    ) -> bytes:
        """:meth:`frame` for the event loop: the pipe I/O runs in the loop, no thread hop.

        Once used, the worker's pipes belong to the loop (:meth:`frame` must not be used). A
        worker that does not answer within ``timeout`` is stopped (its late reply would
        answer the next request).

        Raises:
            RuntimeError: the camera is unavailable, or the worker failed.
            ValueError: the worker rejected the request (unknown camera, size out of range).
        """
        import asyncio

        proc = self._ready(qpos)
        if self._pipes is None:
            loop = asyncio.get_running_loop()
            reader = asyncio.StreamReader(limit=MAX_FRAME_BYTES)
            await loop.connect_read_pipe(lambda: asyncio.StreamReaderProtocol(reader), proc.stdout)
            transport, _ = await loop.connect_write_pipe(asyncio.BaseProtocol, proc.stdin)
            self._pipes = (reader, transport)
            self._alock = asyncio.Lock()
        reader, transport = self._pipes
        header = {"camera": camera, "kind": kind, "width": width, "height": height}
        async with self._alock:  # type: ignore[union-attr]
            try:
                transport.write(framing.encode(header, qpos or b""))
                reply, payload = await asyncio.wait_for(
                    framing.read(reader, **WORKER_LIMITS), timeout
                )
            except TimeoutError:
                self.error = f"the render worker did not answer within {timeout:g} s"
                proc.kill()
                raise RuntimeError(self.error) from None
            except (OSError, ValueError, asyncio.IncompleteReadError) as exc:
                self.error = f"the render worker stopped ({exc})"
                proc.kill()
                raise RuntimeError(self.error) from exc
        if not reply.get("ok"):
            raise ValueError(str(reply.get("error")))
        return payload

    def close(self) -> None:
        if self._pipes is not None:
            self._pipes[1].close()
            self._pipes = None
        self._closed = True
        starting, self._starting = self._starting, None
        if starting is not None:  # launched, or still greeting (that thread then reads EOF)
            _stop(starting[1])
        proc, self._proc = self._proc, None
        if proc is not None:
            try:
                proc.stdin.close()  # type: ignore[union-attr]
                proc.wait(timeout=1.0)
            except (OSError, subprocess.TimeoutExpired):
                proc.kill()
                proc.wait()
            _close_pipes(proc)


def spawn_worker(
    scene: Path, robot: str, cell: str | None, backend: str
) -> subprocess.Popen[bytes] | str:
    """A render worker process for ``scene`` drawn with GL ``backend``, started (it greets on
    its stdout when it can draw, :func:`render_worker_main`); or why it could not be."""
    env = dict(os.environ)
    env["MUJOCO_GL"] = backend
    env["PYOPENGL_PLATFORM"] = backend
    # NumPy's OpenBLAS starts a thread per core at import (70 ms of CPU, which then spin for a
    # while): the worker's arrays are an image's, far too small for threads
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    root = str(Path(__file__).resolve().parents[2])  # this rtde_emu, installed or not
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH", "")) if p)
    code = "from rtde_emu.server.camera import render_worker_main; render_worker_main()"
    try:
        proc = subprocess.Popen(
            [sys.executable, "-c", code, str(Path(scene).resolve()), robot, cell or ""],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            env=env,
        )
    except OSError as exc:
        return str(exc)
    # the lowest priority from the start: a camera nobody may ever read must not take the CPU
    # from anything else. On a machine with a core to spare its set-up runs at once all the
    # same (the first frame is ready about when the ports open); where robots start side by
    # side (a fleet: 16 starting on two cores) it waits for them instead of slowing them
    with contextlib.suppress(OSError):
        os.setpriority(os.PRIO_PROCESS, proc.pid, 19)
    return proc


class _Handed:
    """A worker process started by another process and handed over (:meth:`RenderWorker.adopt`):
    the ends of its pipes, and its pid to kill it by. Its parent waits for it."""

    def __init__(self, pid: int, stdin_fd: int, stdout_fd: int) -> None:
        self.pid = pid
        self.stdin: IO[bytes] | None = os.fdopen(stdin_fd, "wb")
        self.stdout: IO[bytes] | None = os.fdopen(stdout_fd, "rb")

    def kill(self) -> None:
        # safe by pid: the parent reaps the worker only once this process has ended
        with contextlib.suppress(OSError):
            os.kill(self.pid, signal.SIGKILL)

    def wait(self, timeout: float | None = None) -> int | None:
        return None  # not ours to wait for: the pipes' end tells that it is gone


# The worker the program's entry started before its imports (rtde_emu/__main__.py), with what
# it was started for: (scene, robot, cell, GL backend). One per process, taken once.
_early: tuple[tuple[str, str, str, str], subprocess.Popen[bytes]] | None = None


def start_early(scene: Path, robot: str, cell: str | None = None) -> None:
    """Start the render worker for ``scene`` now, at the program's entry: its set-up (about
    0.8 s of CPU) then runs on the other core while this process imports and builds the robot
    (about 1 s), and the first frame is ready about when the ports open. The HTTP process takes
    it over (:func:`take_early`); one never taken ends with this process (the worker exits when
    its parent does, or at the end of its pipes)."""
    global _early
    backends = gl_backends()
    if _early is not None or not backends:
        return
    proc = spawn_worker(scene, robot, cell, backends[0])
    if isinstance(proc, subprocess.Popen):
        _early = ((str(Path(scene).resolve()), robot, cell or "", backends[0]), proc)


def take_early(
    scene: Path, robot: str, cell: str | None, backend: str
) -> subprocess.Popen[bytes] | None:
    """The worker :func:`start_early` started, if it was for this scene, arm, cell and
    backend (else it is stopped: a worker drawing another scene is of no use); once."""
    global _early
    early, _early = _early, None
    if early is None:
        return None
    if early[0] == (str(Path(scene).resolve()), robot, cell or "", backend):
        return early[1]
    _stop(early[1])
    return None


def launch_from_args(argv: list[str]) -> RenderWorker:
    """The HTTP process's render worker, launched (:meth:`RenderWorker.launch`): its scene,
    arm and cell from that process's command line (``--scene``, ``--robot``, ``--cell``,
    ``--off-reason``; ``main`` in server/http_process.py reads the rest)."""
    import argparse

    ap = argparse.ArgumentParser(add_help=False)
    ap.add_argument("--off-reason", default="no MuJoCo scene")
    ap.add_argument("--scene", default=None)
    ap.add_argument("--robot", default="ur3e")
    ap.add_argument("--cell", default=None)
    ap.add_argument("--worker", default=None)  # BACKEND:PID:STDIN_FD:STDOUT_FD, handed over
    args, _ = ap.parse_known_args(argv)
    scene = Path(args.scene) if args.scene else None
    worker = RenderWorker(scene, robot=args.robot, cell=args.cell, off_reason=args.off_reason)
    if args.worker and scene is not None:
        backend, pid, stdin_fd, stdout_fd = args.worker.split(":")
        worker.adopt(backend, int(pid), int(stdin_fd), int(stdout_fd))
    worker.launch()
    return worker


def _stop(proc: _Process) -> None:
    proc.kill()
    proc.wait()
    _close_pipes(proc)


def _close_pipes(proc: _Process) -> None:
    for pipe in (proc.stdin, proc.stdout):
        if pipe is not None:
            with contextlib.suppress(OSError):
                pipe.close()


def _gl_library_present(backend: str) -> bool:
    import ctypes.util

    lib = {"egl": "EGL", "osmesa": "OSMesa"}.get(backend)
    return lib is None or ctypes.util.find_library(lib) is not None


def gl_backends() -> tuple[str, ...]:
    """GL platforms to try: ``MUJOCO_GL`` if the user set it (``off`` = none), else EGL, OSMesa."""
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if not chosen:
        return GL_BACKENDS
    if chosen in ("off", "disable", "disabled", "false", "0", "none"):
        return ()
    return (chosen,)


def _orphan_watch() -> threading.Event:
    """Until the returned event is set: exit if the process that started this worker ends (the
    emulator, else the HTTP process). The worker starts with the robot; a robot killed within
    its first second would otherwise leave it running the rest of its set-up alone (after the
    set-up, the end of its pipes stops it)."""
    parent, done = os.getppid(), threading.Event()

    def watch() -> None:
        while not done.wait(0.1):
            if os.getppid() != parent:
                os.kill(os.getpid(), signal.SIGKILL)  # at once: no clean-up is owed

    threading.Thread(target=watch, name="orphan-watch", daemon=True).start()
    return done


def _renderer_name() -> str:
    """The GL renderer's name (``llvmpipe (LLVM ...)``), read through the GL library MuJoCo's
    context already loaded: importing PyOpenGL's ``GL`` module for it took 0.25-0.3 s."""
    import ctypes

    try:
        from OpenGL import platform

        loaded: Any = platform.PLATFORM  # set once PyOpenGL picked its platform
        get = loaded.GL["glGetString"]  # a ctypes function of its own, PyOpenGL's untouched
        get.restype, get.argtypes = ctypes.c_char_p, [ctypes.c_uint]
        return (get(0x1F01) or b"").decode(errors="replace")  # GL_RENDERER
    except Exception:  # noqa: BLE001 - the renderer's name is only informative
        return ""


def render_worker_main() -> None:
    """Entry point of the render worker process: ``argv[1]`` is the scene path, ``argv[2]`` the
    arm's model name.

    Reads requests on stdin, answers on stdout (length-prefixed JSON header + payload).
    """
    out, inp = sys.stdout.buffer, sys.stdin.buffer
    setting_up = _orphan_watch()
    try:
        import io

        import numpy as np
        from PIL import Image

        from rtde_emu.physics.render import SceneRenderer, edges, gradient_magnitude

        renderer = SceneRenderer(
            sys.argv[1],
            robot=sys.argv[2] if len(sys.argv) > 2 else "ur3e",
            cell=sys.argv[3] if len(sys.argv) > 3 and sys.argv[3] else None,
        )
        renderer.warm_up()  # llvmpipe's shaders compiled now, not in a client's first frame
        Image.new("RGB", (16, 16)).save(io.BytesIO(), format="JPEG")  # the encoder, loaded
        gl = _renderer_name()
    except Exception as exc:  # noqa: BLE001 - reported to the parent, which tries another GL
        framing.write_blocking(out, {"ok": False, "error": f"{type(exc).__name__}: {exc}"})
        return
    # the lowest priority (it was started at it, spawn_worker; a worker started otherwise
    # lowers itself here): the control loop and the servers come first
    with contextlib.suppress(OSError):
        os.nice(19)
    setting_up.set()
    framing.write_blocking(out, {"ok": True, "renderer": gl, "cameras": list(renderer.cameras)})
    while True:
        try:
            req, payload = framing.read_blocking(inp, **WORKER_LIMITS)
        except (EOFError, ValueError, OSError):
            return
        try:
            qpos = np.frombuffer(payload, dtype=np.float64)
            rgb = renderer.render(
                qpos, camera=str(req["camera"]), width=int(req["width"]), height=int(req["height"])
            )
            kind = req.get("kind", "color")
            if kind == "edges":
                img = edges(rgb)
            elif kind == "magnitude":
                img = gradient_magnitude(rgb)
            else:
                img = rgb
            buf = io.BytesIO()
            Image.fromarray(img).save(buf, format="JPEG", quality=JPEG_QUALITY)
            framing.write_blocking(out, {"ok": True}, buf.getvalue())
        except Exception as exc:  # noqa: BLE001 - one bad request never ends the worker
            framing.write_blocking(out, {"ok": False, "error": str(exc)})
