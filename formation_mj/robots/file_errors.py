"""The one error of file robots (robots/file_robot.py and its drive classes' modules)."""

from __future__ import annotations

from pathlib import Path


class RobotFileError(ValueError):
    """A robot file or its mapping is unusable: one line naming the file, the key and what was found."""

    def __init__(self, file: Path | str, key: str, found: str):
        self.file, self.key, self.found = str(file), key, found
        super().__init__(f"{file}: {key}: {found}")
