"""Physics cost of the fast omni robot: `mj_step` alone, per robot-step, in closed and open loop.

For each robot count the benchmark scenario of `formation-mj bench` (`formation_scenario`: a
Kanayama leader on a line, `l_psi_fl` followers in a grid) runs through `runner.run`; its
recorded voltages are then replayed with `mj_step` from the run's initial state (the physics of
that very closed-loop trajectory, no controller), and the run's time-mean voltages are held fixed
(open loop). Each scene is measured as built and with impratio forced back to 10 (the arena's
value before the omni robot stated `arena_impratio` = 1), interleaved so that a change in the
machine's load hits both. Reported per robot-step: median wall time, Newton iterations (summed
over the constraint islands), contacts (ncon) and constraint rows (nefc); `spurious` counts
contacts other than the floor-wheel pairs (chassis on the floor, ...), which must stay 0.

`--before PATH` adds another omni robot file, measured like the shipped one (fidelity "before";
a file without `arena_impratio` runs at 10), e.g. the model before the 1 nm capsule and
arena_impratio: `git show b156bc0:assets/mjcf/omni/omni.xml > /tmp/omni_before.xml`.
`--prototype PATH` adds a single-robot omni file (the numbers in docs/performance.md used the
anisotropic-friction prototype the shipped model was developed from, not part of the repository), replicated N
times on a grid, driving forward at 0.3 m/s on its no-load voltages.

    python tools/measure_cost.py [--robots 1,3,5,20] [--duration 3] [--repeats 5]
        [--before /tmp/omni_before.xml] [--prototype FILE.xml]

Timings are medians of `--repeats` runs; iterations and contact counts are deterministic.
"""

from __future__ import annotations

import argparse
import re
import statistics
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository's package, installed or not

from formation_mj.bench.measure import formation_scenario, mean_controls, physics_state, recorded_controls
from formation_mj.runner import run
from formation_mj.scenario.schema import parse_scenario

CHUNK = 10  # physics steps per control period (1 ms / 10 ms)
VARIANTS = {"omni.xml": None, "omni.xml forced to impratio 10": 10.0}


def closed_loop(robots: int, duration: float, impratio: float | None, fidelity: str = "fast"):
    """One closed-loop run: (model, initial full state, recorded ctrl rows, mean ctrl)."""
    scenario = formation_scenario("omni", robots, duration=duration, fidelity=fidelity)
    start: list[np.ndarray] = []

    def on_start(plant) -> None:
        if impratio is not None:
            plant.model.opt.impratio = impratio
        start.append(physics_state(plant.model, plant.data))

    res = run(parse_scenario(scenario, name=scenario["name"]), on_start=on_start)
    if not res.ok:
        raise RuntimeError(res.reason)
    return res.model, start[0], recorded_controls(res), mean_controls(res)


def _data(model: mujoco.MjModel, initial: np.ndarray) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, initial, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(model, data)
    return data


def counts(model: mujoco.MjModel, initial: np.ndarray, rows: np.ndarray) -> dict[str, float]:
    """Per-step means over a replay: Newton iterations, ncon, nefc, contacts not from a pair."""
    data = _data(model, initial)
    pairs = {(int(a), int(b)) for a, b in zip(model.pair_geom1, model.pair_geom2, strict=True)}
    it = ncon = nefc = spurious = 0
    for row in rows:
        data.ctrl[:] = row
        for _ in range(CHUNK):
            mujoco.mj_step(model, data)
            it += int(data.solver_niter[: max(data.nisland, 1)].sum())
            ncon += data.ncon
            nefc += data.nefc
            spurious += sum((int(c.geom1), int(c.geom2)) not in pairs for c in data.contact[: data.ncon])
    steps = len(rows) * CHUNK
    return {"iters": it / steps, "ncon": ncon / steps, "nefc": nefc / steps, "spurious": spurious / steps}


def replay_time(model: mujoco.MjModel, initial: np.ndarray, rows: np.ndarray) -> float:
    data = _data(model, initial)
    wall = 0.0
    for row in rows:
        data.ctrl[:] = row
        t0 = time.perf_counter()
        mujoco.mj_step(model, data, nstep=CHUNK)
        wall += time.perf_counter() - t0
    return wall


