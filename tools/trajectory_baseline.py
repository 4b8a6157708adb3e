"""Bit-identity check for refactors: compiled models and trajectories against a saved baseline.

`save DIR` runs every shipped scenario on both plants and writes, per scenario, the arrays of its
`trajectory.npz` (`<name>-<plant>.npz`) and every array field of its compiled `MjModel`
(`<name>.model.npz`); it does the same for one robot of every type, fidelity and preset, and for
a scene with walls, an obstacle and a floor patch (model only). `compare DIR` does the same work
again and prints, per scenario, each array that differs from the baseline (a key present on one
side only is reported too; a new key is allowed with `--allow-new`). Exit 1 on any difference.

    python tools/trajectory_baseline.py save /tmp/baseline [--duration 3] [--jobs 2]
    git checkout <refactor>
    python tools/trajectory_baseline.py compare /tmp/baseline [--duration 3] [--jobs 2]

`--models-only` checks the compiled models alone (a few seconds). `compare --worlds 4` runs each
scenario as four worlds of one loop and compares each with the baseline of the run alone;
`--stepped` does it through a `Simulation` stepped without commands.

Timings and wall-clock fields are not arrays of the trajectory and are not compared.
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import mujoco
import numpy as np

from formation_mj.resources import shipped_scenarios
from formation_mj.robots.types import ROBOT_TYPES
from formation_mj.runner import prepare, run, run_worlds
from formation_mj.scenario.schema import load_scenario, parse_scenario
from formation_mj.simulation import Simulation

PLANTS = ("mujoco", "nominal")


NAMED = {"body": "nbody", "joint": "njnt", "geom": "ngeom", "site": "nsite", "camera": "ncam", "light": "nlight",
         "texture": "ntex", "material": "nmat", "pair": "npair", "exclude": "nexclude", "actuator": "nu",
         "sensor": "nsensor", "numeric": "nnumeric", "tendon": "ntendon", "equality": "neq", "mesh": "nmesh"}
# compared as names per object instead; nbuffer is the model's memory size, which names change
NAME_FIELDS = ("names", "names_map", "_sizes", "nnames", "nnames_map", "nbuffer")


def model_arrays(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    """Every array and size of the model and of its `opt` and `stat` structs, and the element names
    per object type (`names.<type>`: a renamed element shows there, not as shifted addresses)."""
    out = {}
    for name in dir(model):
        value = getattr(model, name, None)
        if name.startswith("name_") or name in NAME_FIELDS:
            continue
        if isinstance(value, np.ndarray):
            out[name] = value.copy()
        elif isinstance(value, int) and not name.startswith("_"):
            out[name] = np.array(value)
    for kind, count in NAMED.items():
        obj = mujoco.mjtObj.__members__[f"mjOBJ_{kind.upper()}"]
        names = [mujoco.mj_id2name(model, obj, i) or "" for i in range(getattr(model, count))]
        out[f"names.{kind}"] = np.array(names, dtype=str)
    for struct in ("opt", "stat"):
        obj = getattr(model, struct)
        for name in dir(obj):
            if not name.startswith("_"):
                value = getattr(obj, name)
                if isinstance(value, int | float | np.ndarray):
                    out[f"{struct}.{name}"] = np.array(value)
    return out


def _single(rtype: str, fidelity: str, preset: str) -> dict:
    robot = {"name": "r0", "type": rtype, "fidelity": fidelity, "preset": preset, "pose": [0.1, -0.2, 0.3],
             "controller": "kanayama"}
    return {"duration_s": 1.0, "reference": {"type": "line", "start": [0.1, -0.2], "heading": 0.3, "speed": 0.1},
            "robots": [robot]}


def _extras() -> dict[str, dict]:
    cases = {f"model-{t}-{f}-{p}": _single(t, f, p)
             for t, rt in ROBOT_TYPES.items() for f in rt.files for p in rt.presets}
    scene = _single("diffdrive", "fast", "default")
    scene["arena"] = {"half_size_m": [3.0, 2.0], "walls": True}
    scene["obstacles"] = [{"name": "post", "shape": "cylinder", "pos": [1.0, 1.0], "radius": 0.1},
                          {"name": "crate", "shape": "box", "pos": [-1.0, 1.0], "half_size": [0.2, 0.1], "yaw": 0.4}]
    scene["disturbances"] = {"floor_patch": [{"pos": [0.5, 0.0], "half_size": [0.3, 0.3], "friction": 0.1}]}
    cases["model-walls-obstacles-patch"] = scene
    return cases


def _work(job: tuple[str, str, str | None, float | None, int, bool]) -> tuple[str, list[dict[str, np.ndarray]]]:
    """The model's arrays, or the trajectory of each of `worlds` copies of the run in one loop (through
    `run`/`run_worlds`, or a `Simulation` stepped without commands when `stepped`)."""
    name, source, plant, duration, worlds, stepped = job
    sc = parse_scenario(_extras()[source]) if source.startswith("model-") else load_scenario(source)
    if plant is None:
        return f"{name}.model", [model_arrays(prepare(sc).model)]
    if stepped:
        sim = Simulation([sc] * worlds, plant=plant, duration=duration)
        sim.reset()
        while not sim.done:
            sim.step()
        results = sim.result()
    else:
        results = [run(sc, plant=plant, duration=duration)] if worlds == 1 else \
            run_worlds([sc] * worlds, plant=plant, duration=duration)
    out = []
    for res in results:
        arrays = {k: np.asarray(v) for k, v in res.trajectory.items()}
        arrays["status"] = np.array(f"{res.status}: {res.reason}")
        out.append(arrays)
    return f"{name}-{plant}", out


def jobs(duration: float | None, worlds: int = 1, stepped: bool = False) -> list[tuple]:
    out: list[tuple] = []
    for path in shipped_scenarios():
        out.append((path.stem, str(path), None, None, 1, False))
        out += [(path.stem, str(path), plant, duration, worlds, stepped) for plant in PLANTS]
    out += [(name, name, None, None, 1, False) for name in _extras()]
    return out


def diff(old: dict[str, np.ndarray], new: dict[str, np.ndarray], allow_new: bool) -> list[str]:
    problems = [f"{k}: missing" for k in sorted(set(old) - set(new))]
    if not allow_new:
        problems += [f"{k}: new" for k in sorted(set(new) - set(old))]
    for k in sorted(set(old) & set(new)):
        a, b = old[k], new[k]
        if a.dtype.kind == b.dtype.kind == "U" and a.shape == b.shape:  # names: widths may differ
            a, b = a.astype(object), b.astype(object)
        if a.shape != b.shape or a.dtype != b.dtype:
            problems.append(f"{k}: {a.dtype}{a.shape} -> {b.dtype}{b.shape}")
        elif (a != b).any() if a.dtype == object else a.tobytes() != b.tobytes():
            changed = np.flatnonzero(a.ravel() != b.ravel()) if a.size else []
            examples = ", ".join(f"{a.ravel()[i]!r} -> {b.ravel()[i]!r}" for i in changed[:3]) if a.dtype == object else ""
            problems.append(f"{k}: {len(changed)} values differ" + (f" ({examples})" if examples else ""))
    return problems


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=("save", "compare"))
    ap.add_argument("folder", type=Path)
    ap.add_argument("--duration", type=float, default=None, help="seconds per run (default: each scenario's own)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--models-only", action="store_true", help="only the compiled models (seconds, not minutes)")
    ap.add_argument("--allow-new", action="store_true", help="keys and runs absent from the baseline are not differences")
    ap.add_argument("--worlds", type=int, default=1, help="compare: each run as this many worlds of one loop, each "
                    "compared with the baseline")
    ap.add_argument("--stepped", action="store_true", help="compare: through a Simulation stepped without commands")
    args = ap.parse_args(argv)
    if args.mode == "save" and (args.worlds != 1 or args.stepped):
        ap.error("a baseline is saved from runs alone: --worlds and --stepped are for compare")
    args.folder.mkdir(parents=True, exist_ok=True)
    failed = 0
    with ProcessPoolExecutor(args.jobs) as pool:
        work = [j for j in jobs(args.duration, args.worlds, args.stepped) if not (args.models_only and j[2] is not None)]
        for key, each in pool.map(_work, work):
            path = args.folder / f"{key}.npz"
            if args.mode == "save":
                np.savez(path, **each[0])
                print(f"saved {key}", flush=True)
                continue
            if not path.exists():  # a scenario or robot the baseline does not have: new, like a new key
                failed += not args.allow_new
                print(f"{key}: new (not in the baseline)", flush=True)
                continue
            with np.load(path) as saved:
                base = dict(saved)
            problems = [f"world {j}: {p}" if len(each) > 1 else p
                        for j, arrays in enumerate(each) for p in diff(base, arrays, args.allow_new)]
            failed += bool(problems)
            print(f"{key}: " + ("identical" if not problems else "; ".join(problems)), flush=True)
    if args.mode == "compare":
        print("all identical" if not failed else f"{failed} differ")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
