"""Video of a finished run: the trajectory replayed in its compiled scene, rendered offscreen with
MuJoCo's renderer and encoded with imageio-ffmpeg (H.264, yuv420p).

Frames are taken every 1/fps s of simulated time (the sample at or before each frame time), so a
video shows the simulated clock, never the wall clock. The robots are placed from the recorded
chassis poses (`pos3`, `quat`) and, where recorded, wheel angles, so the picture is the run itself
on either plant. The leader reference and the followers' desired slots are drawn as scene
decorations (user geoms added to the renderer's scene, never to the model).

Cameras: `top` looks straight down and follows the robots' centroid at a height that holds the
whole formation of the run; `chase` is the leader's chassis camera (`<leader>/chase`, behind and
above it); `overview` is fixed and frames the whole run. MuJoCo picks its OpenGL backend when it is
first imported: `select_backend` sets MUJOCO_GL (EGL, else OSMesa) before that happens.

Each frame shows the simulated time (top left) and each robot's name beside it (white on a dark
box, projected from the robot's position through the frame's camera).

Colour: a robot must read as its palette colour (`record/colours.py`), as in the figures and the
recording. The scene's own lighting (a sun plus MuJoCo's headlight and the materials' specular
highlight) lifts a face seen from above past 1 in every channel: the leader's #E69F00 became a
pale yellow. Videos are rendered with `true_colour_lighting`: no headlight, no specular, the sun's
diffuse and the ambient light summing to one, so a face turned to the sun shows its rgba as it is
and faces turned away are darker by their angle (shading kept). How it is measured:
`robot_colours` renders a top-camera frame and its segmentation, takes the robot's shell pixels
(geoms with its `shell` material) and their median RGB; a test holds it within
`COLOUR_TOLERANCE` (CIE76 ΔE in CIELAB) of the palette colour, in the rendered and in the encoded
frame.
"""

from __future__ import annotations

import itertools
import math
import os
import subprocess
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from formation_mj.record.colours import robot_rgb

CAMERAS = ("top", "chase", "overview")
BACKENDS = ("egl", "osmesa")
INSTALL_HINT = ("no OpenGL backend for offscreen rendering: install EGL (the GPU driver's libEGL, or Mesa's: "
                "apt-get install -y libegl1 libgl1) or OSMesa (apt-get install -y libosmesa6), or set MUJOCO_GL")
MARGIN = 1.3  # the view holds the formation's extent times this
# A colour difference of about 10 ΔE76 is "the same colour at a glance"; encoding (yuv420p)
# adds a few units at most on a face of many pixels.
COLOUR_TOLERANCE = 10.0
SUN_DIFFUSE, AMBIENT = 0.6, 0.4  # of the video's lighting: they sum to one on a face turned to the sun
LABEL_PX = 12  # text size of the time and the robot labels [px]
_PROBE = "import mujoco; c = mujoco.GLContext(16, 16); c.make_current(); c.free()"


class VideoUnavailable(RuntimeError):
    """No OpenGL context can be created here; the message says what to install."""


@dataclass(frozen=True)
class VideoSpec:
    """What to render: `width` x `height` pixels at `fps` frames per simulated second."""

    camera: str = "top"
    width: int = 640
    height: int = 480
    fps: int = 30


