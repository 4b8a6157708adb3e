"""Print the markdown tables of docs/physics-results.md (about 20 min on one core); `issue6`: those of §4.6.

    python tools/physics_tables.py [issue6]
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from formation_mj.control.base import Command
from formation_mj.control.ndob import SEED002_GAIN
from formation_mj.robots.drive import Drive
from formation_mj.runner import run
from formation_mj.scenario.schema import load_scenario

# The scenario helpers are the acceptance tests' own (tests/physics/test_laws_mujoco.py), so the tables measure what they test.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests/physics"))
from test_laws_mujoco import (
    OLD_DRIVE,
    PATHS,
    SCENARIOS,
    TASK1_LAWS,
    TRACKERS,
    _single,
    centre_distance,
    follower_summary,
    ndob_estimate_error_rms,
    task1,
    tracker_error,
    with_drive,
)


# -- the tables of docs/physics-results.md --------------------------------------------------------
def _fmt(x: float) -> str:
    return f"{1000 * x:.1f}"


def grip_limit(radius: float = 0.25, ramp: float = 0.2) -> float:  # pragma: no cover - a report
    """Commanded lateral acceleration v^2 / radius [m/s^2] at which the seed002 robot, driven by
    velocity commands up a slow speed ramp on a circle, breaks away: lateral speed beyond 0.1 m/s
    (the creep of a gripping tyre stays below 0.04 m/s up to 4 m/s^2)."""
    plant, p = _single("seed002", 0.001)
    drive = Drive(p, control_period=0.001)
    for k in range(int(10 / 0.001)):
        v = ramp * k * 0.001
        s = plant.states()[0]
        if abs(s.w) > 0.1:
            return v**2 / radius
        plant.apply_voltages(0, drive.voltages(drive.torques(Command("velocity", np.array([v, v / radius])), s),
                                               s.wheel_rates))
        plant.advance(0.001)
    return float("nan")


def realised_accelerations(drive: dict[str, Any] | None) -> tuple[float, float]:  # pragma: no cover - a report
    """Task 1 follower 3 (NDOB-SMC corrected), first 8 s: RMS of (realised - commanded) (a, beta),
    averaged over 20 ms windows."""
    res = run(task1("ndob_smc", {"surface": "corrected"}, robots=("leader", "f3"), drive=drive), plant="mujoco",
              duration=8.0)
    tr = res.trajectory
    acc = np.diff(tr["vel"][:, 1][:, [0, 2]], axis=0) / 0.001
    err = (acc - tr["command"][:-1, 1, :2])[: 8000].reshape(-1, 20, 2).mean(axis=1)
    return tuple(np.sqrt(np.mean(err**2, axis=0)).tolist())


def creep_bias(law: str, gains: dict[str, Any]) -> None:  # pragma: no cover - a report
    """Steady state of task 1 (15-20 s): the law's model of (l_dot, psi_dot) against the true rates, and
    the error the surface J e + K e_dot = 0 then predicts, e = -(K/J) e_dot_model."""
    from formation_mj.control.geometry import l_psi, l_psi_rates

    res = run(task1(law, gains), plant="mujoco")
    tr = res.trajectory
    d = res.params[1].lookahead
    for i in (1, 2):
        rows = []
        for k in range(15000, 19990, 10):
            a, b = (l_psi(tr["pose"][kk, 0], tr["pose"][kk, i], d) for kk in (k - 5, k + 5))
            lp = l_psi(tr["pose"][k, 0], tr["pose"][k, i], d)
            model = l_psi_rates(lp, tr["vel"][k, 0, 0], tr["vel"][k, 0, 2], tr["vel"][k, i, 0], tr["vel"][k, i, 2], d)
            rows.append([(b.l - a.l) / 0.01, float(np.angle(np.exp(1j * (b.psi - a.psi)))) / 0.01, *model,
                         tr["distance_error"][k, i], tr["bearing_error"][k, i], tr["vel"][k, i, 1], tr["vel"][k, 0, 1]])
        r = np.mean(rows, axis=0) * 1000
        print(f"| {law} | f{i + 1} | {r[0]:.2f}, {r[1]:.2f} | {r[2]:.2f}, {r[3]:.2f} | {-1.5 * r[2]:.2f}, {-1.5 * r[3]:.2f} | "
              f"{r[4]:.2f}, {r[5]:.2f} | {r[6]:.1f} / {r[7]:.1f} |")


def seed001_rows() -> None:  # pragma: no cover - a report
    path = SCENARIOS / "seed001_two_robot_smc.toml"
    cases = [("nominal, 30 s", "nominal", None, None, None), ("MuJoCo new drive, 30 s", "mujoco", None, None, None),
             ("MuJoCo old drive, 30 s", "mujoco", None, None, OLD_DRIVE),
             ("MuJoCo new drive, 60 s", "mujoco", 60.0, None, None),
             ("nominal, motor caps as limits (a 3.82, beta 38.7), 30 s", "nominal", None,
              {"a_max": 3.817, "beta_max": 38.74}, None)]
    print("| run | final mm | s(0) | s(2 s) | s slope 6-16 s | first abs(s) < 0.01 [s] | max command (a, beta) | motor sat |")
    print("|---|---|---|---|---|---|---|---|")
    for label, plant, duration, limits, drive in cases:
        sc = load_scenario(path)
        if limits:
            sc = replace(sc, robots=(sc.robots[0], replace(sc.robots[1], limits=replace(sc.robots[1].limits, **limits))))
        if drive:
            sc = with_drive(sc, drive)
        tr = run(sc, plant=plant, duration=duration).trajectory
        t, s = tr["t"], np.stack([tr["diag/f1/s1"], tr["diag/f1/s2"]], axis=1)
        k2, k6, k16 = (round(x / 0.001) for x in (2.0, 6.0, 16.0))
        reach = [f"{t[np.argmax(np.abs(s[:, j]) < 0.01)]:.1f}" if np.any(np.abs(s[:, j]) < 0.01) else "-" for j in (0, 1)]
        slope = (s[k16] - s[k6]) / 10.0
        print(f"| {label} | {_fmt(tr['position_error'][-1, 1])} | {s[0, 0]:.1f}, {s[0, 1]:.1f} | "
              f"{s[k2, 0]:.1f}, {s[k2, 1]:.1f} | "
              f"{slope[0]:.2f}, {slope[1]:.2f} | {reach[0]}, {reach[1]} | "
              f"{np.nanmax(np.abs(tr['command'][:, 1, 0])):.1f}, {np.nanmax(np.abs(tr['command'][:, 1, 1])):.0f} | "
              f"{np.mean(tr['motor_saturated'][:, 1]):.1%} |", flush=True)


def lateral_demand() -> None:  # pragma: no cover - a report
    """Task 1's first 8 s on the nominal plant: peak centripetal demand |u w| of f2 / f3 and time above the grip."""
    for law, gains in TASK1_LAWS:
        tr = run(task1(law, gains), plant="nominal", duration=8.0).trajectory
        u, w = tr["vel"][:, 1:, 0], tr["vel"][:, 1:, 2]
        lat = np.abs(u * w)
        print(f"| {law} {gains or ''} | {lat.max(0)[0]:.1f} / {lat.max(0)[1]:.1f} | "
              f"{(lat > 4.6).sum(0)[0] * 0.001:.2f} / {(lat > 4.6).sum(0)[1] * 0.001:.2f} s | "
              f"{np.abs(u).max(0)[0]:.1f} / {np.abs(u).max(0)[1]:.1f} | {np.abs(w).max(0)[0]:.1f} / {np.abs(w).max(0)[1]:.1f} |")


