"""Unit tests of scalf_vmc.qp: the eq. 11 force-distribution QP (ProxSuite)."""
from __future__ import annotations

import itertools
import time

import numpy as np
import pytest

from scalf_vmc import qp as qp_mod
from scalf_vmc.qp import ForceDistributionQP, QpParams, gravity_compensation

MASS, G = 300.0, 9.81
# Home stance feet relative to B (robot.yaml: hips +-0.55, +-0.30, -0.06; foot at
# (0, +-L0, -0.71) in the leg frame).
HOME_FEET = np.array([
    [0.55, -0.345, -0.77],
    [0.55, 0.345, -0.77],
    [-0.55, -0.345, -0.77],
    [-0.55, 0.345, -0.77],
])
MASKS = [m for m in itertools.product((False, True), repeat=4) if any(m)]


def build_a(feet: np.ndarray, mask) -> np.ndarray:
    """Reference A of eq. 7-9 (6 x 3n) built independently of the solver."""
    cols = []
    for i in range(4):
        if mask[i]:
            px, py, pz = feet[i]
            skew = np.array([[0.0, -pz, py], [pz, 0.0, -px], [-py, px, 0.0]])
            cols.append(np.vstack([np.eye(3), skew]))
    return np.hstack(cols)


def stacked(forces: np.ndarray, mask) -> np.ndarray:
    return np.concatenate([forces[i] for i in range(4) if mask[i]])


def random_problem(rng: np.random.Generator):
    feet = HOME_FEET + rng.uniform(-0.15, 0.15, size=(4, 3))
    mask = MASKS[rng.integers(len(MASKS))]
    b = gravity_compensation(MASS, G, 0.0, 0.0) + rng.normal(size=6) * [
        1500.0, 1500.0, 1500.0, 600.0, 600.0, 400.0]
    return feet, mask, b


def test_gravity_compensation_signs() -> None:
    """Feet must push up by m g; in the body frame of a nose-down pitched torso (REP-103
    pitch > 0) gravity has a +x component, so the feet must add -m g sin(pitch) in x."""
    np.testing.assert_allclose(gravity_compensation(MASS, G, 0.2, 0.3, "yaw"),
                               [0, 0, MASS * G, 0, 0, 0])
    roll, pitch = 0.1, 0.2
    bb = gravity_compensation(MASS, G, roll, pitch, "body")
    # Independent: rotate world gravity into the body with R = Rz Ry Rx.
    ca, sa, cb, sb = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    gravity_body = (ry @ rx).T @ np.array([0.0, 0.0, -MASS * G])
    np.testing.assert_allclose(bb[:3], -gravity_body, atol=1e-9)
    assert bb[0] < 0.0
    np.testing.assert_allclose(bb[3:], 0.0)


def test_random_problems_satisfy_cone_and_bounds() -> None:
    """On random geometries / wrenches / stance sets the solution is solved and lies in the
    pyramid and the f_z bounds; swing feet get zero force. The wrenches are large enough
    that the constraints are active in many of the problems (checked), so the test would
    catch a solver that ignored them."""
    params = QpParams()
    solver = ForceDistributionQP(params)
    rng = np.random.default_rng(42)
    tol = 1e-3  # [N]; eps_abs = 1e-6 kN
    n_active = 0
    for _ in range(300):
        feet, mask, b = random_problem(rng)
        rep = solver.solve(feet, mask, b)
        assert rep.status == "solved", rep.solver_status
        f = rep.forces
        for i in range(4):
            if not mask[i]:
                np.testing.assert_array_equal(f[i], 0.0)
                continue
            fx, fy, fz = f[i]
            assert abs(fx) <= params.mu * fz + tol
            assert abs(fy) <= params.mu * fz + tol
            assert params.f_min - tol <= fz <= params.f_max + tol
        # Would the unconstrained weighted least squares have left the feasible set?
        a = build_a(feet, mask)
        s = np.diag(params.s_diag)
        w = np.diag(np.tile(params.w_diag, sum(mask)))
        x_ls = np.linalg.solve(a.T @ s @ a + w, a.T @ s @ b).reshape(-1, 3)
        if np.any(np.abs(x_ls[:, :2]).max(axis=1) > params.mu * x_ls[:, 2]) or np.any(
                x_ls[:, 2] < params.f_min):
            n_active += 1
    assert n_active >= 30, f"only {n_active} problems had active constraints"
    assert solver.fallback_count == 0


