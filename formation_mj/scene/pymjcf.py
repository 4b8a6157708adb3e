"""dm_control.mjcf (PyMJCF), imported without touching the environment.

Importing it imports dm_control's renderer, which, when `MUJOCO_GL` is unset, probes GLFW; on a
machine without a display GLFW warns that `DISPLAY` is missing. formation-mj never renders through
dm_control, so that one warning is silenced for this import only. The user's `MUJOCO_GL` (set or
not) is left as it is, so their own `mujoco.Renderer` picks the backend they chose.
"""

import warnings

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", module="glfw")
    from dm_control import mjcf

__all__ = ["mjcf"]
