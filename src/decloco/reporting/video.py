"""A video of a gait, rendered headless (docs/video.md): MP4 through imageio-ffmpeg, or GIF.

The episode runs through the same engine as training (``record_states=True``: the full physics
state at every control step, 1/0.017 ≈ 58.8 Hz), so the video shows exactly the episode that
was scored: the unperturbed one, or with ``median_of=K`` the micro-perturbed episode of median
forward displacement among the K that ``decloco evaluate --repeats K`` measures. Frames at ``fps`` are interpolated between recorded states (positions and joint
angles linearly, the free joint's quaternion by normalised lerp) and drawn from the model's
``track`` camera, which follows the robot's centre of mass over the grid floor.

Headless OpenGL: MuJoCo picks its GL backend from ``MUJOCO_GL`` when it is first imported, and
another part of decloco may have imported it before this module. So the GL context is opened
here, explicitly, with the backend ``MUJOCO_GL`` names or, if unset, EGL where libEGL exists
and OSMesa otherwise, and the scene is drawn with MuJoCo's own mjv/mjr calls (what
``mujoco.Renderer`` does inside).
"""

from __future__ import annotations

import ctypes.util
import importlib
import logging
import os
from collections.abc import Iterator
from pathlib import Path


def _headless_backend() -> str:
    for backend, library in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(library):
            return backend
    return "egl"


os.environ.setdefault("MUJOCO_GL", _headless_backend())  # before mujoco's first import, if this is it

import imageio.v3 as iio  # noqa: E402
import imageio_ffmpeg  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from decloco.atomic import atomic_output  # noqa: E402
from decloco.bodies import Body, build_model  # noqa: E402
from decloco.bodies.mjcf import RobotModel  # noqa: E402
from decloco.controllers import Controller  # noqa: E402
from decloco.errors import UserError  # noqa: E402
from decloco.simulation import SimulationConfig, make_engine  # noqa: E402
from decloco.simulation.engine import BodyEpisodes  # noqa: E402
from decloco.simulation.perturbation import DEFAULT_SIGMA, episode_perturbations  # noqa: E402

FORMATS = (".mp4", ".gif")
CAMERA = "track"
_GL_MODULES = {"egl": "mujoco.egl", "osmesa": "mujoco.osmesa", "glfw": "mujoco.glfw", "glx": "mujoco.glfw"}


def frame_count(seconds: float, fps: float) -> int:
    """Frames in a video of ``seconds`` at ``fps``: one per 1/fps from t = 0, at least one."""
    return max(1, round(seconds * fps))


def frame_qpos(states: np.ndarray, nq: int, times: np.ndarray) -> np.ndarray:
    """(frames x nq) positions at ``times`` from recorded states (steps x nstate, [time, qpos, ...]).

    Linear between the two recorded states around each time; the free joint's quaternion
    (qpos[3:7]) is renormalised (and taken on the near hemisphere) so it stays a rotation.
    """
    recorded = states[:, 0]
    qpos = states[:, 1 : 1 + nq]
    index = np.clip(np.searchsorted(recorded, times, side="right") - 1, 0, len(recorded) - 2)
    span = recorded[index + 1] - recorded[index]
    weight = np.clip((times - recorded[index]) / np.where(span > 0, span, 1.0), 0.0, 1.0)[:, None]
    before, after = qpos[index], qpos[index + 1].copy()
    flip = np.sum(before[:, 3:7] * after[:, 3:7], axis=1) < 0
    after[flip, 3:7] *= -1
    out = (1 - weight) * before + weight * after
    out[:, 3:7] /= np.linalg.norm(out[:, 3:7], axis=1, keepdims=True)
    return out