@pytest.mark.parametrize("mask", [(True, True, True, True), (False, True, True, False),
                                  (True, False, False, True), (True, True, True, False),
                                  (False, False, True, False)])
def test_inactive_cone_matches_weighted_least_squares(mask) -> None:
    """With no constraint active the QP optimum is x = (A^T S A + W)^-1 A^T S b."""
    params = QpParams()
    solver = ForceDistributionQP(params)
    rng = np.random.default_rng(7)
    n = sum(mask)
    checked = 0
    for _ in range(20):
        feet = HOME_FEET + rng.uniform(-0.05, 0.05, size=(4, 3))
        b = gravity_compensation(MASS, G, 0.0, 0.0) + rng.normal(size=6) * [
            60.0, 60.0, 300.0, 20.0, 20.0, 20.0]
        a = build_a(feet, mask)
        s = np.diag(params.s_diag)
        w = np.diag(np.tile(params.w_diag, n))
        x_ls = np.linalg.solve(a.T @ s @ a + w, a.T @ s @ b)
        f_ls = x_ls.reshape(-1, 3)
        margin = params.mu * f_ls[:, 2] - np.abs(f_ls[:, :2]).max(axis=1)
        if np.any(margin < 1.0) or np.any(f_ls[:, 2] < params.f_min + 1.0) or np.any(
                f_ls[:, 2] > params.f_max - 1.0):
            continue  # a constraint would be active: not this test's case
        rep = solver.solve(feet, mask, b)
        assert rep.status == "solved"
        np.testing.assert_allclose(stacked(rep.forces, mask), x_ls, atol=2e-3)
        r = a @ x_ls - b
        assert rep.residual == pytest.approx(float(np.linalg.norm(r)), abs=1e-2)
        checked += 1
    assert checked >= 10


def test_home_stance_static_equilibrium() -> None:
    """4 feet, zero virtual wrench, gravity compensation only: sum f = m g up and
    sum p x f = 0 about the COM (up to the W regularisation shrink, 1.25e-4 m g here)."""
    solver = ForceDistributionQP()
    b = gravity_compensation(MASS, G, 0.0, 0.0)
    rep = solver.solve(HOME_FEET, (True,) * 4, b)
    assert rep.status == "solved"
    f = rep.forces
    total = f.sum(axis=0)
    np.testing.assert_allclose(total[:2], 0.0, atol=1e-3)
    assert total[2] == pytest.approx(MASS * G, abs=1.0)  # shrink ~0.37 N
    torque = np.cross(HOME_FEET, f).sum(axis=0)
    np.testing.assert_allclose(torque, 0.0, atol=1e-2)
    np.testing.assert_allclose(f[:, 2], MASS * G / 4, rtol=1e-3)


