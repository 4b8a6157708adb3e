"""Control layer: pure numpy laws behind one interface; never imports MuJoCo.

Its public names (`Controller`, `Command`, `Observation`, `register_controller`, ...) are
exported once, by `formation_mj.api`; inside the package, import them from their modules
(`control.base`, `control.controllers`).
"""