def probe_backend(name: str) -> str | None:
    """None when MuJoCo can create an offscreen context with backend `name`, else why not."""
    env = {**os.environ, "MUJOCO_GL": name}
    if name == "osmesa":
        env["PYOPENGL_PLATFORM"] = "osmesa"
    try:
        done = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError) as exc:
        return str(exc)
    if done.returncode == 0:
        return None
    lines = [ln for ln in done.stderr.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit status {done.returncode}"


def select_backend() -> str:
    """Set MUJOCO_GL for this process (EGL, else OSMesa) and return it; a value already set is kept.

    Must run before MuJoCo is first imported (it reads MUJOCO_GL then).

    Raises:
        VideoUnavailable: neither backend works here (the reasons and what to install).
    """
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen and chosen not in ("disable", "disabled", "off", "false", "0"):
        return chosen
    reasons = []
    for name in BACKENDS:
        why = probe_backend(name)
        if why is None:
            os.environ["MUJOCO_GL"] = name
            if name == "osmesa":
                os.environ["PYOPENGL_PLATFORM"] = "osmesa"
            return name
        reasons.append(f"{name}: {why}")
    raise VideoUnavailable(f"{INSTALL_HINT} ({'; '.join(reasons)})")


def frame_indices(t: np.ndarray, fps: int) -> np.ndarray:
    """Sample index shown in each frame: frames at 0, 1/fps, ... up to the last sample's time."""
    if len(t) == 0:
        return np.zeros(0, dtype=int)
    n_frames = math.floor(float(t[-1]) * fps + 1e-9) + 1
    times = np.arange(n_frames) / fps
    return np.clip(np.searchsorted(t, times + 1e-9, side="right") - 1, 0, len(t) - 1)


def _free_joints(model: Any, names: list[str]) -> tuple[list[int], np.ndarray]:
    """qpos address of each robot's free joint and the chassis offset in its root frame."""
    adr, offsets = [], []
    for name in names:
        chassis = model.body(f"{name}/chassis").id
        root = model.body_rootid[chassis]
        adr.append(int(model.jnt_qposadr[model.body_jntadr[root]]))
        offsets.append(np.asarray(model.body_pos[chassis], float))
    return adr, np.array(offsets)


def _wheel_joints(model: Any, name: str) -> list[int]:
    """qpos addresses of a robot's driven-wheel joints, in actuator (wheel) order."""
    from formation_mj.robots.read_params import wheel_actuators

    return [int(model.jnt_qposadr[model.actuator_trnid[a, 0]]) for a in wheel_actuators(model, f"{name}/")]


def _quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    return r @ v


class Replay:
    """Puts a model's robots where the trajectory had them at sample k."""

    def __init__(self, model: Any, traj: Mapping[str, np.ndarray]):
        import mujoco

        self.model, self.data = model, mujoco.MjData(model)
        self.names = [str(n) for n in traj["robot_names"]]
        self.pos3, self.quat = np.asarray(traj["pos3"], float), np.asarray(traj["quat"], float)
        self.wheels = np.asarray(traj["wheel_angle"], float) if "wheel_angle" in traj else None
        self.free, self.offsets = _free_joints(model, self.names)
        self.wheel_adr = [_wheel_joints(model, n) for n in self.names]

    def set(self, k: int) -> None:
        import mujoco

        q = self.data.qpos
        for i, adr in enumerate(self.free):
            quat = self.quat[k, i]
            if not np.isfinite(quat).all() or not np.isfinite(self.pos3[k, i]).all():
                continue
            base = self.pos3[k, i] - _quat_rotate(quat, self.offsets[i])
            base[2] = max(base[2], 0.0)  # the nominal plant records z = 0 at the chassis origin
            q[adr:adr + 3], q[adr + 3:adr + 7] = base, quat
            if self.wheels is not None:
                for j, wadr in enumerate(self.wheel_adr[i]):
                    if np.isfinite(self.wheels[k, i, j]):
                        q[wadr] = self.wheels[k, i, j]
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)


def _extent(pos: np.ndarray) -> float:
    """Largest distance of a robot from the robots' centroid over the run [m]."""
    xy = pos[..., :2]
    centre = np.nanmean(xy, axis=1, keepdims=True)
    return float(np.nanmax(np.hypot(*(xy - centre).transpose(2, 0, 1)))) if np.isfinite(xy).any() else 0.5


def _distance_for(half_extent: float, aspect: float, fovy_deg: float) -> float:
    """Camera distance at which a square of `half_extent` fits the view."""
    half_fov = math.radians(fovy_deg / 2)
    return MARGIN * half_extent / (math.tan(half_fov) * min(1.0, aspect))