def test_injected_failure_takes_fallback_and_counts() -> None:
    """An injected failure reuses the previous solution (same stance set); with a new
    stance set it takes the static pinv split clipped into the cone."""
    params = QpParams()
    solver = ForceDistributionQP(params)
    b = gravity_compensation(MASS, G, 0.0, 0.0) + np.array([200.0, 0, 0, 0, 100.0, 0])
    good = solver.solve(HOME_FEET, (True,) * 4, b).forces.copy()
    solver.fail_next()
    rep = solver.solve(HOME_FEET, (True,) * 4, b + 50.0)
    assert rep.status == "fallback_previous" and rep.solver_status == "injected"
    assert rep.fallback_count == solver.fallback_count == 1
    np.testing.assert_array_equal(rep.forces, good)

    mask = (False, True, True, False)
    solver.fail_next()
    b_big = b + np.array([5000.0, 0, 0, 0, 0, 0])  # pinv alone would leave the cone
    rep = solver.solve(HOME_FEET, mask, b_big)
    assert rep.status == "fallback_static"
    assert solver.fallback_count == 2
    f = rep.forces
    np.testing.assert_array_equal(f[[0, 3]], 0.0)
    for i in (1, 2):
        assert abs(f[i, 0]) <= params.mu * f[i, 2] + 1e-9
        assert abs(f[i, 1]) <= params.mu * f[i, 2] + 1e-9
        assert params.f_min <= f[i, 2] <= params.f_max
    assert f[1, 0] == pytest.approx(params.mu * f[1, 2])  # clipped
    # Next tick the solver is used again and succeeds.
    assert solver.solve(HOME_FEET, mask, b).status == "solved"
    assert solver.fallback_count == 2


def test_real_solver_failure_and_non_finite_input() -> None:
    """A solver that stops at max_iter reports it and falls back; NaN input never reaches
    the solver and takes the fallback too."""
    solver = ForceDistributionQP(QpParams(max_iter=1))
    b = gravity_compensation(MASS, G, 0.0, 0.0) + np.array([2000.0, 1500.0, 0, 500, 0, 0])
    rep = solver.solve(HOME_FEET, (True,) * 4, b)
    assert rep.solver_status == "PROXQP_MAX_ITER_REACHED"
    assert rep.status == "fallback_static" and solver.fallback_count == 1
    assert np.all(np.isfinite(rep.forces))
    rep = solver.solve(HOME_FEET, (True,) * 4, b)
    assert rep.status == "fallback_static" and solver.fallback_count == 2

    ok = ForceDistributionQP()
    ok.solve(HOME_FEET, (True,) * 4, gravity_compensation(MASS, G, 0.0, 0.0))
    bad = np.full(6, np.nan)
    rep = ok.solve(HOME_FEET, (True,) * 4, bad,
                   b_static=gravity_compensation(MASS, G, 0.0, 0.0))
    assert rep.solver_status == "non_finite_input"
    assert rep.status == "fallback_previous" and ok.fallback_count == 1
    assert np.all(np.isfinite(rep.forces))


def test_fallback_previous_expires() -> None:
    """The previous solution is reused only fallback_hold_ticks times."""
    solver = ForceDistributionQP(QpParams(fallback_hold_ticks=2))
    b = gravity_compensation(MASS, G, 0.0, 0.0)
    solver.solve(HOME_FEET, (True,) * 4, b)
    solver.fail_next(3)
    st = [solver.solve(HOME_FEET, (True,) * 4, b).status for _ in range(3)]
    assert st == ["fallback_previous", "fallback_previous", "fallback_static"]
    assert solver.fallback_count == 3


def test_capacity_limits_fz_and_warm_start_follows_bound_changes() -> None:
    """capacity c scales the foot's f_z range to f_min + c (f_max - f_min). Warm-started
    solves must follow a change of the bound alone, both ways (a stale active multiplier
    must not freeze the old solution)."""
    params = QpParams()
    solver = ForceDistributionQP(params)
    b = gravity_compensation(MASS, G, 0.0, 0.0)
    full = np.ones(4)
    cap = np.array([1.0, 1.0, 1.0, 0.05])
    bound = params.f_min + 0.05 * (params.f_max - params.f_min)
    assert bound < MASS * G / 4  # the bound is active
    for c in (full, cap, cap, full, cap, full):
        rep = solver.solve(HOME_FEET, (True,) * 4, b, capacity=c)
        assert rep.status == "solved"
        if c is cap:
            assert rep.forces[3, 2] == pytest.approx(bound, abs=1e-2)
        else:
            np.testing.assert_allclose(rep.forces[:, 2], MASS * G / 4, rtol=1e-3)
        assert rep.forces.sum(axis=0)[2] == pytest.approx(MASS * G, rel=1e-3)


