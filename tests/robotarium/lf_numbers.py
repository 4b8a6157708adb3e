"""The numbers of docs/robotarium.md, "What differs": the leader-follower script of lf_script.py on
both plants. Run from the repository root: `python tests/robotarium/lf_numbers.py`."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from lf_script import INITIAL, LOOKAHEAD, N, run, spacing_errors
from rps_style import ahead

from formation_mj.robotarium import Robotarium


def one(plant: str) -> tuple[dict, dict, dict]:
    out = tempfile.mkdtemp()
    r = Robotarium(number_of_robots=N, initial_conditions=INITIAL.copy(), out=out, plant=plant)
    run(r)
    r.close()
    with np.load(f"{out}/robotarium.npz") as f:
        own = dict(f)
    traj = {}
    if plant == "mujoco":
        with np.load(f"{out}/trajectory.npz") as f:
            traj = dict(f)
    return r.errors, own, traj


def main() -> None:
    poses = {}
    for plant in ("nominal", "mujoco"):
        errors, own, traj = one(plant)
        poses[plant] = own["poses"]
        errs = np.array([spacing_errors(ahead(p, LOOKAHEAD)) for p in own["poses"]])
        print(plant, errors)
        for a, b in ((30, 150), (150, 450)):
            print(f"  spacing error, steps {a}-{b}: max {errs[a:b].max() * 100:.2f} cm")
        print(f"  spacing error after the last step: {errs[-1].max():.2g} m")
    k = len(own["poses"])
    vel, rate, applied = traj["vel"][:k], traj["wheel_rate"][:k], own["applied"]
    v0 = vel[:80, 0, 0]
    settle = next(s for s in range(80) if np.all(np.abs(v0[s:] - applied[0, 0, 0]) < 0.02 * applied[0, 0, 0]))
    print(f"leader v after 1 step {v0[1]:.4f}, peak {v0.max():.4f} at step {v0.argmax()}, within 2 % from step {settle}")
    dw = vel[1:, :, 2] - applied[:-1, 1, :]
    print(f"omega at the end of a step - commanded: rms {np.sqrt((dw ** 2).mean()):.3f}, worst {np.abs(dw).max():.2f} rad/s")
    b, rw = 0.055, 0.016
    slip = np.maximum(np.abs(rw * rate[:, :, 0] - (vel[:, :, 0] - b * vel[:, :, 2])),
                      np.abs(rw * rate[:, :, 1] - (vel[:, :, 0] + b * vel[:, :, 2])))
    print(f"wheel slip: max {slip.max() * 1000:.1f} mm/s, median {np.median(slip) * 1000:.1f} mm/s; "
          f"lateral {np.abs(vel[:, :, 1]).max() * 1000:.1f} mm/s")
    print(f"smallest chassis clearance {traj['min_clearance_m'][:k].min() * 100:.1f} cm")
    gap = np.linalg.norm(poses["mujoco"][:, :2] - poses["nominal"][:, :2], axis=1).max(axis=0)
    print("largest distance between the plants' robots [cm]", (gap * 100).round(2))


if __name__ == "__main__":
    main()
