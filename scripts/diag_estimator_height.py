"""Where /odom z drifts, per stance (issue 17; docs/estimator.md, "The lift-off height").

    scripts/diag_estimator_height.py [--profile ideal] [--seed 0] [--gait trot] [--vx 2.0]
        [--seconds 10] [--set NAME=VALUE ...]

Runs the in-process harness as scripts/bench_estimator.py does (stand 1 s, trot at 1 m/s
until 3 s, then the gait at --vx) and prints, from 5 s on, against ground truth: the torso
z error's change split by the number of stance feet; the footholds' error against the true
foot height where the sensor's flag rose; the true foot's height at the end of each contact
and its deepest point, against its height at the touch-down; and per tenth of each stance
the legs' vertical velocity error, the estimate's foot height error (change since the
stance began), the true foot's height change and the kinematic error of the foot height.
"""

from __future__ import annotations

import numpy as np

from bench_estimator import drive, make_harness, parse_args  # scripts/ is on sys.path
from scalf_tools.inprocess import InProcessHarness


def _record(h: InProcessHarness) -> list[dict]:
    """Wrap the harness's estimator: one row of estimate and truth per update."""
    est, rows, update = h.est, [], h.est.update

    def wrapped(t, dt, quat, gyro, acc, q, qd, contact, trust, imu_stamp=None,
                contact_raw4=None):
        fh_before = est._terrain.footholds.copy()
        out = update(t, dt, quat, gyro, acc, q, qd, contact, trust, imu_stamp=imu_stamp,
                     contact_raw4=contact_raw4)
        gt, feet = h.sim.ground_truth(), h.sim.foot_positions()
        rel, vel = est._leg_measurements(np.asarray(q, float), np.asarray(qd, float))
        rows.append(dict(
            t=t, ready=out.ready, ez=out.position[2] - gt.position[2],
            raw=np.array(contact_raw4, bool), stance=out.stance.copy(),
            legvz_err=vel[:, 2] - gt.lin_vel_world[2],
            rel_err=rel[:, 2] - (feet[:, 2] - gt.position[2]),
            foot_ez=est.x[6:].reshape(4, 3)[:, 2] - feet[:, 2], feet_z=feet[:, 2].copy(),
            new_fh=(est._terrain.footholds != fh_before).any(axis=1),
            fh_z=est._terrain.footholds[:, 2].copy()))
        return out

    est.update = wrapped
    return rows


def _report(rows: list[dict]) -> None:
    """Print the split of the drift (see the module docstring)."""
    r = [x for x in rows if x["t"] >= 5.0 and x["ready"]]
    a = {k: np.array([x[k] for x in r]) for k in r[0]}
    t, ez, raw, ftz = a["t"], a["ez"], a["raw"], a["feet_z"]
    dez = np.diff(ez)
    print(f"z error {ez[0]:+.4f} -> {ez[-1]:+.4f} m over {t[-1] - t[0]:.1f} s "
          f"({(ez[-1] - ez[0]) / (t[-1] - t[0]) * 1000:+.2f} mm/s)")
    nst = a["stance"].sum(axis=1)[1:]
    for n in range(5):
        m = nst == n
        if m.any():
            print(f"  {n} stance feet: {m.mean() * 100:5.1f} % of ticks, z error change "
                  f"{dez[m].sum() * 1000:+8.2f} mm")
    fh, contact = [], []
    for i in range(4):
        ups = np.flatnonzero(raw[1:, i] & ~raw[:-1, i]) + 1
        downs = np.flatnonzero(~raw[1:, i] & raw[:-1, i]) + 1
        for k in np.flatnonzero(a["new_fh"][:, i]):
            j = ups[ups <= k]
            if j.size:
                j = j[-1]
                fh.append(a["fh_z"][k, i] - 0.5 * (ftz[j - 1, i] + ftz[j, i]) - ez[j])
        for u in ups:
            d = downs[downs > u]
            if d.size and d[0] - u > 20:
                z0 = 0.5 * (ftz[u - 1, i] + ftz[u, i])
                contact.append((ftz[d[0] - 1, i] - z0, ftz[u:d[0], i].min() - z0))
    if fh:
        print(f"  footholds: {len(fh)}, error minus the torso's at the touch-down: "
              f"{np.mean(fh) * 1000:+.2f} mm")
    if contact:
        c = np.array(contact)
        print(f"  contacts: {len(c)}, true foot height at the last tick minus at the touch-down "
              f"{c[:, 0].mean() * 1000:+.2f} +- {c[:, 0].std() * 1000:.2f} mm, deepest "
              f"{c[:, 1].mean() * 1000:+.2f} mm")
    bins: dict[int, list] = {}
    st = a["stance"]
    for i in range(4):
        k = 0
        while k < len(st):
            if not st[k, i]:
                k += 1
                continue
            j = k
            while j < len(st) and st[j, i]:
                j += 1
            if j - k > 20:
                for m in range(k, j):
                    bins.setdefault(min(int(10 * (m - k) / (j - k)), 9), []).append((
                        a["legvz_err"][m, i], a["foot_ez"][m, i] - a["foot_ez"][k, i],
                        ftz[m, i] - ftz[k, i], a["rel_err"][m, i]))
            k = j
    print("  tenth of stance: legs' vz error [mm/s], estimate's foot z error change, true "
          "foot z change, kinematic foot z error [mm]")
    for ph in sorted(bins):
        b = np.array(bins[ph]) * 1000
        print(f"   {ph}: {b[:, 0].mean():+8.1f}  {b[:, 1].mean():+6.2f}  {b[:, 2].mean():+6.2f}"
              f"  {b[:, 3].mean():+6.2f}")


def main(argv: list[str] | None = None) -> int:
    """Run and print."""
    a = parse_args(argv, __doc__, profile="ideal", seconds=10.0)
    h = make_harness(a)
    rows = _record(h)
    drive(h, a)
    print(f"{a.profile} seed {a.seed} {a.gait} {a.vx} m/s {a.set}:")
    _report(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