def test_bounds_reach_proxsuite_after_skipped_solves() -> None:
    """u goes to ProxSuite only when a bound moved (update without u otherwise): a bound
    change on a tick whose solve is skipped (injected failure, non-finite input) still
    reaches the solver on the next tick, and capacity=None restores the full range."""
    params = QpParams()
    solver = ForceDistributionQP(params)
    b = gravity_compensation(MASS, G, 0.0, 0.0)
    cap = np.array([1.0, 1.0, 1.0, 0.05])
    bound = params.f_min + 0.05 * (params.f_max - params.f_min)
    assert solver.solve(HOME_FEET, (True,) * 4, b).status == "solved"
    solver.fail_next()
    assert solver.solve(HOME_FEET, (True,) * 4, b, capacity=cap).status != "solved"
    rep = solver.solve(HOME_FEET, (True,) * 4, b, capacity=cap)
    assert rep.status == "solved"
    assert rep.forces[3, 2] == pytest.approx(bound, abs=1e-2)
    bad = b.copy()
    bad[0] = np.nan
    rep = solver.solve(HOME_FEET, (True,) * 4, bad)  # capacity None: full range
    assert rep.solver_status == "non_finite_input"
    rep = solver.solve(HOME_FEET, (True,) * 4, b)
    assert rep.status == "solved"
    np.testing.assert_allclose(rep.forces[:, 2], MASS * G / 4, rtol=1e-3)
    rep = solver.solve(HOME_FEET, (True,) * 4, b, capacity=cap)
    assert rep.forces[3, 2] == pytest.approx(bound, abs=1e-2)
    rep = solver.solve(HOME_FEET, (True,) * 4, b)
    np.testing.assert_allclose(rep.forces[:, 2], MASS * G / 4, rtol=1e-3)


def test_forces_are_the_solver_result() -> None:
    """The returned forces are ProxSuite's current result (read through views cached at
    construction) times force_scale, in the stance legs' slots."""
    solver = ForceDistributionQP()
    rng = np.random.default_rng(5)
    for _ in range(40):
        feet, mask, b = random_problem(rng)
        retries = solver.cold_retries
        rep = solver.solve(feet, mask, b)
        assert rep.status == "solved"
        qp = solver.qp_object(mask)
        np.testing.assert_array_equal(stacked(rep.forces, mask),
                                      np.asarray(qp.results.x) * solver.params.force_scale)
        if solver.cold_retries == retries:  # else the sum of both solves
            assert rep.iterations == qp.results.info.iter
        np.testing.assert_array_equal(rep.forces[[not m for m in mask]], 0.0)


def _stress_sequence(seed: int, segments: int):
    """Stance sets switching at random, touch-down capacity ramps 0 -> 1, wrenches drifting
    towards large random targets (cone and bounds active): warm starts across big jumps."""
    rng = np.random.default_rng(seed)
    feet = HOME_FEET.copy()
    base = gravity_compensation(MASS, G, 0.0, 0.0)
    b = base.copy()
    for _ in range(segments):
        mask = MASKS[rng.integers(len(MASKS))]
        cap = np.ones(4)
        ramp = rng.random() < 0.6
        if ramp:
            cap[np.array(mask)] = 0.0
        target = base + rng.normal(size=6) * [1500.0, 1500.0, 1500.0, 600.0, 600.0, 400.0]
        for _ in range(int(rng.integers(20, 60))):
            feet = np.clip(feet + rng.normal(size=(4, 3)) * 2e-3, HOME_FEET - 0.15,
                           HOME_FEET + 0.15)
            b = b + 0.1 * (target - b) + rng.normal(size=6) * 20.0
            if ramp:
                cap = np.minimum(1.0, cap + 0.1)
            yield feet.copy(), mask, b.copy(), cap.copy()