def start_sensitivity() -> None:  # pragma: no cover - a report
    """Task 1 (nominal conditions) with both followers' start headings shifted by +-0.02 rad."""
    cases = [(law, gains, None, "new") for law, gains in TASK1_LAWS]
    cases += [(law, gains, OLD_DRIVE, "old") for law, gains in TASK1_LAWS[1:4:2]]
    for law, gains, drive, label in cases:
        row = []
        for dth in (-0.02, 0.02):
            sc = task1(law, gains, drive=drive)
            sc = replace(sc, robots=tuple(replace(r, pose=(*r.pose[:2], r.pose[2] + dth)) if r.follows else r
                                          for r in sc.robots))
            f = follower_summary(run(sc, plant="mujoco"))
            row.append(f"{_fmt(f['f2']['final'])} / {_fmt(f['f3']['final'])}, "
                       f"RMS {_fmt(f['f2']['rms'])} / {_fmt(f['f3']['rms'])}")
        print(f"| {law} {gains or ''} | {label} | {row[0]} | {row[1]} |", flush=True)


def gao_fast_reaching() -> None:  # pragma: no cover - a report
    """gao_smc on task 1 with f1 = f2 = 5 (ten times the printed reaching rate)."""
    for plant in ("nominal", "mujoco"):
        f = follower_summary(run(task1("gao_smc", {"f1": 5.0, "f2": 5.0}), plant=plant))
        print(f"| gao_smc f = 5 | {plant} | {_fmt(f['f2']['final'])} / {_fmt(f['f3']['final'])} | "
              f"{f['f2']['input_sat']:.0%} / {f['f3']['input_sat']:.0%} |", flush=True)


