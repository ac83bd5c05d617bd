"""QP benchmark: the VMC's ProxSuite force distribution against DAQP and quadprog.

The problems are recorded from the in-process harness (trot 1 m/s, then flying trot 3 m/s)
exactly as the VMC posed them (feet, stance mask, wrench b, touch-down capacity, pyramid
half-widths mu_xy), then solved
in the same run by (a) a fresh `ForceDistributionQP` (the VMC's own code path: warm starts,
cold start on a stance change) and (b) DAQP and (c) quadprog on the same problem data, each
solver call timed alone (problem matrices built beforehand). Run: scripts/bench_qp.py
(needs `pip install daqp==0.11.0 quadprog==0.1.14`, benchmark-only dependencies).
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from scalf_tools.inprocess import InProcessHarness
from scalf_vmc.qp import ForceDistributionQP


def record(seconds_trot: float = 4.0, seconds_fly: float = 4.0) -> list[tuple]:
    """Run the harness and capture every QP the VMC solved."""
    h = InProcessHarness(spawn="stand")
    problems: list[tuple] = []
    solve = h.vmc.qp.solve

    def spy(feet, mask, b, capacity=None, b_static=None, mu_xy=None):
        problems.append((np.array(feet), tuple(bool(m) for m in mask), np.array(b),
                         None if capacity is None else np.array(capacity),
                         None if mu_xy is None else (float(mu_xy[0]), float(mu_xy[1]))))
        return solve(feet, mask, b, capacity, b_static, mu_xy=mu_xy)
    h.vmc.qp.solve = spy
    h.run(1.0)
    h.request, h.cmd_vel = "trot", (1.0, 0.0, 0.0)
    h.run(seconds_trot)
    h.request = "flying_trot"
    h.run(1.0)
    h.cmd_vel = (3.0, 0.0, 0.0)
    h.run(seconds_fly)
    return [p for p in problems if any(p[1])], h.vmc.qp.params


def dense_problem(params, feet, mask, b, capacity, mu_xy=None):
    """H, f and the constraints of eq. 11 in newtons (0.5 x'Hx + f'x form); mu_xy: the
    pyramid half-widths of this solve (the VMC's terrain frame), default mu on both axes."""
    legs = [i for i in range(4) if mask[i]]
    n = len(legs)
    a = np.zeros((6, 3 * n))
    for j, leg in enumerate(legs):
        a[0:3, 3 * j:3 * j + 3] = np.eye(3)
        px, py, pz = feet[leg]
        a[3:6, 3 * j:3 * j + 3] = [[0, -pz, py], [pz, 0, -px], [-py, px, 0]]
    s = np.diag(params.s_diag)
    w = np.diag(np.tile(params.w_diag, n))
    h = 2.0 * (a.T @ s @ a + w)
    f = -2.0 * a.T @ s @ b
    mus = (params.mu, params.mu) if mu_xy is None else mu_xy
    rows, lo, hi = [], [], []
    for j, leg in enumerate(legs):
        c = 1.0 if capacity is None else min(1.0, max(0.0, float(capacity[leg])))
        for ax in (0, 1):
            for sgn in (1.0, -1.0):
                r = np.zeros(3 * n)
                r[3 * j + ax], r[3 * j + 2] = sgn, -mus[ax]
                rows.append(r)
                lo.append(-1e30)
                hi.append(0.0)
        r = np.zeros(3 * n)
        r[3 * j + 2] = 1.0
        rows.append(r)
        lo.append(params.f_min)
        hi.append(params.f_min + c * (params.f_max - params.f_min))
    return h, f, np.array(rows), np.array(lo), np.array(hi)


def stats(us: list[float]) -> dict[str, float]:
    """Median and p99 [us]."""
    a = np.asarray(us)
    return {"median_us": float(np.median(a)), "p99_us": float(np.percentile(a, 99)),
            "n": int(a.size)}


def main() -> int:
    """Record, solve with the three solvers, print a table and write JSON to argv[1]."""
    problems, params = record()
    ours = ForceDistributionQP(params)
    t_prox, t_prox_call, x_prox = [], [], []
    for feet, mask, b, cap, mu_xy in problems:
        rep = ours.solve(feet, mask, b, cap, mu_xy=mu_xy)
        t_prox.append(rep.solve_time_us)
        t_prox_call.append(rep.total_time_us)
        x_prox.append(rep.forces[list(mask)].ravel().copy())
    dense = [dense_problem(params, *p) for p in problems]
    out = {"problems": len(problems), "proxsuite_solve": stats(t_prox),
           "proxsuite_vmc_call": stats(t_prox_call)}
    try:
        import daqp
        t, err = [], []
        for (h, f, a, lo, hi), xp in zip(dense, x_prox):
            t0 = time.perf_counter_ns()
            x, _, flag, _ = daqp.solve(h, f, a, hi, lo)
            t.append((time.perf_counter_ns() - t0) * 1e-3)
            if flag == 1:
                err.append(float(np.abs(np.asarray(x) - xp).max()))
        out["daqp_solve"] = stats(t)
        out["daqp_max_force_difference_N"] = max(err) if err else None
    except ImportError:
        out["daqp_solve"] = "not installed (pip install daqp==0.11.0)"
    try:
        import quadprog
        t, err, failed = [], [], 0
        for (h, f, a, lo, hi), xp in zip(dense, x_prox):
            c = np.vstack([-a[np.isfinite(hi)], a[lo > -1e29]]).T
            bb = np.concatenate([-hi[np.isfinite(hi)], lo[lo > -1e29]])
            t0 = time.perf_counter_ns()
            try:
                x = quadprog.solve_qp(h, -f, c, bb, 0)[0]
            except ValueError:  # f_min = f_max at the start of a touch-down ramp
                failed += 1
                continue
            t.append((time.perf_counter_ns() - t0) * 1e-3)
            err.append(float(np.abs(x - xp).max()))
        out["quadprog_solve"] = stats(t)
        out["quadprog_failed"] = failed
        out["quadprog_max_force_difference_N"] = max(err)
    except ImportError:
        out["quadprog_solve"] = "not installed (pip install quadprog==0.1.14)"
    print(f"QP benchmark on {len(problems)} recorded VMC problems (trot 1 m/s + flying trot "
          "3 m/s, 2 or 4 stance feet)")
    print(f"{'solver':<34}{'median [us]':>12}{'p99 [us]':>12}")
    for key in ("proxsuite_solve", "proxsuite_vmc_call", "daqp_solve", "quadprog_solve"):
        v = out[key]
        if isinstance(v, dict):
            print(f"{key:<34}{v['median_us']:>12.1f}{v['p99_us']:>12.1f}")
        else:
            print(f"{key:<34}{v}")
    for key in ("daqp_max_force_difference_N", "quadprog_max_force_difference_N"):
        if key in out:
            print(f"{key}: {out[key]}")
    if len(sys.argv) > 1:
        with open(sys.argv[1], "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
