"""Video: a 2 s run gives an mp4 of the stated size and frame count in which the leader moves by
the distance it travelled; no OpenGL backend is bad input (exit 2) naming what to install."""

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from formation_mj.cli import main
from formation_mj.record import video
from formation_mj.record.files import read_npz

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "triangle_line.toml"
W, H, FPS, DURATION = 320, 240, 20, 2.0


def _backend_or_skip() -> str:
    reasons = []
    for name in video.BACKENDS:
        why = video.probe_backend(name)
        if why is None:
            return name
        reasons.append(f"{name}: {why}")
    print(f"no OpenGL context: {'; '.join(reasons)}")
    pytest.skip(f"creating a GL context failed ({'; '.join(reasons)})")


def _frames(path: Path) -> tuple[dict, list[np.ndarray]]:
    """Decode with the bundled ffmpeg in one subprocess call (imageio-ffmpeg's frame reader leaves
    its pipes open, which the warnings-as-errors suite reports)."""
    import imageio_ffmpeg

    out = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-nostdin", "-i", str(path), "-f", "rawvideo",
                          "-pix_fmt", "rgb24", "-"], capture_output=True, check=True)
    video = re.search(r"Video:.*?(\d{2,5})x(\d{2,5}).*?([\d.]+) fps", out.stderr.decode(errors="replace"))
    w, h, fps = int(video[1]), int(video[2]), float(video[3])
    frames = np.frombuffer(out.stdout, np.uint8).reshape(-1, h, w, 3)
    return {"size": (w, h), "fps": fps}, list(frames)


def _leader_pixel(frame: np.ndarray) -> np.ndarray:
    """Centroid of the leader's shell (robot 0: Okabe-Ito orange, lit towards yellow): red and
    green high, blue low; the floor is blue-grey and the followers are blue and green."""
    r, g, b = (frame[..., c].astype(int) for c in range(3))
    mask = (r > 170) & (g > 110) & (b < 110)
    assert mask.sum() > 30, "leader not found in the frame"
    ys, xs = np.nonzero(mask)
    return np.array([xs.mean(), ys.mean()])


def test_two_second_video_shows_the_leader_travel(tmp_path):
    backend = _backend_or_skip()
    out, mp4 = tmp_path / "run", tmp_path / "run.mp4"
    env = {**os.environ, "MUJOCO_GL": backend, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-m", "formation_mj.cli", "run", str(SCENARIO), "--duration", str(DURATION),
                           "--out", str(out), "--quiet", "--video", str(mp4), "--video-camera", "overview",
                           "--video-size", f"{W}x{H}", "--video-fps", str(FPS)],
                          env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    meta, frames = _frames(mp4)
    assert tuple(meta["size"]) == (W, H) and meta["fps"] == FPS
    assert len(frames) == int(DURATION * FPS) + 1  # frames at 0, 1/fps, ..., 2 s
    traj = read_npz(out / "trajectory.npz")
    k = video.frame_indices(traj["t"], FPS)
    assert len(k) == len(frames)
    travelled = np.hypot(*(traj["pos3"][k[-1], 0, :2] - traj["pos3"][k[0], 0, :2]))
    assert travelled > 0.1  # the leader does move
    import mujoco  # the scale of the camera the video used, from the same model

    from formation_mj.runner import prepare
    from formation_mj.scenario.schema import load_scenario

    model = prepare(load_scenario(out / "scenario.toml")).model
    spec = video.VideoSpec("overview", W, H, FPS)
    scale = video.pixels_per_metre(video.view_camera(model, spec, traj), spec, float(model.vis.global_.fovy),
                                   height_m=float(traj["pos3"][0, 0, 2]))
    moved_px = np.hypot(*(_leader_pixel(frames[-1]) - _leader_pixel(frames[0])))
    assert moved_px == pytest.approx(travelled * scale, rel=0.2)
    assert mujoco is not None