ISSUE6_CANDIDATES: list[tuple[str, dict[str, Any], dict[str, Any] | None]] = [
    ("corrected", {"surface": "corrected"}, None),
    ("paper", {"surface": "paper"}, None),
    ("corrected, boundary layer 0.01", {"surface": "corrected", "boundary_layer": 0.01}, None),
    ("corrected, boundary layer 0.1", {"surface": "corrected", "boundary_layer": 0.1}, None),
    ("corrected, 3 L", {"surface": "corrected", "L": (3 * np.array(SEED002_GAIN)).tolist()}, None),
    ("paper, 3 L", {"surface": "paper", "L": (3 * np.array(SEED002_GAIN)).tolist()}, None),
    ("corrected, drive acceleration = track", {"surface": "corrected"}, {"acceleration": "track"}),
]


def issue6_candidates(seeds: tuple[int, ...] = (0, 1, 2, 3, 4)) -> None:  # pragma: no cover - a report
    """Task 1 as shipped with ndob_smc: the candidates of docs/physics-results.md §4.6 over uncertainty draws
    `seeds` (about 8 min on one core), after the closest f2-f3 approach of every seed 002 law on the nominal
    plant (with and without the printed input limits)."""
    print("| law | nominal plant, printed limits: min f2-f3 centre distance mm (at s) | without input limits |")
    print("|---|---|---|")
    for law, gains in TASK1_LAWS:
        row = []
        for limited in (True, False):
            sc = task1(law, gains, nominal_conditions=False)
            if not limited:
                sc = replace(sc, robots=tuple(replace(r, limits=replace(r.limits, a_max=1e6, beta_max=1e6))
                                              for r in sc.robots))
            tr = run(sc, plant="nominal").trajectory
            dist = centre_distance(tr, "f2", "f3")
            row.append(f"{_fmt(dist.min())} ({tr['t'][dist.argmin()]:.2f})")
        print(f"| {law} {gains or ''} | {row[0]} | {row[1]} |", flush=True)
    print(f"\n| candidate | RMS 10-20 s f2 / f3 mm, seeds {', '.join(map(str, seeds))} | contact steps (window s) | "
          "input sat f2 / f3 | motor sat f2 / f3 | d_hat - d RMS 10-20 s (l, psi), seed 0 |")
    print("|---|---|---|---|---|---|")
    for label, gains, drive in ISSUE6_CANDIDATES:
        rms, contacts, sat, mot, dd = [], [], [], [], ""
        for seed in seeds:
            res = run(task1("ndob_smc", gains, nominal_conditions=False, drive=drive), plant="mujoco", seed=seed)
            s, tr = follower_summary(res), res.trajectory
            touching = tr["robot_contacts"] > 0
            rms.append(f"{_fmt(s['f2']['rms'])}/{_fmt(s['f3']['rms'])}")
            window = f" ({tr['t'][touching].min():.1f}-{tr['t'][touching].max():.1f})" if touching.any() else ""
            contacts.append(f"{int(touching.sum())}{window}")
            sat.append((s["f2"]["input_sat"], s["f3"]["input_sat"]))
            mot.append((s["f2"]["motor_sat"], s["f3"]["motor_sat"]))
            if not dd:
                dd = "; ".join(f"{f} {a:.3f}, {b:.2f}" for f, (a, b) in ndob_estimate_error_rms(res).items())
        sat_m, mot_m = np.mean(sat, axis=0), np.max(mot, axis=0)
        print(f"| {label} | {'; '.join(rms)} | {'; '.join(contacts)} | {sat_m[0]:.0%} / {sat_m[1]:.0%} (mean) | "
              f"{mot_m[0]:.1%} / {mot_m[1]:.1%} (max) | {dd} |", flush=True)


