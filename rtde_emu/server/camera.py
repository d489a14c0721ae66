"""The wrist camera's render worker: a child process that draws frames of the scene.

Theory of operation
-------------------
Rendering a 640x480 frame takes tens of milliseconds with Mesa's software rasteriser, far more
than a 2 ms tick, so it happens in a separate **process** that owns its own copy of the scene
and its OpenGL context (:mod:`rtde_emu.physics.render`). The HTTP adapter hands it a
:class:`~rtde_emu.controller.world.WorldSnapshot` (a copy of ``qpos`` taken between two ticks)
and gets JPEG bytes back over a pipe (length-prefixed JSON header + payload). The worker runs
at a lower CPU priority than the emulator.

*No GL.* ``probe()`` only checks that a GL platform library is installed; ``start()`` tries
each backend of ``GL_BACKENDS`` (EGL, then OSMesa) until one renders. If none can, ``error``
says why and frames raise :class:`RuntimeError`.
"""

from __future__ import annotations

import asyncio
import contextlib
import ctypes.util
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np

from rtde_emu.controller.world import WorldSnapshot
from rtde_emu.physics.render import GL_BACKENDS
from rtde_emu.server import framing

WORKER_START_TIMEOUT_S = 30.0
MAX_FRAME_BYTES = 16 * 1024 * 1024  # a JPEG reply, read whole by the event loop
MAX_MESSAGE_HEADER_BYTES = 16 * 1024
WORKER_LIMITS = {"max_header": MAX_MESSAGE_HEADER_BYTES, "max_payload": MAX_FRAME_BYTES}
JPEG_QUALITY = 85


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
        self._proc: subprocess.Popen[bytes] | None = None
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
        :meth:`start`, at the first frame.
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

    def start(self) -> None:
        """Start the worker (once; later calls return at once). Blocks until it is known."""
        with self._start_lock:
            if not self.ready.is_set():
                self._start()

    def _start(self) -> None:
        try:
            if self.scene is None:
                return
            reasons = []
            for backend in gl_backends():
                ok, reason = self._spawn(backend)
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

    def _spawn(self, backend: str) -> tuple[bool, str]:
        env = dict(os.environ)
        env["MUJOCO_GL"] = backend
        env["PYOPENGL_PLATFORM"] = backend
        root = str(Path(__file__).resolve().parents[2])  # this rtde_emu, installed or not
        env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH", "")) if p)
        code = "from rtde_emu.server.camera import render_worker_main; render_worker_main()"
        try:
            proc = subprocess.Popen(
                [sys.executable, "-c", code, str(self.scene), self.robot, self.cell or ""],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                env=env,
            )
        except OSError as exc:
            return False, str(exc)
        timer = threading.Timer(WORKER_START_TIMEOUT_S, proc.kill)
        timer.start()
        try:
            hello, _ = framing.read_blocking(proc.stdout, **WORKER_LIMITS)  # type: ignore[arg-type]
        except (OSError, ValueError, EOFError) as exc:
            hello = {"ok": False, "error": f"worker exited ({exc or 'no reply'})"}
        finally:
            timer.cancel()
        if not hello.get("ok"):
            proc.kill()
            proc.wait()
            _close_pipes(proc)
            return False, str(hello.get("error"))
        self._proc = proc
        self.backend = backend
        self.renderer_name = str(hello.get("renderer", ""))
        return True, ""

    def _ready(self, qpos: bytes | None) -> subprocess.Popen[bytes]:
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
        proc, self._proc = self._proc, None
        if proc is not None:
            try:
                proc.stdin.close()  # type: ignore[union-attr]
                proc.wait(timeout=1.0)
            except (OSError, subprocess.TimeoutExpired):
                proc.kill()
                proc.wait()
            _close_pipes(proc)


def _close_pipes(proc: subprocess.Popen[bytes]) -> None:
    for pipe in (proc.stdin, proc.stdout):
        if pipe is not None:
            with contextlib.suppress(OSError):
                pipe.close()


def _gl_library_present(backend: str) -> bool:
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


def render_worker_main() -> None:
    """Entry point of the render worker process: ``argv[1]`` is the scene path, ``argv[2]`` the
    arm's model name.

    Reads requests on stdin, answers on stdout (length-prefixed JSON header + payload).
    """
    out, inp = sys.stdout.buffer, sys.stdin.buffer
    try:
        import io

        from PIL import Image

        from rtde_emu.physics.render import SceneRenderer, edges, gradient_magnitude

        renderer = SceneRenderer(
            sys.argv[1],
            robot=sys.argv[2] if len(sys.argv) > 2 else "ur3e",
            cell=sys.argv[3] if len(sys.argv) > 3 and sys.argv[3] else None,
        )
        gl = ""
        try:
            from OpenGL import GL

            gl = GL.glGetString(GL.GL_RENDERER).decode()
        except Exception:  # noqa: BLE001 - the renderer's name is only informative
            pass
    except Exception as exc:  # noqa: BLE001 - reported to the parent, which tries another GL
        framing.write_blocking(out, {"ok": False, "error": f"{type(exc).__name__}: {exc}"})
        return
    # the lowest priority once drawing: the control loop and the servers come first (the
    # set-up above, a burst of a second or two, runs at the parent's priority so that the
    # first frame is not starved on a busy machine)
    with contextlib.suppress(OSError):
        os.nice(19)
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
