"""Optimal foot-force distribution, paper eq. 7-9 and 11, generalised to n = 0..4 feet.

    min_x (A x - b)^T S (A x - b) + x^T W x
    s.t.  |f_x| <= mu f_z, |f_y| <= mu f_z, f_min <= f_z <= f_max   (per stance foot)

x stacks the ground reaction forces ON THE ROBOT of the stance feet (ascending leg index);
A = [I ... I; [p_1]x ... [p_n]x] with p_i the foot position relative to the COM (eq. 7-9),
so A x is the net wrench of the contact forces about the COM. b is the virtual wrench of
eq. 10 plus gravity compensation (eq. 9's G terms, `gravity_compensation`).

All vectors live in one frame, the QP frame: "yaw" (default, H: z along world z, so
gravity is -z and the friction pyramid is about world z, right for flat ground) or
"body" (the paper's eq. 9: body frame, gravity terms from the estimated attitude, pyramid
about body z; on a slope with the torso pitched to the slope (§2.3.5) this approximates the
slope normal).

Solver: one ProxSuite dense QP per stance set (the 15 non-empty masks), built and
initialised once in the constructor. Each tick passes ProxSuite H and g, and the f_z upper
bounds only when one moved (touch-down capacity ramp), and warm-starts from the previous
result of that stance set's QP, so a trot's alternating diagonal pairs each keep their own
duals and active set (one QP per stance count would solve cold at every pair switch:
docs/architecture.md §5, "QP history"). For conditioning the QP is solved for
y = x / force_scale (forces of order 1).
The hot path allocates no numpy arrays apart from what the proxsuite binding does
internally; A and S A are scattered from the foot positions by precomputed indices, and the
result is read through views of the solver's memory taken once.

Accuracy: ProxSuite's stopping test (primal and dual residual <= eps_abs, duality gap <=
eps_duality_gap_abs) is not enough for warm starts here. The cost is nearly flat along the
internal forces between the feet (only W = 0.1 per kN^2 there), so the default gap
tolerance 1e-4 admits ~0.1 N errors, and ProxSuite's gap leaves out the multipliers of rows
it does not count as active: a pyramid face (bound 0) with a negative multiplier, or an f_z
bound multiplier whose sign names the other bound, passes as PROXQP_SOLVED with the forces
of a wrong active set (checked against DAQP: docs/architecture.md §5, "QP history"). So
the gap tolerance is 1e-6 and `duals_consistent` rejects such results (re-solved cold:
`rejected_solves`, `cold_retries`). The primal proximal parameter is 1e-7 (ProxSuite's own
refactor_rho_threshold; fewer iterations on warm solves than the default 1e-6) and the
inequality dual one is reset to 1e-3 every tick (fewer iterations on the touch-down ramps).
What these settings changed, measured: docs/architecture.md §5, "QP history".

The duality-gap check is on: without it a warm start survives a bound-only change with
stale multipliers (0 iterations, wrong forces). A solve is cold (no initial guess) on the
first use of a stance set and after a failure of its QP; a warm solve that does not reach
PROXQP_SOLVED is retried once cold in the same tick (`cold_retries`): ProxSuite's
primal-infeasibility test misfires after large warm-started jumps, although this QP is
always feasible.

Fallback (still not PROXQP_SOLVED, a non-finite result, non-finite input, or an injected
failure): the previous solution if it is for the same stance set and at most
`fallback_hold_ticks` old, else the static split pinv(A) b_static clipped into the cone and
f_z bounds. `fallback_count` counts these.
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np


def _load_proxsuite():
    """ProxSuite's baseline (SSE2) binding, not the AVX2 / AVX-512 one `import proxsuite`
    picks on a CPU that has them.

    The vectorised builds give results that depend on where the solver's buffers land on
    the heap (Eigen peels unaligned packets off 16-byte aligned allocations), so two
    lockstep runs of the same trot are not bit-identical with them (docs/architecture.md
    §5, "QP history"). The bindings cannot share a process (nanobind
    registers the same types), so this loads the baseline one under its own name, unless
    proxsuite is imported already or the file is missing."""
    import importlib.util
    import sys

    if "proxsuite" not in sys.modules:
        spec = importlib.util.find_spec("proxsuite")
        origin = Path(spec.origin).parent if spec and spec.origin else None
        files = sorted(origin.glob("proxsuite_pywrap.*.so")) if origin else []
        if files:
            name = "scalf_proxsuite_pywrap"
            if name in sys.modules:
                return sys.modules[name]
            loader_spec = importlib.util.spec_from_file_location("proxsuite_pywrap", files[0])
            module = importlib.util.module_from_spec(loader_spec)
            loader_spec.loader.exec_module(module)
            sys.modules[name] = module
            return module
    import proxsuite

    return proxsuite


FRAME_YAW = "yaw"
FRAME_BODY = "body"
_PQ = _load_proxsuite().proxqp
_SOLVED = _PQ.QPSolverOutput.PROXQP_SOLVED
_SOLVED_NAME = _SOLVED.name
_ROWS_PER_FOOT = 5  # 4 pyramid faces + the f_z bounds
_LO = -np.inf
# ProxSuite internals (module docstring, "Accuracy"), in the solved units (force_scale):
_RHO = 1e-7  # primal proximal parameter (ProxSuite default 1e-6; its refactor_rho_threshold)
_EPS_GAP = 1e-6  # duality-gap tolerance (ProxSuite default 1e-4)
_MU_IN = 1e-3  # inequality dual proximal parameter, reset every tick (ProxSuite default 1e-1)
_Z_SIGN_TOL = 1e-6  # a pyramid-face multiplier below -this is a sign error
_COMP_TOL = 1e-5  # f_z-bound complementarity sum z (bound - f_z) above this: stale duals





def gravity_compensation(
    mass: float,
    gravity: float,
    roll: float,
    pitch: float,
    frame: str = FRAME_YAW,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Wrench (6,) the contact forces must add to cancel gravity, COM at the origin.

    Gravity acts at the COM, so it adds no torque about it. In H it is (0, 0, -m g), so the
    feet add (0, 0, m g). In the body frame (R = Rz Ry Rx, REP-103) gravity is
    R^T (0, 0, -m g) = m g (sin b, -cos b sin a, -cos b cos a), so the feet add
    m g (-sin b, cos b sin a, cos b cos a): eq. 9's b_x = F_x - G_x, b_z = F_z + G_z with
    G_x = m g sin(beta), G_z = m g cos(beta) for g = +9.81 (positive pitch = nose down),
    plus the roll term G_y the paper drops (it assumes zero roll). `gravity` is |g| > 0.
    """
    if out is None:
        out = np.empty(6)
    mg = mass * gravity
    out[3:] = 0.0
    if frame == FRAME_YAW:
        out[0] = out[1] = 0.0
        out[2] = mg
    elif frame == FRAME_BODY:
        cb = math.cos(pitch)
        out[0] = -mg * math.sin(pitch)
        out[1] = mg * cb * math.sin(roll)
        out[2] = mg * cb * math.cos(roll)
    else:
        raise ValueError(f"unknown QP frame {frame!r} (use {FRAME_YAW!r} or {FRAME_BODY!r})")
    return out