def _add_geom(scene: Any, kind: int, size: np.ndarray, pos: np.ndarray, rgba: tuple[float, ...]) -> Any:
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return None
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, kind, size, pos, np.eye(3).reshape(-1), np.asarray(rgba, np.float32))
    g.category = mujoco.mjtCatBit.mjCAT_DECOR
    g.segid = scene.ngeom  # as MuJoCo numbers its own geoms, so a segmentation render can name it
    g.objtype, g.objid = int(mujoco.mjtObj.mjOBJ_UNKNOWN), -1
    scene.ngeom += 1
    return g


def decorate(scene: Any, traj: Mapping[str, np.ndarray], k: int, reference: np.ndarray) -> None:
    """Leader reference (a grey polyline and its point now) and each follower's desired slot (a
    translucent disc in the follower's colour) as user geoms of the renderer's scene."""
    import mujoco

    z = 0.003
    for a, b in itertools.pairwise(reference):
        g = _add_geom(scene, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), (0.35, 0.35, 0.35, 1))
        if g is None:
            break
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, 2.0, np.array([a[0], a[1], z]), np.array([b[0], b[1], z]))
    ref = np.asarray(traj["reference"], float)[k] if "reference" in traj else np.full(3, np.nan)
    if np.isfinite(ref[:2]).all():
        _add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, np.array([0.012, 0, 0]), np.array([ref[0], ref[1], z]),
                  (0.35, 0.35, 0.35, 0.9))
    if "slot" in traj:
        slot = np.asarray(traj["slot"], float)[k]
        for i, p in enumerate(slot):
            if np.isfinite(p).all():
                _add_geom(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, np.array([0.03, 0.002, 0]), np.array([p[0], p[1], z]),
                          (*robot_rgb(i), 0.45))


def true_colour_lighting(model: Any) -> Any:
    """A copy of `model` lit so that a face turned to the light shows its rgba (module docstring):
    headlight off, no specular highlights, lights' diffuse `SUN_DIFFUSE` and ambient `AMBIENT`.
    Visual only: the physics reads none of these."""
    import copy

    lit = copy.copy(model)
    lit.vis.headlight.ambient[:] = 0.0
    lit.vis.headlight.diffuse[:] = 0.0
    lit.vis.headlight.specular[:] = 0.0
    if lit.nlight:
        lit.light_diffuse[:] = SUN_DIFFUSE / lit.nlight
        lit.light_ambient[:] = AMBIENT / lit.nlight
        lit.light_specular[:] = 0.0
    else:
        lit.vis.headlight.ambient[:] = AMBIENT
        lit.vis.headlight.diffuse[:] = SUN_DIFFUSE
    lit.mat_specular[:] = 0.0
    lit.mat_reflectance[:] = 0.0
    return lit


def project(scene: Any, points: np.ndarray, width: int, height: int) -> np.ndarray:
    """(k, 2) pixel positions (x right, y down) of world points (k, 3) in the frame the renderer's
    scene camera draws (NaN behind the camera)."""
    import mujoco

    # the scene holds two eye cameras (stereo); a mono frame is drawn from their average
    cam = mujoco.mjv_averageCamera(scene.camera[0], scene.camera[1])
    pos, fwd, up = (np.array(getattr(cam, a), float) for a in ("pos", "forward", "up"))
    right = np.cross(fwd, up)
    d = np.asarray(points, float) - pos
    z = d @ fwd
    half_h = 0.5 * (cam.frustum_top - cam.frustum_bottom)
    centre_y = 0.5 * (cam.frustum_top + cam.frustum_bottom)
    half_w = cam.frustum_width if cam.frustum_width > 0 else half_h * width / height
    with np.errstate(all="ignore"):
        xn, yn = (d @ right) * cam.frustum_near / z, (d @ up) * cam.frustum_near / z
    u = (xn - (cam.frustum_center - half_w)) / (2 * half_w) * width
    v = (centre_y + half_h - yn) / (2 * half_h) * height
    out = np.column_stack([u, v])
    out[z <= 0] = np.nan
    return out


def _font(size: int) -> Any:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow before 10.1 has only its small bitmap font
        return ImageFont.load_default()