def print_tables() -> None:  # pragma: no cover - a report, run by hand
    """Markdown tables of docs/physics-results.md (about 20 min on one core)."""
    print(f"grip limit of the seed002 robot: v^2/R at breakaway {grip_limit(0.25):.2f} (R = 0.25 m), "
          f"{grip_limit(0.5):.2f} m/s^2 (R = 0.5 m)")
    lateral_demand()
    start_sensitivity()
    gao_fast_reaching()
    for label, drive in (("old drive", OLD_DRIVE), ("direct, no traction control", {"k_slip": 0.0}), ("new drive", None)):
        a, b = realised_accelerations(drive)
        print(f"| {label} | {a:.2f} | {b:.1f} |", flush=True)
    print("\n| law | follower | true (l_dot, psi_dot) mm/s, mrad/s | model | -(K/J) model | "
          "measured (e_l, e_psi) mm, mrad | w follower / leader mm/s |")
    print("|---|---|---|---|---|---|---|")
    for law, gains in (("ndob_smc", {"surface": "corrected"}), ("sole_smc", {})):
        creep_bias(law, gains)
    print()
    seed001_rows()
    configs = [*TASK1_LAWS, ("defoort_2smc", {"variant": "literal"}), ("gao_smc", {})]
    for cond in (True, False):
        print(f"\n### task 1, {'nominal conditions' if cond else 'as shipped (uncertainty + disturbances)'}\n")
        print("| law | plant / drive | final f2 / f3 mm | RMS 10-20 s f2 / f3 mm | input sat f2 / f3 | "
              "motor sat f2 / f3 | contacts |")
        print("|---|---|---|---|---|---|---|")
        for law, gains in configs:
            name = law + (f" ({', '.join(map(str, gains.values()))})" if gains else "")
            runs = [("nominal", "nominal", None), ("mujoco", "MuJoCo, new drive", None)]
            if cond:
                runs.append(("mujoco", "MuJoCo, old drive", OLD_DRIVE))
            for plant, label, drive in runs:
                res = run(task1(law, gains, nominal_conditions=cond, drive=drive), plant=plant)
                s = follower_summary(res)
                print(f"| {name} | {label} | {_fmt(s['f2']['final'])} / {_fmt(s['f3']['final'])} | "
                      f"{_fmt(s['f2']['rms'])} / {_fmt(s['f3']['rms'])} | "
                      f"{s['f2']['input_sat']:.0%} / {s['f3']['input_sat']:.0%} | "
                      f"{s['f2']['motor_sat']:.0%} / {s['f3']['motor_sat']:.0%} | {s['contacts']['fraction']:.0%} |", flush=True)
    print("\n### seed 004 trackers, 40 s, RMS / max outside the stop windows from 2 s [mm]\n")
    print("| law | path | nominal RMS / max | MuJoCo RMS / max | MuJoCo max incl. windows | motor sat |")
    print("|---|---|---|---|---|---|")
    for path in PATHS:
        for law in TRACKERS:
            n, m = tracker_error(law, path, "nominal", 40.0), tracker_error(law, path, "mujoco", 40.0)
            print(f"| {law} | {path} | {_fmt(n['rms'])} / {_fmt(n['max'])} | {_fmt(m['rms'])} / {_fmt(m['max'])} | "
                  f"{_fmt(m['max_all'])} | {m['motor_sat']:.1%} |", flush=True)


if __name__ == "__main__":  # pragma: no cover
    import sys

    issue6_candidates() if sys.argv[1:] == ["issue6"] else print_tables()
