"""Robots: one module per robot type (diffdrive.py, omni.py, carlike.py), registered in
robot_type.py's `ROBOT_TYPES` when robots/types.py is imported; drive layers (drive.py,
carlike.py) and the nominal parameters read from the compiled model (params.py)."""