def _reference(params: QpParams, feet, mask, b, cap) -> np.ndarray:
    """The same QP solved by a fresh ProxSuite object, cold, to 1e-9 kN [N]."""
    legs = [i for i in range(4) if mask[i]]
    a = build_a(feet, mask)
    n = len(legs)
    h = a.T @ np.diag(params.s_diag) @ a + np.diag(np.tile(params.w_diag, n))
    g = -a.T @ np.diag(params.s_diag) @ (b / 1000.0)
    c = np.zeros((5 * n, 3 * n))
    lo, up = np.full(5 * n, -1e20), np.zeros(5 * n)
    for j, leg in enumerate(legs):
        c[5 * j:5 * j + 4, 3 * j:3 * j + 3] = [[1, 0, -params.mu], [-1, 0, -params.mu],
                                               [0, 1, -params.mu], [0, -1, -params.mu]]
        c[5 * j + 4, 3 * j + 2] = 1.0
        lo[5 * j + 4] = params.f_min / 1000.0
        up[5 * j + 4] = (params.f_min + cap[leg] * (params.f_max - params.f_min)) / 1000.0
    qp = qp_mod._PQ.dense.QP(3 * n, 0, 5 * n)
    qp.settings.eps_abs = 1e-9
    qp.settings.check_duality_gap = True
    qp.settings.eps_duality_gap_abs = 1e-9
    qp.init(h, g, None, None, c, lo, up)
    qp.solve()
    assert qp.results.info.status == qp_mod._SOLVED
    return np.asarray(qp.results.x) * 1000.0


def test_warm_starts_match_cold_reference_under_stress() -> None:
    """Warm-started solves across random stance switches and capacity ramps match a cold
    reference solve within 0.05 N. ProxSuite reports PROXQP_SOLVED for some warm starts
    whose duals are stale (a pyramid face with a negative multiplier, an f_z bound
    multiplier of the wrong sign): up to hundreds of newtons off before the duals check
    rejected them and re-solved cold; the check is exercised here (rejected_solves > 0)."""
    params = QpParams()
    solver = ForceDistributionQP(params)
    worst = 0.0
    for feet, mask, b, cap in _stress_sequence(11, 60):
        rep = solver.solve(feet, mask, b, capacity=cap)
        assert rep.status == "solved", rep.solver_status
        ref = _reference(params, feet, mask, b, cap)
        worst = max(worst, float(np.abs(stacked(rep.forces, mask) - ref).max()))
    assert worst < 0.05, worst
    assert solver.rejected_solves > 0


def test_zero_stance() -> None:
    rep = ForceDistributionQP().solve(HOME_FEET, (False,) * 4, np.ones(6))
    assert rep.status == "no_stance" and rep.n_stance == 0
    np.testing.assert_array_equal(rep.forces, 0.0)


def test_qp_built_once_and_warm_started(monkeypatch: pytest.MonkeyPatch) -> None:
    """The QP objects are created in the constructor only (creating one during solve()
    would raise here), stay the same objects, and a warm re-solve of the same problem
    needs no more iterations than the first solve, with the same answer."""
    solver = ForceDistributionQP()
    ids = {m: id(solver.qp_object(m)) for m in MASKS}
    assert len(set(ids.values())) == len(MASKS)  # one QP per stance set

    def no_new_qp(*args, **kwargs):
        raise AssertionError("a QP was constructed in the hot path")

    monkeypatch.setattr(qp_mod._PQ.dense, "QP", no_new_qp)
    rng = np.random.default_rng(3)
    for _ in range(50):
        feet, mask, b = random_problem(rng)
        assert solver.solve(feet, mask, b).status == "solved"
    assert {m: id(solver.qp_object(m)) for m in MASKS} == ids

    feet, mask, b = random_problem(rng)
    mask = (True, True, True, True)
    first = solver.solve(feet, mask, b)
    f1, it1 = first.forces.copy(), first.iterations
    second = solver.solve(feet, mask, b)
    assert second.status == "solved"
    assert second.iterations <= it1
    assert second.iterations <= 1
    np.testing.assert_allclose(second.forces, f1, atol=1e-2)


