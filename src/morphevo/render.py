"""Offscreen MuJoCo pictures of bodies: a still of a body at rest, a video of a simulation.

Rendering needs no display: it opens an EGL or OSMesa OpenGL context of its own, the one ``MUJOCO_GL``
names (``egl``, the default here, ``osmesa`` or ``glfw``). Videos (MP4 or GIF) are encoded by the FFmpeg
that the ``imageio-ffmpeg`` wheel carries (``IMAGEIO_FFMPEG_EXE`` names another), in a process of its own
that runs beside the rendering.
"""

from __future__ import annotations

import importlib
import os
import subprocess
from pathlib import Path
from types import TracebackType

import mujoco
import numpy as np

from morphevo.body.body import Body
from morphevo.body.mjcf import build_model
from morphevo.errors import MorphevoError
from morphevo.limits import MAX_PICTURE_SIZE
from morphevo.physics import CONTROL_RATE, PhysicsSettings
from morphevo.sim.controller import Brain
from morphevo.sim.simulate import Simulator, control_ticks
from morphevo.sim.trajectory import Trajectory

#: OpenGL back-ends that work without a window manager, and glfw for a desktop.
GL_BACKENDS = ("egl", "osmesa", "glfw")
#: Video containers ffmpeg writes, by suffix.
VIDEO_SUFFIXES = (".mp4", ".gif")
#: Multisampled anti-aliasing of stills; videos go without it (in software OpenGL it costs 40 % of a frame).
STILL_SAMPLES = 4
#: Sides of the square shadow map: the smallest power of two >= the picture's longer side, in this range.
#: MuJoCo's default, 4096, costs four times the rest of a 320 x 240 frame in software OpenGL.
SHADOW_SIZES = (512, 4096)


def gl_context(width: int, height: int):
    """An OpenGL context of the back-end ``MUJOCO_GL`` names (EGL by default), made current."""
    backend = os.environ.get("MUJOCO_GL", "egl").strip().lower() or "egl"
    if backend not in GL_BACKENDS:
        names = ", ".join(GL_BACKENDS)
        raise MorphevoError(f"MUJOCO_GL={backend!r} cannot render offscreen (use one of {names})")
    try:
        context = importlib.import_module(f"mujoco.{backend}").GLContext(width, height)
        context.make_current()
    except Exception as exc:  # any failure of the GL stack means: no offscreen rendering
        raise MorphevoError(
            f"no offscreen OpenGL with MUJOCO_GL={backend} ({type(exc).__name__}: {exc}); "
            "install libegl1 (egl) or libosmesa6 (osmesa) and set MUJOCO_GL accordingly"
        ) from None
    return context


def fitting_shadow_size(width: int, height: int) -> int:
    """The side of the shadow map for a picture of ``width`` x ``height`` pixels (see ``SHADOW_SIZES``)."""
    low, high = SHADOW_SIZES
    return min(high, max(low, 1 << (max(width, height) - 1).bit_length()))


class OffscreenRenderer:
    """Renders one model's state to RGB arrays (height, width, 3) of uint8; use it as a context manager.

    ``samples`` is the multisampling (0: none); ``shadow_size`` the side of the shadow map (default:
    ``fitting_shadow_size``; 4096 and 4 samples are MuJoCo's defaults). ``camera`` is a MuJoCo
    ``MjvCamera``: set its type, lookat, distance, azimuth, elevation freely.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        width: int,
        height: int,
        *,
        samples: int = STILL_SAMPLES,
        shadow_size: int | None = None,
    ) -> None:
        if not (0 < width <= MAX_PICTURE_SIZE[0] and 0 < height <= MAX_PICTURE_SIZE[1]):
            limit = f"{MAX_PICTURE_SIZE[0]} x {MAX_PICTURE_SIZE[1]}"
            raise MorphevoError(f"image size {width} x {height} is outside 1 x 1 .. {limit}")
        self._model = model
        self._gl = gl_context(width, height)
        quality = model.vis.quality
        kept = quality.shadowsize, quality.offsamples
        quality.offsamples = samples
        quality.shadowsize = fitting_shadow_size(width, height) if shadow_size is None else shadow_size
        try:  # the context reads both when it is made; the caller's model keeps its own
            self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        finally:
            quality.shadowsize, quality.offsamples = kept
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._scene = mujoco.MjvScene(model, maxgeom=max(1000, 2 * model.ngeom))
        self._option = mujoco.MjvOption()
        self._viewport = mujoco.MjrRect(0, 0, width, height)
        self._pixels = np.empty((height, width, 3), dtype=np.uint8)
        self.camera = mujoco.MjvCamera()

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """The picture of ``data``'s state seen by ``camera`` (a new array)."""
        mujoco.mjv_updateScene(
            self._model, data, self._option, None, self.camera, mujoco.mjtCatBit.mjCAT_ALL, self._scene
        )
        mujoco.mjr_render(self._viewport, self._scene, self._context)
        mujoco.mjr_readPixels(self._pixels, None, self._viewport, self._context)
        return np.flipud(self._pixels).copy()

    def close(self) -> None:
        """Free the OpenGL resources."""
        self._context.free()
        self._gl.free()

    def __enter__(self) -> OffscreenRenderer:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        self.close()