def annotate_frame(frame: np.ndarray, time_s: float, labels: list[tuple[str, np.ndarray]]) -> np.ndarray:
    """The frame with `t = <time> s` at its top left and each (name, pixel) label beside its robot,
    white on a dark box (no palette colour, so a label never reads as a robot)."""
    from PIL import Image, ImageDraw

    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    font = _font(LABEL_PX)
    items = [(f"t = {time_s:.2f} s", np.array([4.0, 4.0]))]
    items += [(name, xy + np.array([8.0, -LABEL_PX - 6.0])) for name, xy in labels if np.isfinite(xy).all()]
    for text, (x, y) in items:
        box = draw.textbbox((x, y), text, font=font)
        draw.rectangle((box[0] - 2, box[1] - 1, box[2] + 2, box[3] + 1), fill=(30, 30, 30))
        draw.text((x, y), text, fill=(255, 255, 255), font=font)
    return np.asarray(image)


def _shell_geoms(model: Any, names: list[str]) -> list[np.ndarray]:
    """Per robot, its geoms drawn with its `shell` material (the chassis in its colour)."""
    import mujoco

    out = []
    for name in names:
        mat = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_MATERIAL, f"{name}/shell")
        out.append(np.flatnonzero(model.geom_matid == mat) if mat >= 0 else np.zeros(0, int))
    return out


def robot_views(model: Any, traj: Mapping[str, np.ndarray], k: int = 0, spec: VideoSpec | None = None,
                lighting: Callable[[Any], Any] | None = None) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
    """The video's frame of sample `k` without its overlay (top camera unless `spec` says
    otherwise, lit by `lighting`, default `true_colour_lighting`), each robot's shell-pixel mask
    (MuJoCo's segmentation render: geoms with its `shell` material) and each robot's projected
    pixel (where its label goes)."""
    import mujoco

    spec = spec or VideoSpec("top", 320, 240, 10)
    lit = (lighting or true_colour_lighting)(model)
    lit.vis.global_.offwidth = max(int(lit.vis.global_.offwidth), spec.width)
    lit.vis.global_.offheight = max(int(lit.vis.global_.offheight), spec.height)
    renderer = mujoco.Renderer(lit, spec.height, spec.width)
    try:
        replay = Replay(lit, traj)
        camera = view_camera(lit, spec, traj)
        frame, scene = _render(renderer, replay, camera, traj, k, spec, np.zeros((0, 2)), annotate=False)
        pixels = project(scene, np.asarray(traj["pos3"], float)[k], spec.width, spec.height)
        renderer.enable_segmentation_rendering()
        seg = renderer.render()
        renderer.disable_segmentation_rendering()
    finally:
        renderer.close()
    geom = seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)
    names = [str(n) for n in traj["robot_names"]]
    return frame, [geom & np.isin(seg[..., 0], shells) for shells in _shell_geoms(lit, names)], pixels


def robot_colours(model: Any, traj: Mapping[str, np.ndarray], k: int = 0, spec: VideoSpec | None = None,
                  lighting: Callable[[Any], Any] | None = None) -> list[np.ndarray | None]:
    """Median RGB (0-255) of each robot's shell pixels in the video's frame of sample `k`
    (`robot_views`); None for a robot with fewer than 10 shell pixels in view."""
    frame, masks, _ = robot_views(model, traj, k, spec, lighting)
    return [np.median(frame[m], axis=0) if m.sum() >= 10 else None for m in masks]


def _render(renderer: Any, replay: Replay, camera: Any, traj: Mapping[str, np.ndarray], k: int, spec: VideoSpec,
            reference: np.ndarray, *, annotate: bool = True) -> tuple[np.ndarray, Any]:
    """The frame of sample k (and the scene it drew): robots placed, decorations, the overlay."""
    pos = np.asarray(traj["pos3"], float)
    replay.set(int(k))
    if spec.camera == "top":
        camera.lookat[:] = [*np.nanmean(pos[k, :, :2], axis=0), 0.0]
    renderer.update_scene(replay.data, camera=camera)
    decorate(renderer.scene, traj, int(k), reference)
    frame = np.ascontiguousarray(renderer.render())
    if annotate:
        pixels = project(renderer.scene, pos[k], spec.width, spec.height)
        frame = annotate_frame(frame, float(traj["t"][k]), list(zip(replay.names, pixels, strict=True)))
    return frame, renderer.scene


