"""Offscreen rendering of a scene: the Robotiq wrist camera and an overview camera.

Theory of operation
-------------------
Rendering is slow next to a 2 ms tick (tens of milliseconds per 640x480 frame with Mesa's
software rasteriser), so it never touches the plant's ``MjData``. A :class:`SceneRenderer`
compiles its *own* copy of the scene and draws whatever state it is handed: a copy of the
plant's ``qpos``, taken between two ticks. The server layer runs it in a separate worker
process (``rtde_emu.server.http``), which also keeps its OpenGL context and its CPU time away
from the control loop.

OpenGL without a display: MuJoCo picks its GL platform from ``MUJOCO_GL`` when it is first
imported, so a process can try only one. The worker is started with each entry of
:data:`GL_BACKENDS` in turn (EGL first, then OSMesa); :class:`RenderUnavailable` says why one
could not draw.

Cameras: ``wrist_camera`` (physics/arm_model.py: on the Hand-E coupling, looking along tool
z, where the Robotiq wrist camera sits) and ``overview`` when the scene defines it; otherwise
the free camera of the scene's ``<visual><global>`` settings. Image types follow the Robotiq
vision server: ``color`` (RGB), ``edges`` (binary edge map) and ``magnitude`` (gradient
magnitude), the last two as greyscale.

Shadows and reflections are switched off: with them Mesa renders about four times slower (and
without shadows the render context needs no shadow map).
One GL context and one render context serve every image size (a viewport of the offscreen
buffer); each further context would cost ~100 MB and ~0.4 s. A 640x480 frame takes ~12 ms
with Mesa's llvmpipe on two cores; the first one ~60 ms (llvmpipe compiles its shaders then),
so :meth:`SceneRenderer.warm_up` draws one before any is asked for.

NumPy and MuJoCo are imported where drawing starts, not with this module: the HTTP process
reads its constants (:data:`GL_BACKENDS`, :data:`IMAGE_TYPES`) and draws nothing itself.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

__all__ = [
    "GL_BACKENDS",
    "IMAGE_TYPES",
    "RenderUnavailable",
    "SceneRenderer",
    "edges",
    "gradient_magnitude",
]

GL_BACKENDS: tuple[str, ...] = ("egl", "osmesa")
"""``MUJOCO_GL`` values tried, in order, for headless rendering."""

IMAGE_TYPES: tuple[str, ...] = ("color", "edges", "magnitude")
"""The ``type`` values of the wrist camera's ``/current.jpg``."""

WRIST_CAMERA = "wrist_camera"
OVERVIEW_CAMERA = "overview"
EDGE_THRESHOLD = 48.0
"""Gradient magnitude (0..255 scale) above which a pixel is an edge."""


class RenderUnavailable(RuntimeError):
    """No OpenGL context could be made, or the scene cannot be drawn."""


