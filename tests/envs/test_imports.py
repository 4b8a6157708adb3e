"""`import formation_mj` (and its API, CLI and Simulation) imports none of the `rl` extra's packages:
they are needed only by `formation_mj.envs`."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RL = ("gymnasium", "pettingzoo", "dm_env")


def _loaded(imports: str) -> list[str]:
    code = f"import sys\n{imports}\nprint(' '.join(m for m in {RL!r} if m in sys.modules))"
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120,
                          env={"PYTHONPATH": str(ROOT), "PATH": ""})
    assert done.returncode == 0, done.stderr
    return done.stdout.split()


def test_import_formation_mj_imports_no_rl_package() -> None:
    assert _loaded("import formation_mj, formation_mj.api, formation_mj.simulation, formation_mj.cli") == []


def test_the_check_sees_them_when_the_envs_are_imported() -> None:
    assert _loaded("import formation_mj.envs.parallel, formation_mj.envs.dm") == list(RL)
