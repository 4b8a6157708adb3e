"""The wheel, installed (not editable) into a fresh virtual environment, runs from any folder.

Slow (a wheel build with pip's build isolation, which needs the package index for setuptools); the
same check runs in .ci/run. The new environment borrows this one's dependencies through a path
file, so nothing but formation-mj itself is installed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _sh(*cmd, cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=600, check=True)


@pytest.mark.slow
def test_the_installed_wheel_runs_shipped_scenarios_from_any_folder(tmp_path):
    src = tmp_path / "src"  # a copy of the tracked files: no build/ or egg-info of the checkout leaks in
    files = _sh("git", "ls-files", "-z", cwd=ROOT).stdout.split("\0")
    for name in filter(None, files):
        if (ROOT / name).is_file():
            (src / name).parent.mkdir(parents=True, exist_ok=True)
            (src / name).write_bytes((ROOT / name).read_bytes())
    _sh(sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--wheel-dir", tmp_path / "dist", src, cwd=tmp_path)
    wheel = next((tmp_path / "dist").glob("formation_mj-*.whl"))
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    site = _sh(py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])", cwd=tmp_path).stdout.strip()
    # this environment's dependencies, as a plain path entry (its own .pth files, such as an editable
    # formation-mj, are not processed from there)
    Path(site, "zz_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _sh(py, "-m", "pip", "install", "--quiet", "--no-deps", wheel, cwd=tmp_path)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MUJOCO_GL")}
    cli = env_dir / "bin" / "formation-mj"
    where = _sh(py, "-c", "import formation_mj.resources as r; print(r.mjcf_dir())", cwd=work, env=env).stdout.strip()
    assert Path(where).is_relative_to(env_dir)
    _sh(cli, "validate", "triangle_line", "seed000_sine", "seed003_type11_pair", cwd=work, env=env)
    _sh(cli, "run", "triangle_line", "--duration", "0.3", "--out", "r", cwd=work, env=env)
    metrics = json.loads((work / "r" / "metrics.json").read_text())
    assert metrics["status"] == "ok" and metrics["sim_time_s"] == pytest.approx(0.3)
    _sh(cli, "audit", "--quick", "--only", "C004-3", "--plant", "nominal", "--out", "a", cwd=work, env=env)
    assert "C004-3" in (work / "a" / "audit.md").read_text()