def test_no_gl_backend_is_bad_input_naming_what_to_install(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("MUJOCO_GL", "disable")
    monkeypatch.setattr(video, "probe_backend", lambda name: f"{name} cannot start here (test)")
    status = main(["run", str(SCENARIO), "--duration", "0.1", "--out", str(tmp_path / "o"), "--quiet",
                   "--video", str(tmp_path / "x.mp4")])
    err = capsys.readouterr().err
    assert status == 2 and err.startswith("error: ") and "libosmesa6" in err and "libegl1" in err
    assert "Traceback" not in err and not (tmp_path / "o").exists()


def test_bad_video_options_are_bad_input(tmp_path, capsys):
    for extra in (["--video-size", "641x480"], ["--video-fps", "0"]):
        assert main(["run", str(SCENARIO), "--out", str(tmp_path / "o"), "--video", str(tmp_path / "v.mp4"),
                     *extra]) == 2
    assert capsys.readouterr().err.count("error: ") == 2


def test_frame_times_are_simulated_time():
    t = np.arange(0, 201) * 0.01
    idx = video.frame_indices(t, 30)
    assert len(idx) == 61 and idx[0] == 0 and idx[-1] == 200
    np.testing.assert_array_less(t[idx] - np.arange(61) / 30, 1e-9)  # the sample at or before each frame time
    np.testing.assert_array_less(np.arange(61) / 30 - t[idx], 0.01 + 1e-9)


def test_video_dir_gives_each_run_its_mp4_and_the_report_links_it(tmp_path):
    from formation_mj.batch.plan import plan_runs
    from formation_mj.batch.report import runs_table

    plan = plan_runs([str(SCENARIO)], controllers={"follower": ["l_psi_fl", "apf"]}, duration=0.2,
                     video_dir=str(tmp_path / "videos"), video_spec=("chase", 320, 240, 10), check_start=False)
    assert [Path(s.video).name for s in plan.specs] == [f"{s.run_id}.mp4" for s in plan.specs]
    assert all(s.video_spec == ("chase", 320, 240, 10) for s in plan.specs)
    Path(plan.specs[0].video).parent.mkdir(parents=True)
    Path(plan.specs[0].video).write_bytes(b"\x00")  # as if rendered
    table = runs_table(plan.specs, tmp_path)
    assert f"[mp4](videos/{plan.specs[0].run_id}.mp4)" in table[2] and table[3].endswith("| – |")


@pytest.fixture(scope="module")
def top(tmp_path_factory):
    """A 1 s run of the triangle scenario as a top-camera video, and, measured in a subprocess (the
    GL backend is chosen at MuJoCo's import), frame 0's shell colours under the video's lighting
    and the scene's own, each robot's shell pixels and its projected pixel."""
    import json

    backend = _backend_or_skip()
    tmp = tmp_path_factory.mktemp("top")
    out, mp4 = tmp / "run", tmp / "top.mp4"
    env = {**os.environ, "MUJOCO_GL": backend, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-m", "formation_mj.cli", "run", str(SCENARIO), "--duration", "1",
                           "--out", str(out), "--quiet", "--video", str(mp4), "--video-camera", "top",
                           "--video-size", f"{W}x{H}", "--video-fps", "10"],
                          env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    code = f"""
import json
import numpy as np
from formation_mj.record import video
from formation_mj.record.files import read_npz
from formation_mj.runner import prepare
from formation_mj.scenario.schema import load_scenario
traj = read_npz("{out}/trajectory.npz")
model = prepare(load_scenario("{out}/scenario.toml")).model
spec = video.VideoSpec("top", {W}, {H}, 10)
frame, masks, pixels = video.robot_views(model, traj, 0, spec)
print(json.dumps({{"measured": [c.tolist() for c in video.robot_colours(model, traj, 0, spec)],
                  "default": [c.tolist() for c in video.robot_colours(model, traj, 0, spec, lighting=lambda m: m)],
                  "masks": [np.argwhere(m).tolist() for m in masks], "pixels": pixels.tolist()}}))
"""
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return _frames(mp4)[1], read_npz(out / "trajectory.npz"), json.loads(done.stdout)


def test_robot_colour_in_the_video_is_its_palette_colour(top):
    """Measured as the median RGB of the robot's shell pixels (MuJoCo's segmentation render of a
    top-camera frame), within COLOUR_TOLERANCE ΔE76 of the palette colour: in the rendered frame
    and in the encoded mp4. The scene's own lighting made the leader's #E69F00 a pale yellow."""
    from formation_mj.record.colours import delta_e, robot_rgb8

    frames, traj, got = top
    for i, name in enumerate(traj["robot_names"]):
        want = robot_rgb8(i)
        assert delta_e(got["measured"][i], want) <= video.COLOUR_TOLERANCE, (name, got["measured"][i], want)
        ys, xs = np.array(got["masks"][i]).T
        encoded = np.median(frames[0][ys, xs], axis=0)
        assert delta_e(encoded, want) <= video.COLOUR_TOLERANCE, (name, encoded, want)
    # the scene's own lighting: the leader washed out towards yellow, far beyond the tolerance
    assert delta_e(got["default"][0], robot_rgb8(0)) > 3 * video.COLOUR_TOLERANCE


def test_frames_show_sim_time_and_robot_labels(top):
    frames, traj, got = top
    assert len(frames) == 11
    corner = [f[:18, :70].astype(int) for f in frames]  # the time's box at the top left
    for f in corner:
        assert (f.min(axis=2) > 200).sum() > 15 and (f.max(axis=2) < 50).sum() > 100  # white text, dark box
    assert np.abs(corner[0] - corner[5]).sum() > 0  # the time moves on
    for i, name in enumerate(traj["robot_names"]):
        x, y = got["pixels"][i]
        ys, xs = np.array(got["masks"][i]).T
        assert np.hypot(xs.mean() - x, ys.mean() - y) < 4, name  # the projection finds the robot
        label = frames[0][max(0, int(y) - 20):int(y) - 4, int(x) + 8:int(x) + 8 + 6 * len(name)].astype(int)
        assert (label.max(axis=2) < 50).sum() > 20 and (label.min(axis=2) > 200).sum() > 5, name