def record_episode(controller: Controller, params: np.ndarray, robot: RobotModel, simulation: SimulationConfig,
                   *, threads: int = 1, median_of: int | None = None, perturb: float = DEFAULT_SIGMA,
                   seed: int = 0):
    """The episode of ``params`` on ``robot`` with its states recorded, as a BodyEpisodes of 1:
    the unperturbed episode, or with ``median_of`` = K the one of median dx (the lower middle
    for an even K) among evaluate's K micro-perturbed episodes (σ ``perturb``, key (seed,))."""
    options, episodes = {}, 1
    if median_of is not None:
        episodes = median_of
        options["target_noise"] = [episode_perturbations(robot.body.name, robot.num_hinges, simulation.num_controls,
                                                         perturb, (seed,), median_of, 1)]
    with make_engine([robot], simulation, threads) as engine:
        tiled = np.repeat(np.asarray(params, dtype=np.float64)[None], episodes, axis=0)
        recorded = engine.run(controller, tiled, record_states=True, **options)[0]
    pick = int(np.argsort(recorded.displacement_x, kind="stable")[(episodes - 1) // 2])
    one = slice(pick, pick + 1)
    return BodyEpisodes(recorded.body_name, recorded.targets[one], recorded.core_start[one], recorded.core_end[one],
                        recorded.diverged[one], recorded.states[one], recorded.heading_start[one],
                        recorded.heading_end[one])


class FrameRenderer:
    """Draws one robot model from its ``track`` camera into (height x width x 3) uint8 frames."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int):
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA) < 0:
            raise UserError(f"the model has no camera {CAMERA!r} to film from")
        # The offscreen buffer must hold the frame; it is visual only, physics is untouched.
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        self.model, self.width, self.height = model, width, height
        self.data = mujoco.MjData(model)
        self._gl = _open_gl_context(width, height)
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._context)
        self._scene = mujoco.MjvScene(model, maxgeom=10000)
        self._option = mujoco.MjvOption()
        self._perturb = mujoco.MjvPerturb()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA)
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._pixels = np.empty((height, width, 3), dtype=np.uint8)

    def __enter__(self) -> "FrameRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def render(self, qpos: np.ndarray, time: float = 0.0) -> np.ndarray:
        """A new (height x width x 3) frame of the robot at ``qpos``."""
        self.data.qpos[:] = qpos
        self.data.time = time
        mujoco.mj_forward(self.model, self.data)  # positions, and the camera that tracks the com
        self._gl.make_current()
        mujoco.mjv_updateScene(self.model, self.data, self._option, self._perturb, self._camera,
                               mujoco.mjtCatBit.mjCAT_ALL.value, self._scene)
        mujoco.mjr_render(self._rect, self._scene, self._context)
        mujoco.mjr_readPixels(self._pixels, None, self._rect, self._context)
        return np.flipud(self._pixels).copy()  # OpenGL's rows run bottom-up

    def close(self) -> None:
        if self._gl is not None:
            self._gl.make_current()
            self._context.free()
            self._gl.free()
            self._gl = None


def render_video(controller: Controller, params: np.ndarray, body: Body, output: str | Path, *,
                 simulation: SimulationConfig = SimulationConfig(), size: tuple[int, int] = (640, 480),
                 fps: float = 30.0, threads: int = 1, median_of: int | None = None,
                 perturb: float = DEFAULT_SIGMA) -> dict:
    """Simulate ``params`` on ``body`` for ``simulation.seconds`` and write the video to ``output``
    (the unperturbed episode, or the median one of ``median_of`` perturbed episodes).

    Returns what was written: frames, fps, size, seconds, whether the episode diverged, and
    the forward displacement.
    """
    output = Path(output)
    suffix = output.suffix.lower()
    if suffix not in FORMATS:
        raise UserError(f"{output}: the video must be a {' or '.join(FORMATS)} file")
    width, height = size
    if width < 16 or height < 16:
        raise UserError(f"frame size {width}x{height}: at least 16x16 pixels")
    if suffix == ".mp4" and (width % 2 or height % 2):
        raise UserError(f"frame size {width}x{height}: MP4 (H.264) needs an even width and height")
    if not (fps > 0 and np.isfinite(fps)):
        raise UserError(f"frames per second must be a positive number, got {fps}")
    robot = build_model(body, **simulation.model_options())
    episode = record_episode(controller, params, robot, simulation, threads=threads, median_of=median_of,
                             perturb=perturb)
    count = frame_count(simulation.seconds, fps)
    times = np.arange(count) / fps
    qpos = frame_qpos(episode.states[0], robot.model.nq, times)
    with FrameRenderer(robot.model, width, height) as renderer:
        frames = (renderer.render(q, t) for q, t in zip(qpos, times))
        _write_atomically(output, frames, fps, (width, height))
    return {
        "frames": count, "fps": fps, "size": (width, height), "seconds": simulation.seconds,
        "diverged": bool(episode.diverged[0]), "displacement_x": float(episode.displacement_x[0]),
    }


def _write_atomically(output: Path, frames: Iterator[np.ndarray], fps: float, size: tuple[int, int]) -> None:
    """Encode into a temporary file beside ``output``, then rename: never half a video."""
    with atomic_output(output) as temporary:
        if output.suffix.lower() == ".gif":
            # Encoded in memory, then written in one go: a full disk is then one OSError here, not a
            # flush failing again when Pillow's file object is collected at exit.
            data = iio.imwrite("<bytes>", np.stack(list(frames)), extension=".gif", duration=1000.0 / fps, loop=0)
            with open(temporary, "wb") as stream:
                stream.write(data)
                stream.flush()
                os.fsync(stream.fileno())
        else:
            writer = imageio_ffmpeg.write_frames(
                str(temporary), size, fps=fps, codec="libx264", pix_fmt_in="rgb24", pix_fmt_out="yuv420p",
                quality=8, macro_block_size=1, ffmpeg_log_level="error",
            )
            writer.send(None)
            try:
                for frame in frames:
                    writer.send(np.ascontiguousarray(frame))
            except BaseException:  # stopped (e.g. SIGTERM): its warnings about the abandoned video are noise
                logging.getLogger("imageio_ffmpeg").setLevel(logging.ERROR)
                writer.close()
                raise
            writer.close()


def _open_gl_context(width: int, height: int):
    backend = os.environ.get("MUJOCO_GL", "").strip().lower() or _headless_backend()
    if backend not in _GL_MODULES:
        raise UserError(f"MUJOCO_GL={backend!r}: use egl or osmesa to render without a display")
    try:
        context = importlib.import_module(_GL_MODULES[backend]).GLContext(width, height)
        context.make_current()
    except Exception as error:  # the GL libraries raise anything from ImportError to their own errors
        raise UserError(
            f"cannot open an OpenGL context with MUJOCO_GL={backend} ({type(error).__name__}: {error}); "
            "rendering without a display needs EGL (libegl1) or OSMesa (libosmesa6, then MUJOCO_GL=osmesa)"
        ) from None
    return context