def _aim(camera: mujoco.MjvCamera, model: mujoco.MjModel, data: mujoco.MjData, elevation: float) -> None:
    """Point a free camera at the robot's geoms from 135 degrees azimuth, far enough to see them all."""
    robot = np.arange(1, model.ngeom)  # geom 0 is the floor
    low = (data.geom_xpos[robot] - model.geom_rbound[robot, None]).min(axis=0)
    high = (data.geom_xpos[robot] + model.geom_rbound[robot, None]).max(axis=0)
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = (low + high) / 2
    camera.distance = 0.9 * float(np.linalg.norm(high - low)) + 0.25
    camera.azimuth = 135.0
    camera.elevation = elevation


def aim_tracking(camera: mujoco.MjvCamera, model: mujoco.MjModel) -> None:
    """Make ``camera`` follow the core from 1.6 m, 135 degrees azimuth, 30 degrees above (videos)."""
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = model.body("core").id
    camera.distance, camera.azimuth, camera.elevation = 1.6, 135.0, -30.0


def render_body(
    body: Body,
    path: str | Path,
    width: int = 800,
    height: int = 600,
    elevation: float = -35.0,
    physics: str | PhysicsSettings = "paper",
) -> None:
    """Write a PNG of ``body`` at rest on the floor (``elevation`` -90 looks straight down)."""
    model = build_model(body, physics)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with OffscreenRenderer(model, width, height) as renderer:
        _aim(renderer.camera, model, data, elevation)
        image = renderer.render(data)
    import matplotlib.image  # here: a video needs no Matplotlib

    try:
        matplotlib.image.imsave(path, image)
    except (OSError, ValueError) as exc:
        raise MorphevoError(f"{path}: cannot write the picture ({exc})") from None


def ffmpeg_executable() -> str:
    """The FFmpeg of the ``imageio-ffmpeg`` wheel, or the one ``IMAGEIO_FFMPEG_EXE`` names."""
    import imageio_ffmpeg

    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError as exc:  # no binary for this platform in the wheel, none on the system
        raise MorphevoError(f"writing a video needs FFmpeg: {exc}") from None


def ffmpeg_encoder(path: Path, width: int, height: int, fps: float) -> subprocess.Popen:
    """An ffmpeg process that encodes raw RGB frames from its stdin into ``path`` (MP4 or GIF)."""
    executable = ffmpeg_executable()
    if path.suffix.lower() == ".gif":
        codec = ["-vf", "split[a][b];[a]palettegen[p];[b][p]paletteuse"]
    else:
        codec = ["-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "23"]
    command = [executable, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24"]
    command += ["-s", f"{width}x{height}", "-r", f"{fps:g}", "-i", "-", *codec, str(path)]
    return subprocess.Popen(command, stdin=subprocess.PIPE, stderr=subprocess.PIPE)


def record_video(
    body: Body,
    brain: Brain,
    path: str | Path,
    duration: float = 10.0,
    width: int = 640,
    height: int = 480,
    physics: str | PhysicsSettings = "paper",
    *,
    samples: int = 0,
    shadow_size: int | None = None,
) -> Trajectory:
    """Simulate ``brain`` on ``body`` and write a video of it, one frame per control tick (20 fps).

    The camera follows the core; ``samples`` and ``shadow_size`` as for ``OffscreenRenderer``. Returns the
    simulation's trajectory. The video is written whole or not at all: FFmpeg writes a hidden file beside
    ``path`` that replaces it once complete, and is removed when the encoding or the simulation fails.
    """
    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise MorphevoError(f"{path}: a video must end in {' or '.join(VIDEO_SUFFIXES)}")
    if path.suffix.lower() == ".mp4" and (width % 2 or height % 2):
        raise MorphevoError(
            f"{path}: an MP4 (H.264, 4:2:0) needs an even width and height, not {width} x {height}"
        )
    control_ticks(duration)  # a duration the run refuses, refused before FFmpeg makes a file
    simulator = Simulator(body, physics)
    partial = path.with_name(f".{path.stem}.partial{path.suffix}")
    try:
        with OffscreenRenderer(
            simulator.model, width, height, samples=samples, shadow_size=shadow_size
        ) as renderer:
            aim_tracking(renderer.camera, simulator.model)
            encoder = ffmpeg_encoder(partial, width, height, CONTROL_RATE)
            trajectory = None
            try:
                trajectory = simulator.run(brain, duration, lambda d: encoder.stdin.write(renderer.render(d)))
            except BrokenPipeError:  # ffmpeg stopped: its message follows
                pass
            finally:
                _, errors = encoder.communicate()
        if encoder.returncode != 0 or trajectory is None:
            message = errors.decode(errors="replace").strip().splitlines()
            raise MorphevoError(f"{path}: ffmpeg failed ({message[-1] if message else encoder.returncode})")
        os.replace(partial, path)
    except OSError as exc:
        raise MorphevoError(f"{path}: cannot write the video ({exc.strerror or exc})") from None
    finally:
        partial.unlink(missing_ok=True)
    return trajectory