@dataclass
class QpParams:
    """Weights and limits of eq. 11. Defaults: config/vmc.yaml explains each value."""

    s_diag: tuple[float, ...] = (10.0, 10.0, 200.0, 10.0, 10.0, 10.0)  # eq. 11 S (Table 2)
    w_diag: tuple[float, ...] = (0.1, 0.1, 0.1)  # eq. 11 W, per foot (fx, fy, fz) (Table 2)
    mu: float = 0.55  # eq. 11 mu, pyramid half-width (inscribed in the true cone)
    f_min: float = 10.0  # eq. 11 f_z >= 0, here >= f_min [N]
    f_max: float = 6000.0  # upper f_z bound per foot [N] (not in the paper)
    force_scale: float = 1000.0  # [N] unit of the solved variables (conditioning only)
    eps_abs: float = 1e-6  # ProxSuite absolute tolerance, in force_scale units
    max_iter: int = 200  # ProxSuite iteration cap (bounded time on a bad tick)
    fallback_hold_ticks: int = 10  # reuse the previous solution at most this many ticks

    def validate(self) -> None:
        """Raise ValueError on inconsistent values."""
        if len(self.s_diag) != 6 or any(not s > 0.0 for s in self.s_diag):
            raise ValueError(f"s_diag must be 6 positive numbers, got {self.s_diag}")
        if len(self.w_diag) != 3 or any(not w > 0.0 for w in self.w_diag):
            raise ValueError(f"w_diag must be 3 positive numbers, got {self.w_diag}")
        if not self.mu > 0.0:
            raise ValueError(f"mu must be > 0, got {self.mu}")
        if not 0.0 <= self.f_min < self.f_max:
            raise ValueError(f"need 0 <= f_min < f_max, got {self.f_min}, {self.f_max}")
        if not self.force_scale > 0.0 or not self.eps_abs > 0.0 or self.max_iter < 1:
            raise ValueError("force_scale, eps_abs must be > 0 and max_iter >= 1")
        if self.fallback_hold_ticks < 0:
            raise ValueError("fallback_hold_ticks must be >= 0")


