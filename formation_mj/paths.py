"""Where formation-mj may write: names that become path parts, and the one join that keeps every
output file inside the folder it was given (docs/limits.md, "Output paths").

A name from a scenario file (the scenario's `name`, a robot's or an obstacle's) must match `NAME`;
a name taken from a file's stem is made to match instead (`sanitise_name`), since the user did
not choose it as a name.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
from pathlib import Path

from formation_mj.scenario.errors import ScenarioError

NAME_MAX = 64
NAME = re.compile(rf"^[A-Za-z][A-Za-z0-9_-]{{0,{NAME_MAX - 1}}}$")
NAME_RULE = f"a name of 1-{NAME_MAX} letters, digits, '_' or '-' starting with a letter"
DEFAULT_ROOT = Path("runs")


def check_name(value: str, key: str) -> str:
    """`value` if it is a valid name, else a ScenarioError at `key` (no path parts, no '..')."""
    if not NAME.match(value):
        shown = value if len(value) <= 40 else value[:37] + "..."
        raise ScenarioError(f"expected {NAME_RULE}, got {shown!r}", key)
    return value


def sanitise_name(stem: str) -> str:
    """A valid name made from a file stem: the stem itself when it is one; else other characters
    become '_', a letter leads, and a digest of the stem follows (cut to NAME_MAX in all), so two
    different stems never give one name (`λ` and `.` both read `s__` once replaced)."""
    if NAME.match(stem):
        return stem
    name = re.sub(r"[^A-Za-z0-9_-]", "_", stem)
    if not name[:1].isalpha():
        name = "s_" + name
    tag = hashlib.sha256(stem.encode("utf-8", "surrogatepass")).hexdigest()[:8]
    return f"{name[:NAME_MAX - len(tag) - 1]}-{tag}"


def safe_join(root: str | Path, *parts: str, key: str = "output") -> Path:
    """`root/part/...`, refused (ScenarioError) when the result resolves outside `root`.

    Symbolic links are resolved too, so a link inside `root` cannot lead a write elsewhere.
    """
    base = Path(root).resolve()
    for part in parts:
        if "\x00" in part:
            raise ScenarioError(f"refusing an output path with a NUL byte under {root}", key)
    target = base.joinpath(*parts).resolve()
    if target != base and base not in target.parents:
        raise ScenarioError(f"refusing to write {Path(*parts)}: it resolves outside the output folder {root}",
                            key)
    return Path(root).joinpath(*parts)


def check_output_dir(path: str | Path, option: str) -> Path:
    """An output folder that exists as a folder or can be created: checked before anything runs.

    Raises:
        ScenarioError: the path is a file, lies under a file, or is not writable.
    """
    p = Path(path)
    if "\x00" in str(p):
        raise ScenarioError("expected a folder path without NUL bytes", option)
    if p.exists() and not p.is_dir():
        raise ScenarioError(f"{p} is an existing file: expected a folder", option)
    probe = p
    while not probe.exists():  # the nearest existing ancestor must be a writable folder
        probe = probe.parent
    if not probe.is_dir():
        raise ScenarioError(f"{p} lies under the file {probe}: expected a folder", option)
    _probe_writable(probe, option)
    return p


def _probe_writable(folder: Path, option: str) -> None:
    """Create and remove a temporary file in `folder`: the only test that holds for every user
    (root passes `os.access`) and file system (/proc, read-only mounts)."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".formation-mj-probe.", dir=folder)
    except OSError as exc:
        raise ScenarioError(f"cannot write under {folder}: {exc.strerror or exc}", option) from None
    os.close(fd)
    os.unlink(tmp)


def check_output_file(path: str | Path, option: str) -> Path:
    """An output file whose folder exists (or can be created) and is writable, and that is no folder."""
    p = Path(path)
    if "\x00" in str(p):
        raise ScenarioError("expected a file path without NUL bytes", option)
    if p.is_dir():
        raise ScenarioError(f"{p} is a folder: expected a file name", option)
    if p.exists() and not os.access(p, os.W_OK):
        raise ScenarioError(f"cannot overwrite {p}: permission denied", option)
    check_output_dir(p.parent, option)
    return p
