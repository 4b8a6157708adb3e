"""Exit statuses of `formation-mj`, shared by every sub-command and listed in `--help`."""

from __future__ import annotations

EXIT_OK = 0
EXIT_AUDIT_CHANGED = 1  # an audit verdict differs from the stored expectation
EXIT_BAD_INPUT = 2  # bad input: one line naming the file, key or option; nothing ran
EXIT_RUN_FAILED = 3  # a run failed (diverged, physics warning, a law raised)
EXIT_COLLISION = 4  # the run(s) completed but robots touched, under --fail-on-collision
EXIT_INTERRUPTED = 130

EPILOG = f"""exit status:
  {EXIT_OK}    ok
  {EXIT_AUDIT_CHANGED}    audit: a verdict differs from the stored expectation
  {EXIT_BAD_INPUT}    bad input (one line naming the file, key or option; nothing ran)
  {EXIT_RUN_FAILED}    a run failed (diverged, MuJoCo physics warning, or a law raised)
  {EXIT_COLLISION}    the run(s) completed but robots touched, under --fail-on-collision
  {EXIT_INTERRUPTED}  interrupted"""

PLUGIN_HELP = ("load user laws, presets and references from a Python file; the file RUNS AS PYTHON with your "
               "rights (repeatable)")