@dataclass(eq=False)
class QpReport:
    """Result of one `ForceDistributionQP.solve`. The object and its arrays are reused by
    the next solve: copy what you keep."""

    status: str  # "solved", "fallback_previous", "fallback_static" or "no_stance"
    solver_status: str  # ProxSuite status name, "not_run", "non_finite_input", "injected"
    solve_time_us: float  # ProxSuite solve() only (time.perf_counter_ns)
    total_time_us: float  # the whole solve() call: build H, g, update, solve, unpack
    iterations: int  # ProxSuite iterations (0 when not run)
    forces: np.ndarray  # (4, 3) ground reaction force on the robot per foot [N], QP frame
    residual: float  # ||A x - b|| of the forces returned [N, N m mixed]
    n_stance: int
    fallback_count: int  # cumulative

    @property
    def solved(self) -> bool:
        """True if the forces are the QP optimum (no fallback)."""
        return self.status == "solved"


class _Problem:
    """Buffers and the ProxSuite object of one stance set (`legs`, ascending)."""

    def __init__(self, legs: tuple[int, ...], p: QpParams) -> None:
        n = len(legs)
        m = 3 * n
        self.n = n
        self.legs = legs
        # A (eq. 7-9) and S A in one buffer, so that one scatter writes both.
        s_diag = np.asarray(p.s_diag, dtype=float)
        self.asa = np.zeros((2, 6, m))
        self.a, self.sa = self.asa[0], self.asa[1]
        self.a_t = self.a.T  # view
        for j in range(n):
            self.a[0:3, 3 * j:3 * j + 3] = np.eye(3)
            self.sa[0:3, 3 * j:3 * j + 3] = np.diag(s_diag[:3])
        # Torque rows of A and S A as a signed gather of the foot coordinates: per foot
        # [p]x = [[0, -pz, py], [pz, 0, -px], [-py, px, 0]].
        src, dst, sign = [], [], []
        for j, leg in enumerate(legs):
            k = 3 * j
            for row, col, coord, sgn in ((3, 1, 2, -1.0), (3, 2, 1, 1.0), (4, 0, 2, 1.0),
                                         (4, 2, 0, -1.0), (5, 0, 1, -1.0), (5, 1, 0, 1.0)):
                for plane, scale in ((0, 1.0), (1, s_diag[row])):
                    src.append(3 * leg + coord)
                    dst.append((plane * 6 + row) * m + k + col)
                    sign.append(sgn * scale)
        self.a_src = np.array(src, dtype=np.intp)  # flat index into feet (4, 3)
        self.a_dst = np.array(dst, dtype=np.intp)  # flat index into asa
        self.a_sign = np.array(sign)
        self.asa_flat = self.asa.reshape(-1)
        self.p_buf = np.zeros(len(src))
        # H and g in one buffer: one reduction checks both for non-finite values.
        self.hg = np.zeros(m * m + m)
        self.h = self.hg[:m * m].reshape(m, m)
        self.g = self.hg[m * m:]
        self.ones_hg = np.ones(self.hg.size)
        self.h_diag = self.h.reshape(-1)[:: m + 1]  # view on the diagonal
        self.w = np.tile(np.asarray(p.w_diag, dtype=float), n)
        self.xf = np.zeros(m)  # returned forces, stacked [N]
        self.fidx = np.array([3 * leg + k for leg in legs for k in range(3)], dtype=np.intp)
        self.r = np.zeros(6)
        c = np.zeros((_ROWS_PER_FOOT * n, m))
        lo = np.full(_ROWS_PER_FOOT * n, _LO)
        self.u = np.zeros(_ROWS_PER_FOOT * n)  # as last passed to ProxSuite
        self.u_full = False  # every f_z bound at f_max (capacity 1): u is known unchanged
        self.u_last = [p.f_max / p.force_scale] * n  # u's f_z rows, as Python floats
        self.u_dirty = False  # u differs from what ProxSuite has (not yet passed to update)
        fs = p.force_scale
        for j in range(n):
            r0, cx = _ROWS_PER_FOOT * j, 3 * j
            c[r0 + 0, cx + 0], c[r0 + 0, cx + 2] = 1.0, -p.mu  # f_x - mu f_z <= 0
            c[r0 + 1, cx + 0], c[r0 + 1, cx + 2] = -1.0, -p.mu  # -f_x - mu f_z <= 0
            c[r0 + 2, cx + 1], c[r0 + 2, cx + 2] = 1.0, -p.mu  # f_y - mu f_z <= 0
            c[r0 + 3, cx + 1], c[r0 + 3, cx + 2] = -1.0, -p.mu  # -f_y - mu f_z <= 0
            c[r0 + 4, cx + 2] = 1.0  # f_min <= f_z <= f_max
            lo[r0 + 4] = p.f_min / fs
            self.u[r0 + 4] = p.f_max / fs
        self.c = c
        self.mu_xy = (p.mu, p.mu)  # pyramid half-widths in C (set_mu)
        self.c_dirty = False  # C differs from what ProxSuite has
        self.qp = _PQ.dense.QP(m, 0, _ROWS_PER_FOOT * n)
        st = self.qp.settings
        st.eps_abs = p.eps_abs
        st.eps_rel = 0.0
        st.max_iter = p.max_iter
        st.verbose = False
        # Needed for warm starts: when only a bound changes (touch-down capacity ramp) the
        # stale multiplier keeps the dual residual at 0 and ProxSuite would accept the old
        # iterate in 0 iterations; the duality gap exposes the broken complementarity.
        st.check_duality_gap = True
        st.eps_duality_gap_abs = _EPS_GAP
        st.eps_duality_gap_rel = 0.0
        st.default_rho = _RHO
        st.default_mu_in = _MU_IN
        st.initial_guess = _PQ.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        # Initialise once on the nominal problem: feet under the COM corners, weight share.
        feet = np.array([[0.5, -0.3, -0.8], [0.5, 0.3, -0.8], [-0.5, -0.3, -0.8],
                         [-0.5, 0.3, -0.8]])
        self.fill_a(feet)
        self.fill_hg(np.array([0.0, 0.0, -3.0, 0.0, 0.0, 0.0]))
        self.qp.init(self.h, self.g, None, None, self.c, lo, self.u)
        self.qp.solve()
        # Views into the solver's own result memory (fixed size: never reallocated), read
        # after each solve without re-wrapping.
        self.res_x = self.qp.results.x
        self.res_z = self.qp.results.z
        self.info = self.qp.results.info
        self.l_fz = p.f_min / fs
        self.warm = False  # True after a good solve of this stance set: warm-start from it

    def duals_consistent(self, fz: list[float]) -> bool:
        """The check ProxSuite's stopping test lacks (module docstring, "Accuracy"): every
        pyramid-face multiplier >= 0 and each f_z bound's multiplier z matched to the bound
        its sign names (z > 0: upper, z < 0: lower), sum z (bound - f_z) <= _COMP_TOL.
        fz: the solution x as a list."""
        z = self.res_z.tolist()
        u = self.u_last
        comp = 0.0
        for j in range(self.n):
            r = _ROWS_PER_FOOT * j
            if min(z[r], z[r + 1], z[r + 2], z[r + 3]) < -_Z_SIGN_TOL:
                return False
            zj = z[r + 4]
            term = zj * ((u[j] if zj > 0.0 else self.l_fz) - fz[3 * j + 2])
            if term > 0.0:
                comp += term
        return comp <= _COMP_TOL

    def set_mu(self, mu_x: float, mu_y: float) -> None:
        """Pyramid half-widths |f_x| <= mu_x f_z, |f_y| <= mu_y f_z (C rows; passed to
        ProxSuite with the next update)."""
        if (mu_x, mu_y) == self.mu_xy:
            return
        for j in range(self.n):
            r0, cz = _ROWS_PER_FOOT * j, 3 * j + 2
            self.c[r0 + 0, cz] = self.c[r0 + 1, cz] = -mu_x
            self.c[r0 + 2, cz] = self.c[r0 + 3, cz] = -mu_y
        self.mu_xy = (mu_x, mu_y)
        self.c_dirty = True

    def fill_a(self, feet: np.ndarray) -> None:
        """Torque rows of A and S A: [p_j]x for each stance foot (positions relative to the
        COM); feet is a float ndarray (4, 3)."""
        feet.take(self.a_src, out=self.p_buf)  # the method: np.take() is 2x slower here
        np.multiply(self.p_buf, self.a_sign, out=self.p_buf)
        self.asa_flat[self.a_dst] = self.p_buf

    def fill_hg(self, neg_b_scaled: np.ndarray) -> None:
        """H = A^T S A + W, g = -A^T S b (the 1/2 x^T H x + g^T x form, factor 2 dropped);
        takes -b (scaled). np.dot: faster than np.matmul on these sizes."""
        np.dot(self.a_t, self.sa, out=self.h)
        np.add(self.h_diag, self.w, out=self.h_diag)
        np.dot(neg_b_scaled, self.sa, out=self.g)


