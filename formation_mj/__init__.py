"""formation-mj: a MuJoCo physics testbed for multi-robot leader-follower formation control."""

__version__ = "0.1.0"


def run(scenario, **kwargs):
    """Run a scenario; see `formation_mj.runner.run`."""
    from formation_mj.runner import run as _run

    return _run(scenario, **kwargs)


def __getattr__(name: str) -> type:
    if name == "Simulation":  # the stepping loop (formation_mj/simulation.py), imported on first use
        from formation_mj.simulation import Simulation

        return Simulation
    raise AttributeError(f"module 'formation_mj' has no attribute {name!r}")
