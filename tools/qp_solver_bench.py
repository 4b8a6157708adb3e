"""Speed and robustness of candidate QP solvers on problems shaped like the safety filter's
(docs/safety-filter.md §4): n diff-drive robots with 2 command values each, one barrier row per
pair, a wheel-torque map with two-sided limits and a box on every command; 200 random feasible
problems per size and 50 infeasible ones (two rows that contradict). Needs the candidates:
`pip install daqp quadprog osqp clarabel`. Run: python tools/qp_solver_bench.py"""

import time
from ctypes import c_int

import clarabel
import daqp
import numpy as np
import osqp
import quadprog
import scipy.sparse as sp

rng = np.random.default_rng(0)


def problem(n, infeasible=False):
    p = rng.uniform(-1, 1, (n, 2)) * n * 0.15
    uhat = rng.normal(0, 1, (n, 2))
    rows, b = [], []
    for i in range(n):
        for j in range(i + 1, n):
            d = p[i] - p[j]
            g = np.zeros(2 * n)
            g[2 * i : 2 * i + 2] = 2 * d
            g[2 * j : 2 * j + 2] = -2 * d
            h = d @ d - 0.2**2
            rows.append(g)
            b.append(-3.0 * h - 0.0)
    G = np.array(rows)
    b = np.array(b)
    if infeasible:  # robot 0 must both speed up and slow down: no point satisfies both rows
        g = np.zeros(2 * n)
        g[0] = 1.0
        G = np.vstack([G, g, -g])
        b = np.concatenate([b, [1.0, 1.0]])
    T = rng.normal(0, 1, (2 * n, 2 * n)) * 0.3 + np.eye(2 * n)  # torque map
    return uhat, G, b, T, np.ones(2 * n) * 2.0, np.full(2 * n, 3.0)


def s_daqp(uhat, G, b, T, tl, box):
    n = len(uhat.ravel())
    H = np.eye(n)
    f = -uhat.ravel()
    A = np.vstack([G, T])
    bu = np.concatenate([np.full(len(b), 1e30), tl])
    bl = np.concatenate([b, -tl])
    A = np.vstack([np.eye(n), A])
    bu = np.concatenate([box, bu])
    bl = np.concatenate([-box, bl])
    x, fval, flag, info = daqp.solve(H, f, A, bu, bl, np.zeros(len(bu), dtype=c_int))
    return x, flag == 1


def s_quadprog(uhat, G, b, T, tl, box):
    n = len(uhat.ravel())
    C = np.vstack([G, T, -T, np.eye(n), -np.eye(n)]).T
    bb = np.concatenate([b, -tl, -tl, -box, -box])
    try:
        return quadprog.solve_qp(np.eye(n), uhat.ravel(), C, bb)[0], True
    except ValueError:
        return None, False


def s_osqp(uhat, G, b, T, tl, box):
    n = len(uhat.ravel())
    A = sp.csc_matrix(np.vstack([np.eye(n), G, T]))
    l = np.concatenate([-box, b, -tl])
    u = np.concatenate([box, np.full(len(b), np.inf), tl])
    m = osqp.OSQP()
    m.setup(sp.csc_matrix(np.eye(n)), -uhat.ravel(), A, l, u, verbose=False, eps_abs=1e-9, eps_rel=1e-9, polishing=True)
    r = m.solve()
    return r.x, r.info.status_val == 1


def s_clarabel(uhat, G, b, T, tl, box):
    n = len(uhat.ravel())
    A = sp.csc_matrix(np.vstack([-G, T, -T, np.eye(n), -np.eye(n)]))
    bb = np.concatenate([-b, tl, tl, box, box])
    st = clarabel.DefaultSettings()
    st.verbose = False
    s = clarabel.DefaultSolver(sp.csc_matrix(np.eye(n)), -uhat.ravel(), A, bb, [clarabel.NonnegativeConeT(len(bb))], st).solve()
    return np.array(s.x), str(s.status) == "Solved"


solvers = dict(daqp=s_daqp, quadprog=s_quadprog, osqp=s_osqp, clarabel=s_clarabel)
for n in (5, 10):
    probs = [problem(n) for _ in range(200)]
    bad = [problem(n, True) for _ in range(50)]
    ref = [s_clarabel(*p)[0] for p in probs]
    for name, s in solvers.items():
        t0 = time.perf_counter()
        out = [s(*p) for p in probs]
        dt = (time.perf_counter() - t0) / len(probs)
        ok = sum(o[1] for o in out)
        err = max(np.abs(o[0] - r).max() for o, r in zip(out, ref) if o[1])
        viol = max(max(0, (p[2] - p[1] @ o[0]).max()) for o, p in zip(out, probs) if o[1])
        det = sum(not s(*p)[1] for p in bad)
        rep = all(np.array_equal(s(*p)[0], s(*p)[0]) for p in probs[:20])
        print(
            f"n={n:2d} {name:9s} {dt * 1e6:8.1f} us/solve  solved {ok}/200  max|x-ref| {err:.1e}  max violation {viol:.1e}  infeasible flagged {det}/50  repeatable {rep}"
        )