class ForceDistributionQP:
    """Eq. 11 for any set of stance feet, solved with ProxSuite (see the module docstring)."""

    def __init__(self, params: QpParams | None = None) -> None:
        self.params = params if params is not None else QpParams()
        self.params.validate()
        p = self.params
        self._fs = float(p.force_scale)
        self._neg_inv_fs = -1.0 / self._fs
        self._u_span = (p.f_max - p.f_min) / self._fs  # f_z upper bound: fmin + c span
        self._u_min = p.f_min / self._fs
        self._mu_default = (p.mu, p.mu)
        # One problem per non-empty stance set (no stance foot: nothing to solve).
        self._problems: dict[tuple[bool, ...], _Problem] = {}
        for mask in itertools.product((False, True), repeat=4):
            if any(mask):
                self._problems[mask] = _Problem(tuple(i for i in range(4) if mask[i]), p)
        self._neg_b_scaled = np.zeros(6)
        self._prev = np.zeros((4, 3))
        self._prev_mask: tuple[bool, ...] | None = None
        self._ticks_since_good = 0
        self._inject = 0
        self.fallback_count = 0
        self.solve_count = 0
        self.cold_retries = 0  # warm solves that failed and were redone cold
        self.rejected_solves = 0  # PROXQP_SOLVED results rejected by duals_consistent()
        self.report = QpReport("no_stance", "not_run", 0.0, 0.0, 0, np.zeros((4, 3)), 0.0, 0, 0)
        self._forces_flat = self.report.forces.reshape(-1)

    def qp_object(self, stance_mask) -> object:
        """The ProxSuite QP used for a stance set (4 booleans, not all False); the same
        object every tick."""
        mask = tuple(bool(m) for m in stance_mask)
        if mask not in self._problems:
            raise ValueError(f"no QP for stance mask {mask}")
        return self._problems[mask].qp

    def fail_next(self, count: int = 1) -> None:
        """Treat the next `count` solves as failed (tests of the fallback path)."""
        self._inject = int(count)

    def solve(
        self,
        feet: np.ndarray,
        stance_mask,
        b: np.ndarray,
        capacity: np.ndarray | None = None,
        b_static: np.ndarray | None = None,
        mu_xy: tuple[float, float] | None = None,
    ) -> QpReport:
        """Distribute the wrench b (6,) over the stance feet.

        feet: (4, 3) foot positions relative to the COM in the QP frame [m];
        stance_mask: 4 booleans; capacity: (4,) in [0, 1] scaling each foot's f_z range
        f_min + c (f_max - f_min) (gain ramp on touch-down; default 1); b_static: wrench of
        the static fallback split (default b); mu_xy: pyramid half-widths (mu_x, mu_y)
        for this solve (default: mu on both axes). Returns the reused `report`."""
        t_start = time.perf_counter_ns()
        rep = self.report
        forces = rep.forces
        forces.fill(0.0)
        mask = (bool(stance_mask[0]), bool(stance_mask[1]), bool(stance_mask[2]),
                bool(stance_mask[3]))
        rep.iterations = 0
        rep.solve_time_us = 0.0
        prob = self._problems.get(mask)
        if prob is None:
            rep.n_stance = 0
            rep.status, rep.solver_status, rep.residual = "no_stance", "not_run", 0.0
            self._remember(mask, forces)
            rep.fallback_count = self.fallback_count
            rep.total_time_us = (time.perf_counter_ns() - t_start) * 1e-3
            return rep
        rep.n_stance = prob.n
        if mu_xy is None:
            if prob.mu_xy != self._mu_default:
                prob.set_mu(*self._mu_default)
        elif prob.mu_xy != mu_xy:
            mx, my = float(mu_xy[0]), float(mu_xy[1])
            if not (mx > 0.0 and my > 0.0 and math.isfinite(mx + my)):
                raise ValueError(f"mu_xy must be two finite numbers > 0, got {mu_xy}")
            prob.set_mu(mx, my)
        if type(feet) is not np.ndarray or feet.dtype != np.float64:
            feet = np.asarray(feet, dtype=np.float64)
        prob.fill_a(feet)
        np.multiply(b, self._neg_inv_fs, out=self._neg_b_scaled)
        prob.fill_hg(self._neg_b_scaled)
        if capacity is not None or not prob.u_full:  # else u is at f_max already
            caps = capacity.tolist() if type(capacity) is np.ndarray else capacity
            u_last = prob.u_last
            full = True
            for j, leg in enumerate(prob.legs):
                c = 1.0 if caps is None else min(1.0, max(0.0, float(caps[leg])))
                full = full and c == 1.0
                v = self._u_min + c * self._u_span
                if u_last[j] != v:
                    u_last[j] = v
                    prob.u[_ROWS_PER_FOOT * j + 4] = v
                    prob.u_dirty = True
            prob.u_full = full

        ok = False
        if self._inject > 0:
            self._inject -= 1
            rep.solver_status = "injected"
        elif not math.isfinite(float(np.dot(prob.hg, prob.ones_hg))):  # sum(H) + sum(g)
            rep.solver_status = "non_finite_input"
        else:
            cold = not prob.warm  # first use or after a failure: start afresh
            ok = self._run(prob, cold, first=True)
            if not ok and not cold:
                # The QP is strictly convex and structurally feasible (f_x = f_y = 0,
                # f_z = f_min is always feasible), so PRIMAL_INFEASIBLE or a stall after a
                # warm start is a solver artefact (ProxSuite's infeasibility test misfires
                # after large problem changes): retry once from scratch.
                self.cold_retries += 1
                ok = self._run(prob, True, first=False)
            prob.warm = ok
        self.solve_count += 1

        xf = prob.xf
        if ok:
            rep.status = "solved"
            self._forces_flat[prob.fidx] = xf
            self._remember(mask, forces)
        else:
            self.fallback_count += 1
            self._fallback(prob, prob.legs, mask, b if b_static is None else b_static,
                           capacity)
            self._ticks_since_good += 1
            np.take(self._forces_flat, prob.fidx, out=xf)
        # Residual of the returned forces in physical units.
        np.dot(prob.a, xf, out=prob.r)
        np.subtract(prob.r, b, out=prob.r)
        res = float(np.dot(prob.r, prob.r))
        rep.residual = math.sqrt(res) if math.isfinite(res) else math.inf
        rep.fallback_count = self.fallback_count
        rep.total_time_us = (time.perf_counter_ns() - t_start) * 1e-3
        return rep

    # ------------------------------------------------------------------ internals
    def _run(self, prob: _Problem, cold: bool, first: bool) -> bool:
        """One ProxSuite solve (cold: no initial guess); fills report and prob.xf [N]."""
        rep = self.report
        qp = prob.qp
        # ProxSuite applies the initial-guess mode in update() (a cold mode resets the
        # iterates and proximal parameters there), so set it before updating.
        if cold:
            qp.settings.initial_guess = _PQ.InitialGuess.NO_INITIAL_GUESS
        # H, g (always new) and u only when a bound moved since ProxSuite last got it, and
        # mu_in reset; positional: (H, g, A, b, C, l, u, update_preconditioner, rho, mu_eq,
        # mu_in).
        qp.update(prob.h, prob.g, None, None, prob.c if prob.c_dirty else None, None,
                  prob.u if prob.u_dirty else None, False, None, None, _MU_IN)
        prob.u_dirty = False
        prob.c_dirty = False
        t0 = time.perf_counter_ns()
        qp.solve()
        t1 = time.perf_counter_ns()
        if cold:
            qp.settings.initial_guess = _PQ.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        info = prob.info
        us = (t1 - t0) * 1e-3
        rep.solve_time_us = us if first else rep.solve_time_us + us
        rep.iterations = info.iter if first else rep.iterations + info.iter
        status = info.status
        rep.solver_status = _SOLVED_NAME if status is _SOLVED else status.name
        if status is not _SOLVED:
            return False
        x = prob.res_x.tolist()  # res_x: view into solver memory
        if not math.isfinite(sum(x)):
            return False
        if not prob.duals_consistent(x):
            rep.solver_status = "PROXQP_SOLVED_INCONSISTENT_DUALS"
            self.rejected_solves += 1
            return False
        np.multiply(prob.res_x, self._fs, out=prob.xf)
        return True

    def _remember(self, mask: tuple[bool, ...], forces: np.ndarray) -> None:
        np.copyto(self._prev, forces)
        self._prev_mask = mask
        self._ticks_since_good = 0

    def _fallback(self, prob: _Problem, legs, mask, b_static, capacity) -> None:
        """Previous solution if valid, else pinv(A) b_static clipped into the cone."""
        rep = self.report
        forces = rep.forces
        if (
            self._prev_mask == mask
            and self._ticks_since_good < self.params.fallback_hold_ticks
            and math.isfinite(float(self._prev.sum()))
        ):
            np.copyto(forces, self._prev)
            rep.status = "fallback_previous"
            return
        rep.status = "fallback_static"
        bs = np.asarray(b_static, dtype=float)
        if not np.all(np.isfinite(bs)) or not np.all(np.isfinite(prob.a)):
            forces.fill(0.0)  # nothing trustworthy: no stance force
            return
        x = np.linalg.pinv(prob.a) @ bs  # rare path: allocation is fine here
        p = self.params
        for j, leg in enumerate(legs):
            c = 1.0 if capacity is None else min(1.0, max(0.0, float(capacity[leg])))
            fz = min(max(float(x[3 * j + 2]), p.f_min), p.f_min + c * (p.f_max - p.f_min))
            lim_x, lim_y = prob.mu_xy[0] * fz, prob.mu_xy[1] * fz
            forces[leg, 0] = min(max(float(x[3 * j]), -lim_x), lim_x)
            forces[leg, 1] = min(max(float(x[3 * j + 1]), -lim_y), lim_y)
            forces[leg, 2] = fz
