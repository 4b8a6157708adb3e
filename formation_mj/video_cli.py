"""Command-line options of the video (`run --video`, `compare`/`sweep --video-dir`): parsing and
the OpenGL backend check, done before MuJoCo is imported (it picks its backend then)."""

from __future__ import annotations

import argparse
import os
import re

from formation_mj.scenario.errors import ScenarioError


def add_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--video-camera", choices=("top", "chase", "overview"), default="top",
                   help="top: straight down, following the robots; chase: behind the leader; overview: fixed, "
                        "the whole run (default top)")
    p.add_argument("--video-size", default="640x480", metavar="WxH", help="frame size in pixels (default 640x480)")
    p.add_argument("--video-fps", type=int, default=30, help="frames per simulated second (default 30)")


def video_spec(args: argparse.Namespace, option: str) -> tuple[str, int, int, int]:
    """(camera, width, height, fps), checked; selects the GL backend (exit 2 when there is none).

    Raises:
        ScenarioError: a malformed size or rate, or no OpenGL backend (what to install).
    """
    m = re.fullmatch(r"(\d+)x(\d+)", args.video_size.strip())
    if not m or int(m.group(1)) % 2 or int(m.group(2)) % 2 or min(int(m.group(1)), int(m.group(2))) < 16:
        raise ScenarioError(f"expected WIDTHxHEIGHT in even pixels of at least 16, got {args.video_size!r}",
                            "--video-size")
    if not 1 <= args.video_fps <= 240:
        raise ScenarioError(f"expected 1 to 240 frames per second, got {args.video_fps}", "--video-fps")
    from formation_mj.record.video import VideoUnavailable, probe_backend, select_backend

    preset = os.environ.get("MUJOCO_GL", "").strip()
    try:
        backend = select_backend()
    except VideoUnavailable as exc:
        raise ScenarioError(str(exc), option) from None
    # select_backend keeps a value the user set untried: try it now, not after the whole simulation
    why = probe_backend(backend) if preset and backend == preset.lower() else None
    if why is not None:
        raise ScenarioError(f"MUJOCO_GL={preset} cannot create an offscreen OpenGL context here ({why}): expected an "
                            f"installed backend (egl, osmesa), or MUJOCO_GL unset to let formation-mj pick one", option)
    return args.video_camera, int(m.group(1)), int(m.group(2)), args.video_fps