def _bench(mask, n_solves: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Warm solves of a slowly varying problem (feet drift, wrench noise), like ticks."""
    solver = ForceDistributionQP()
    rng = np.random.default_rng(0)
    base = gravity_compensation(MASS, G, 0.0, 0.0)
    feet = HOME_FEET.copy()
    solve_us = np.empty(n_solves)
    total_us = np.empty(n_solves)
    noise = rng.normal(size=(n_solves, 6)) * [100.0, 100.0, 200.0, 50.0, 50.0, 30.0]
    drift = rng.normal(size=(n_solves, 4, 3)) * 1e-3
    for k in range(n_solves):
        feet += drift[k]
        np.clip(feet, HOME_FEET - 0.1, HOME_FEET + 0.1, out=feet)
        rep = solver.solve(feet, mask, base + noise[k])
        solve_us[k] = rep.solve_time_us
        total_us[k] = rep.total_time_us
    return solve_us, total_us, solver.fallback_count


@pytest.mark.parametrize("mask", [(False, True, True, False), (True, True, True, True)])
def test_warm_solve_timing_report(mask, capsys: pytest.CaptureFixture[str]) -> None:
    """Prints median / p99 of 10000 warm solves (no timing assertion)."""
    n_solves = 10000
    t0 = time.perf_counter()
    solve_us, total_us, fallbacks = _bench(mask, n_solves)
    wall = time.perf_counter() - t0
    assert fallbacks == 0
    with capsys.disabled():
        print(f"\n[vmc qp] n_stance={sum(mask)}: solve() median {np.median(solve_us):.1f} us,"
              f" p99 {np.percentile(solve_us, 99):.1f} us; whole QP tick median "
              f"{np.median(total_us):.1f} us, p99 {np.percentile(total_us, 99):.1f} us "
              f"({n_solves} solves, {wall:.2f} s)")


def test_anisotropic_pyramid_per_solve() -> None:
    """mu_xy widens the pyramid along x and narrows it along y for that solve: the result
    meets the new bounds, equals a cold solve of the same problem, and a later solve
    without mu_xy is back on the square pyramid (C reaches ProxSuite each time)."""
    mask = (True, False, False, True)
    b = np.array([1500.0, 300.0, 2900.0, 10.0, 20.0, 5.0])  # needs |f_x| > 0.55 f_z
    qp = ForceDistributionQP()
    square = qp.solve(HOME_FEET, mask, b).forces.copy()
    assert max(abs(square[i, 0]) / square[i, 2] for i in (0, 3)) == pytest.approx(0.55, 1e-4)
    wide = qp.solve(HOME_FEET, mask, b, mu_xy=(0.74, 0.28)).forces.copy()
    for i in (0, 3):
        assert abs(wide[i, 0]) <= 0.74 * wide[i, 2] + 1e-3
        assert abs(wide[i, 1]) <= 0.28 * wide[i, 2] + 1e-3
    assert max(abs(wide[i, 0]) / wide[i, 2] for i in (0, 3)) > 0.6
    cold = ForceDistributionQP().solve(HOME_FEET, mask, b, mu_xy=(0.74, 0.28)).forces
    np.testing.assert_allclose(wide, cold, atol=1e-3)
    np.testing.assert_allclose(qp.solve(HOME_FEET, mask, b).forces, square, atol=1e-3)
    with pytest.raises(ValueError, match="mu_xy"):
        qp.solve(HOME_FEET, mask, b, mu_xy=(0.0, 0.3))