def render_video(path: str | Path, traj: Mapping[str, np.ndarray], model: Any, spec: VideoSpec = VideoSpec()) -> Path:
    """Write the run as an H.264 mp4 of `spec.width` x `spec.height` at `spec.fps`.

    Raises:
        VideoUnavailable: no OpenGL context (what to install in the message).
        ValueError: an unknown camera, an odd frame size, or no leader for the chase camera.
    """
    import imageio_ffmpeg
    import mujoco

    if spec.camera not in CAMERAS:
        raise ValueError(f"unknown camera {spec.camera!r}; expected one of {', '.join(CAMERAS)}")
    if spec.width % 2 or spec.height % 2 or spec.width < 16 or spec.height < 16:
        raise ValueError(f"expected an even frame size of at least 16 x 16, got {spec.width} x {spec.height}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    t = np.asarray(traj["t"], float)
    model = true_colour_lighting(model)
    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), spec.width)
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), spec.height)
    try:
        renderer = mujoco.Renderer(model, spec.height, spec.width)
    except Exception as exc:  # MuJoCo raises several types when the GL context cannot be made
        raise VideoUnavailable(f"{INSTALL_HINT} (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}: {exc})") from None
    replay = Replay(model, traj)
    camera = view_camera(model, spec, traj)
    reference = np.asarray(traj["reference"], float)[: len(t), :2] if "reference" in traj else np.zeros((0, 2))
    reference = reference[np.isfinite(reference).all(axis=1)][:: max(1, len(reference) // 200)]
    tmp = path.with_name(f".{path.name}.{os.getpid()}.partial.mp4")
    writer = imageio_ffmpeg.write_frames(str(tmp), (spec.width, spec.height), fps=spec.fps, codec="libx264",
                                         pix_fmt_out="yuv420p", macro_block_size=2, quality=7,
                                         output_params=["-g", str(spec.fps)])
    try:
        writer.send(None)
        for k in frame_indices(t, spec.fps):
            writer.send(_render(renderer, replay, camera, traj, int(k), spec, reference)[0])
        writer.close()
        os.replace(tmp, path)
    except BaseException:
        writer.close()
        tmp.unlink(missing_ok=True)
        raise
    finally:
        renderer.close()
    return path


def view_camera(model: Any, spec: VideoSpec, traj: Mapping[str, np.ndarray]) -> Any:
    """The camera of a video: a model camera id (chase) or a free `MjvCamera` (top, overview;
    the top camera's look-at point is moved to the robots' centroid at each frame)."""
    import mujoco

    names, roles = [str(n) for n in traj["robot_names"]], [str(r) for r in traj["roles"]]
    pos = np.asarray(traj["pos3"], float)[: len(traj["t"])]
    if spec.camera == "chase":
        if "leader" not in roles:
            raise ValueError("the chase camera follows the leader, and this scenario has none")
        return model.camera(f"{names[roles.index('leader')]}/chase").id
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.elevation, cam.azimuth = -90.0, 90.0  # straight down, +y up the image
    aspect, fovy = spec.width / spec.height, float(model.vis.global_.fovy)
    if spec.camera == "top":
        cam.distance = _distance_for(max(_extent(pos), 0.2), aspect, fovy)
    else:
        xy = pos[..., :2].reshape(-1, 2)
        xy = xy[np.isfinite(xy).all(axis=1)]
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        cam.lookat[:] = [*(0.5 * (lo + hi)), 0.0]
        cam.distance = _distance_for(max(0.5 * float(np.max(hi - lo)), 0.2), aspect, fovy)
    return cam


def pixels_per_metre(camera: Any, spec: VideoSpec, fovy_deg: float, height_m: float = 0.0) -> float:
    """Image scale of a top-down free camera for points `height_m` above the floor."""
    return spec.height / (2 * (camera.distance - height_m) * math.tan(math.radians(fovy_deg / 2)))
