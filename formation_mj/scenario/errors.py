"""The one error type for bad scenario input: file, key path and what was expected."""

from __future__ import annotations


class ScenarioError(Exception):
    """Raised for any malformed scenario; the CLI prints it and exits with status 2.

    Args:
        message: what is wrong and what was expected.
        key: dotted key path inside the file, e.g. `robots[1].pose` (empty for the whole file).
        file: the scenario file, when known.
    """

    def __init__(self, message: str, key: str = "", file: str | None = None):
        self.message, self.key, self.file = message, key, file
        super().__init__(str(self))

    def __str__(self) -> str:
        if self.file is None and self.key and (self.key.startswith("-") or self.key.isupper()):
            return f"{self.key}: {self.message}"  # a command-line option or positional, not a scenario key
        where = self.file or "<scenario>"
        return f"{where}: {self.key}: {self.message}" if self.key else f"{where}: {self.message}"

    def with_file(self, file: str) -> ScenarioError:
        return ScenarioError(self.message, self.key, file)

    def under(self, prefix: str) -> ScenarioError:
        """The same error with `prefix` prepended to the key path."""
        key = f"{prefix}.{self.key}" if self.key and not self.key.startswith("[") else f"{prefix}{self.key}"
        return ScenarioError(self.message, key, self.file)