def prototype_model(path: Path, robots: int, spacing: float = 0.8) -> mujoco.MjModel:
    """The single-robot prototype file replicated `robots` times (names r0_ -> rk_)."""
    src = path.read_text()
    body = re.search(r'(    <body name="r0_chassis".*?\n    </body>\n)', src, re.S).group(1)
    pairs = re.findall(r"    <pair[^\n]*\n", src)
    acts = re.findall(r'<general name="r0[^\n]*\n', src)
    bodies, pair_lines, act_lines = [], [], []
    for k in range(robots):
        x, y = -(k // 5) * spacing, (k % 5) * spacing
        bodies.append(body.replace("r0_", f"r{k}_").replace('pos="0.0 0.0 0.06"', f'pos="{x} {y} 0.06"', 1))
        pair_lines += [p.replace("r0_", f"r{k}_") for p in pairs]
        act_lines += [a.replace("r0_", f"r{k}_") for a in acts]
    text = src.replace(body, "".join(bodies))
    text = re.sub(r"  <contact>.*?</contact>", lambda _: "  <contact>\n" + "".join(pair_lines) + "  </contact>", text, flags=re.S)
    text = re.sub(r"  <actuator>.*?</actuator>", lambda _: "  <actuator>\n" + "".join(act_lines) + "  </actuator>", text,
                  flags=re.S)
    return mujoco.MjModel.from_xml_string(text)


def prototype_row(path: Path, robots: int, duration: float, repeats: int) -> str:
    model = prototype_model(path, robots)
    alpha = np.radians([45.0, 135.0, 225.0, 315.0])
    volts = 0.36 * (-np.sin(alpha) * 0.3) / 0.06  # K_w * rim speed / R for 0.3 m/s forward
    data = mujoco.MjData(model)
    data.ctrl[:] = np.tile(volts, robots)
    mujoco.mj_step(model, data, nstep=500)
    initial = physics_state(model, data)
    rows = np.repeat(data.ctrl[None].copy(), round(duration / 0.01), axis=0)
    c = counts(model, initial, rows)
    wall = statistics.median(replay_time(model, initial, rows) for _ in range(repeats))
    us = wall / (len(rows) * CHUNK) / robots * 1e6
    return (f"| prototype {path.name}, impratio {model.opt.impratio:g}, open loop | {robots} | {us:.1f} | "
            f"{c['iters'] / robots:.2f} | {c['ncon'] / robots:.1f} | {c['nefc'] / robots:.1f} | {c['spurious']:.0f} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robots", default="1,3,5,20")
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--before", type=Path)
    parser.add_argument("--prototype", type=Path)
    args = parser.parse_args(argv)
    variants = {name: (ir, "fast") for name, ir in VARIANTS.items()}
    if args.before:
        from formation_mj.robots.types import ROBOT_TYPES

        ROBOT_TYPES["omni"].files["before"] = args.before.resolve()
        variants[args.before.name] = (None, "before")
    print("| scene | robots | us per robot-step | Newton iterations per robot-step | ncon per robot | nefc per robot"
          " | spurious contacts |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for n in (int(x) for x in args.robots.split(",")):
        runs = {name: closed_loop(n, args.duration, ir, fid) for name, (ir, fid) in variants.items()}
        modes = {}
        for name, (model, initial, rows, mean) in runs.items():
            modes[(name, "closed loop")] = (model, initial, rows)
            modes[(name, "open loop")] = (model, initial, np.repeat(mean[None], len(rows), axis=0))
        walls: dict = {key: [] for key in modes}
        for _ in range(args.repeats):  # interleaved
            for key, (model, initial, rows) in modes.items():
                walls[key].append(replay_time(model, initial, rows))
        for (name, mode), (model, initial, rows) in modes.items():
            c = counts(model, initial, rows)
            us = statistics.median(walls[(name, mode)]) / (len(rows) * CHUNK) / n * 1e6
            print(f"| {name} (impratio {model.opt.impratio:g}), {mode} | {n} | {us:.1f} | {c['iters'] / n:.2f} | "
                  f"{c['ncon'] / n:.1f} | {c['nefc'] / n:.1f} | {c['spurious']:.0f} |", flush=True)
        if args.prototype:
            print(prototype_row(args.prototype, n, args.duration, args.repeats), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
