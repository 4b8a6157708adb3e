"""The files formation-mj ships (robot MJCF, scenarios, the claims file): the one place that finds them.

A wheel carries them inside the package, at `formation_mj/_data/mjcf` and
`formation_mj/_data/scenarios` (pyproject.toml maps the repository's top-level `assets/mjcf/` and
`scenarios/` there at build time), and they are found with `importlib.resources`. A source
checkout (an editable install, or `PYTHONPATH` pointing at the repository) has no `_data`
folder; the files are then read where they live in the repository.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

# shipped folder -> where it lives in the repository, relative to its root
_CHECKOUT = {"mjcf": Path("assets") / "mjcf", "scenarios": Path("scenarios")}
CLAIMS_NAME = "claims.toml"


def _shipped(kind: str) -> Path:
    """The real folder of one kind of shipped file.

    MuJoCo parses robot files from paths (and a file may include others by relative path), so this must be a
    folder on disk: a package installed from a wheel is one (`files()` returns a `pathlib.Path`).
    """
    installed = files("formation_mj") / "_data" / kind
    if installed.is_dir():
        if not isinstance(installed, Path):  # a zip import: the MJCF includes need real files
            raise RuntimeError(f"formation_mj's shipped files must be installed on disk, not in an archive: {installed}")
        return installed
    return Path(__file__).resolve().parent.parent / _CHECKOUT[kind]


def mjcf_dir() -> Path:
    """The robot models: one folder per robot type (`diffdrive/`, `omni/`, `carlike/`)."""
    return _shipped("mjcf")


def scenario_dir() -> Path:
    """The shipped scenarios and the claims file."""
    return _shipped("scenarios")


def claims_file() -> Path:
    """The paper claims `formation-mj audit` checks."""
    return scenario_dir() / CLAIMS_NAME


def shipped_scenarios() -> list[Path]:
    """The shipped scenario files, sorted by name (the claims file is not a scenario)."""
    return sorted(p for p in scenario_dir().glob("*.toml") if p.name != CLAIMS_NAME)


def scenario_path(arg: str | Path) -> Path:
    """A scenario argument as a file: an existing path as given, else a shipped scenario's name.

    `triangle_line` means the shipped `triangle_line.toml` unless a file of that name exists here; a
    name with a folder or a suffix is always a path (so a typo in a path is reported as not found).
    """
    p = Path(arg)
    if p.exists() or p.name != str(arg) or p.suffix:
        return p
    shipped = scenario_dir() / f"{p.name}.toml"
    return shipped if shipped.is_file() and shipped.name != CLAIMS_NAME else p