class SceneRenderer:
    """Draws one scene from a given ``qpos`` (see the module docstring).

    Args:
        scene_path: the MJCF scene the plant runs (same file, so the same ``qpos`` layout).
        robot: the arm in it (URSim's model name), as the plant has it.
        max_width, max_height: largest image asked for; the offscreen buffer is sized to it.

    Raises:
        RenderUnavailable: MuJoCo has no GL platform, or the context cannot be created.
    """

    def __init__(
        self,
        scene_path: str,
        *,
        robot: str = "ur3e",
        cell: str | None = None,
        max_width: int = 1280,
        max_height: int = 960,
    ) -> None:
        import mujoco

        from rtde_emu.physics.robots import robot_model
        from rtde_emu.physics.scene import cell_from_spec, cell_mjcf, scene_mjcf

        self._mj = mujoco
        self._alias: dict[str, str] = {}
        if cell is not None:  # one arm's camera in a cell: the cell's model, that arm's cameras
            scene, arms, me = cell_from_spec(cell)
            text, files = cell_mjcf(scene, arms)
            m = mujoco.MjModel.from_xml_string(text, files)
            self._alias = {WRIST_CAMERA: f"{me}/{WRIST_CAMERA}"}
        else:
            xml = scene_mjcf(scene_path, robot_model(robot))  # the plant's model: same qpos
            if xml is None:
                m = mujoco.MjModel.from_xml_path(str(scene_path))
            else:
                m = mujoco.MjModel.from_xml_string(xml)
        self._model = m
        vis = m.vis.global_
        vis.offwidth = max(int(vis.offwidth), max_width)
        vis.offheight = max(int(vis.offheight), max_height)
        m.vis.quality.offsamples = 0  # no multisampling: faster in software GL
        # no shadow map either (shadows are off, below): the render context would otherwise
        # allocate and clear a 4096x4096 depth texture, 65 MB and 60-80 ms of the worker's start
        m.vis.quality.shadowsize = 0
        self._data = mujoco.MjData(m)
        names = (m.camera(i).name for i in range(m.ncam))
        self.cameras = tuple(n for n in names if n)
        # One GL context and one MuJoCo render context draw every image size (a viewport of
        # the offscreen buffer): a context costs ~100 MB and ~0.4 s to make.
        try:
            self._gl = mujoco.GLContext(int(vis.offwidth), int(vis.offheight))
            self._gl.make_current()
            self._con = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_100)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        except Exception as exc:  # noqa: BLE001 - every GL failure means the same to the caller
            raise RenderUnavailable(f"no OpenGL context: {exc}") from exc
        self._scene = mujoco.MjvScene(m, maxgeom=2000)
        self._option = mujoco.MjvOption()
        self._perturb = mujoco.MjvPerturb()
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        self._scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0

    @property
    def nq(self) -> int:
        return int(self._model.nq)

    def render(
        self,
        qpos: NDArray[np.float64],
        *,
        camera: str = WRIST_CAMERA,
        width: int = 640,
        height: int = 480,
    ) -> NDArray[np.uint8]:
        """RGB image (height x width x 3) of the scene in state ``qpos``.

        Raises:
            ValueError: wrong ``qpos`` size, unknown camera, or an image size out of range.
        """
        import numpy as np

        mj, m, d = self._mj, self._model, self._data
        q = np.asarray(qpos, dtype=np.float64).reshape(-1)
        if q.shape != (m.nq,):
            raise ValueError(f"qpos has {q.shape[0]} values, the scene needs {m.nq}")
        if not (16 <= width <= m.vis.global_.offwidth and 16 <= height <= m.vis.global_.offheight):
            raise ValueError(f"image size {width}x{height} out of range")
        cam = mj.MjvCamera()
        camera = self._alias.get(camera, camera)
        if camera in self.cameras:
            cam.type = mj.mjtCamera.mjCAMERA_FIXED
            cam.fixedcamid = m.camera(camera).id
        elif camera == OVERVIEW_CAMERA:
            mj.mjv_defaultFreeCamera(m, cam)  # the scene's free camera
        else:
            raise ValueError(f"unknown camera {camera!r}")
        d.qpos[:] = q
        mj.mj_kinematics(m, d)
        mj.mj_camlight(m, d)
        self._gl.make_current()
        scene = self._scene
        mj.mjv_updateScene(m, d, self._option, self._perturb, cam, mj.mjtCatBit.mjCAT_ALL, scene)
        viewport = mj.MjrRect(0, 0, width, height)
        mj.mjr_render(viewport, scene, self._con)
        rgb = np.empty((height, width, 3), dtype=np.uint8)
        mj.mjr_readPixels(rgb, None, viewport, self._con)
        return np.ascontiguousarray(rgb[::-1])  # OpenGL rows run bottom-up

    def warm_up(self) -> None:
        """Draw one 640x480 frame of the model's rest state and forget it: llvmpipe compiles its
        shaders at the first draw (~50 ms), which a client's first frame then does not wait for.
        The wrist camera where the scene has one, else the free camera."""
        wrist = self._alias.get(WRIST_CAMERA, WRIST_CAMERA) in self.cameras
        self.render(self._model.qpos0, camera=WRIST_CAMERA if wrist else OVERVIEW_CAMERA)

    def close(self) -> None:
        self._con.free()
        self._gl.free()


def gradient_magnitude(rgb: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """Sobel gradient magnitude of the image's luminance, 0..255 (greyscale)."""
    import numpy as np

    grey = rgb.astype(np.float32) @ np.array([0.299, 0.587, 0.114], dtype=np.float32)
    p = np.pad(grey, 1, mode="edge")
    gx = (p[:-2, 2:] + 2 * p[1:-1, 2:] + p[2:, 2:]) - (p[:-2, :-2] + 2 * p[1:-1, :-2] + p[2:, :-2])
    gy = (p[2:, :-2] + 2 * p[2:, 1:-1] + p[2:, 2:]) - (p[:-2, :-2] + 2 * p[:-2, 1:-1] + p[:-2, 2:])
    mag = np.hypot(gx, gy) / 4.0
    out: NDArray[np.uint8] = np.clip(mag, 0, 255).astype(np.uint8)
    return out


def edges(rgb: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """Binary edge map (0 or 255) of the image: gradient magnitude above the threshold."""
    import numpy as np

    return np.where(gradient_magnitude(rgb) > EDGE_THRESHOLD, 255, 0).astype(np.uint8)
