"""The set-point NLP: IPOPT on the expected power under yaw bounds and yaw-rate limits.

Decisions: ``gamma_k`` (N,) for k = 1..K horizon steps (rad, original turbine order), plus, with
soft bounds, one slack per turbine and step. Maximised (as a minimisation of the negative):

    sum_k E_k(gamma_k) - rho * sum slack - lam * sum_k sum_i |dphi_ki|_smooth

Nacelle positions (compass, clockwise from north) are ``phi_k = alpha_k - gamma_k``; the rate
rows are ``dphi_k = c_k - gamma_k + gamma_{k-1}`` with the parameters ``c_1 = wrap(alpha_1 -
phi_0)`` and ``c_k = wrap(alpha_k - alpha_{k-1})`` (rad), bounded by ``+-omega dt_k`` through
``lbg/ubg``. Soft bounds: ``lo - s <= gamma <= hi + s``, ``s >= 0``, an exact L1 penalty.

Everything that changes between solves (scenario numbers, bounds, rates, the applied nacelle
position, the warm start) is a parameter or a bound, so the solver is built once.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from .expectation import ExpectedPower, StepNumbers
from .wake import BufferedCall, WakeGraph

LBFGS_UPDATE = "bfgs"
# IPOPT's convergence tolerance on the scaled NLP error. With the objective scaled to farm
# power in free-stream turbines (OBJECTIVE_SCALE below), 1e-6 is a dual infeasibility of 1e-6
# turbine powers per rad: the set-points are within ~1e-6 / curvature rad (about 0.01 deg
# for the flattest curvature met, 0.01 turbine powers per rad^2) and the power within ~1e-10
# of the local optimum, far below what a yaw drive or a power curve resolves
TOLERANCE = 1e-6
LBFGS_HISTORY = 20         # IPOPT's default 6 left 4 of 36 closed-loop solves at 300 iterations
# equal to it: IPOPT stops at its "acceptable" level only where it cannot reach TOLERANCE
ACCEPTABLE_TOLERANCE = 1e-6
LBFGS_HISTORY = 20         # IPOPT's default 6 left 4 of 36 closed-loop solves at 300 iterations
SWEEP_GRADIENT_MAX_TURBINES = 25   # static NLPs below this size use nlp_grad_f from SX sweeps
SLACK_PENALTY = 10.0       # per rad of bound violation, normalised objective units
TRAVEL_SMOOTHING = np.deg2rad(0.1)
CASADI_KEYS = {"jit", "compiler", "jit_options", "jit_cleanup", "jit_temp_suffix", "print_time",
               "expand", "error_on_fail"}


class SetpointNLP:
    """IPOPT problem for N turbines, S scenarios per step, K steps.

    Parameters
    ----------
    graph : WakeGraph
    n_scenarios : int
    horizon : int
    rate_limited : bool
        Add the yaw-rate rows (and, with ``soft_bounds``, slack variables).
    soft_bounds : bool
        Misalignment bounds as penalised soft constraints (only with ``rate_limited``), so a
        wind that turns faster than the drive can follow yields a solution with a reported
        violation instead of an infeasible problem.
    hessian : {"exact", "limited-memory"}
    ipopt_options : dict, extra IPOPT options
    risk_alpha : float, optional
        Maximise the CVaR of the farm gain instead of its mean: per step, the weighted mean
        of the worst ``risk_alpha`` share of the scenarios' gains over aligned operation
        (Rockafellar-Uryasev: ``max eta - (1/alpha) sum_s w_s z_s`` with ``z_s >= eta -
        (P_s(gamma) - P_s(0))``, ``z_s >= 0``: one ``eta`` per step and one ``z`` per
        scenario and step as extra variables). ``None``: the mean (the paper's objective).
    """

    def __init__(self, graph: WakeGraph, n_scenarios: int, horizon: int = 1,
                 rate_limited: bool = False, soft_bounds: bool = True, hessian: str = "exact",
                 ipopt_options: dict | None = None, risk_alpha: float | None = None):
        t0 = time.perf_counter()
        self.n, self.s, self.k = graph.n, n_scenarios, horizon
        self.rate_limited = rate_limited
        self.soft = bool(soft_bounds and rate_limited)
        self.expect = ExpectedPower(graph, n_scenarios)
        n, k = self.n, self.k
        gamma = ca.MX.sym("gamma", n * k)
        slack = ca.MX.sym("slack", n * k) if self.soft else ca.MX(0, 1)
        p_steps = ca.MX.sym("p_steps", self.expect.size * k)
        p_c = ca.MX.sym("p_c", n * k)          # c_k per turbine (rad)
        p_travel = ca.MX.sym("p_travel")      # travel penalty weight per rad
        values, farms = [], []
        for i in range(k):
            val, farm_s = self.expect.expression(
                gamma[i * n:(i + 1) * n], p_steps[i * self.expect.size:(i + 1) * self.expect.size])
            values.append(val)
            farms.append(farm_s)
        total = ca.sum1(ca.vertcat(*values))
        g_rows = []
        f = -total
        self.risk_alpha = None if risk_alpha is None else float(risk_alpha)
        s = self.s
        eta = ca.MX.sym("eta", k) if self.risk_alpha else ca.MX(0, 1)
        zs = ca.MX.sym("z", s * k) if self.risk_alpha else ca.MX(0, 1)
        p_base = ca.MX.sym("p_base", s * k) if self.risk_alpha else ca.MX(0, 1)
        risk_rows = []
        if self.risk_alpha:
            cvar = []
            for i in range(k):
                w = self.expect.split(p_steps[i * self.expect.size:
                                              (i + 1) * self.expect.size])["weight"]
                z_i = zs[i * s:(i + 1) * s]
                cvar.append(ca.sum1(w) * eta[i] - ca.dot(w, z_i) / self.risk_alpha)
                risk_rows.append(z_i - eta[i] + farms[i] - p_base[i * s:(i + 1) * s])
            f = -ca.sum1(ca.vertcat(*cvar))
        if rate_limited:
            prev = ca.vertcat(ca.MX.zeros(n), gamma[:-n]) if k > 1 else ca.MX.zeros(n)
            dphi = p_c - gamma + prev
            g_rows.append(dphi)
            f = f + p_travel * ca.sum1(ca.sqrt(dphi**2 + TRAVEL_SMOOTHING**2) - TRAVEL_SMOOTHING)
        if self.soft:
            g_rows += [gamma + slack, gamma - slack]
            f = f + SLACK_PENALTY * ca.sum1(slack)
        g_rows += risk_rows             # after the rate and bound rows (solve's order)
        x = ca.vertcat(gamma, slack, eta, zs)
        p = ca.vertcat(p_steps, p_c, p_travel, p_base)
        g = ca.vertcat(*g_rows) if g_rows else ca.MX(0, 1)
        # The objective is the mean turbine power (normalised by N): its gradients shrink as
        # 1/N, IPOPT then judges a 400-turbine problem converged at its start (a saddle of the
        # aligned farm) and drives its barrier parameter to the minimum at once, after which
        # the line search crawls (300 iterations at 315 deg). Static problems are scaled back
        # to the farm's total; with the BFGS update every cell of the robustness grid then
        # converges (benchmarks/bench_scaling.py). Rate-limited problems, whose exact L1
        # penalty on the bound slacks the scaling stiffens, stay unscaled: on the closed
        # loop's 9-turbine horizons 45 of 45 solves converge so (4 of 36 stopped at 300
        # iterations scaled).
        scale = 1.0 if rate_limited else float(graph.n)
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "ipopt.tol": TOLERANCE, "ipopt.acceptable_tol": ACCEPTABLE_TOLERANCE,
                "ipopt.max_iter": 300, "ipopt.obj_scaling_factor": scale,
                "ipopt.constr_viol_tol": 1e-9, "ipopt.honor_original_bounds": "yes",
                "ipopt.hessian_approximation": hessian}
        if hessian == "limited-memory":
            opts["ipopt.limited_memory_update_type"] = LBFGS_UPDATE
            opts["ipopt.limited_memory_max_history"] = LBFGS_HISTORY
        for key, val in (ipopt_options or {}).items():
            opts[key if "." in key or key in CASADI_KEYS else f"ipopt.{key}"] = val
        self.sweep_gradient = (not rate_limited and not self.risk_alpha
                               and graph.n < SWEEP_GRADIENT_MAX_TURBINES)
        if self.sweep_gradient:
            # the objective's gradient from the mapped per-scenario SX reverse sweeps instead
            # of CasADi's MX differentiation of the mapped call: ~30 % cheaper per call, but
            # building the SX sweep function grows with the graph, so beyond a few tens of
            # turbines it costs a cold solve more than it saves (20x20: +0.5 s build)
            opts["cache"] = {"nlp_grad_f": self._gradient_function(gamma, p_steps, p)}
        self.solver = ca.nlpsol("setpoints", "ipopt", {"x": x, "p": p, "f": f, "g": g}, opts)
        self.diagnostics = ca.Function("diag", [x, p], [ca.vertcat(*values), ca.horzcat(*farms)])
        # numpy arrays handed to the solver and the diagnostics as memoryviews: converting the
        # parameter vector (S x ~200 numbers per step) to a DM costs ~70 ns a number per call
        self._buf, self._run = self.solver.buffer()
        self._slot = {name: i for i, name in enumerate(self.solver.name_in())}
        self._diag = BufferedCall(self.diagnostics)
        self.n_x, self.n_g = x.shape[0], g.shape[0]
        self.build_time_s = time.perf_counter() - t0

    def _gradient_function(self, gamma, p_steps, p) -> ca.Function:
        """``nlp_grad_f`` of a problem without rate rows: ``f = -sum_k E_k(gamma_k)``."""
        n, m = self.n, self.expect.size
        vals, grads = [], []
        for i in range(self.k):
            v, g = self.expect.value_gradient(gamma[i * n:(i + 1) * n],
                                              p_steps[i * m:(i + 1) * m])
            vals.append(v)
            grads.append(g)
        return ca.Function("nlp_grad_f", [gamma, p],
                           [-ca.sum1(ca.vertcat(*vals)), -ca.vertcat(*grads)],
                           ["x", "p"], ["f", "grad_f_x"])

    def solve(self, steps: list[StepNumbers], c_rad_kn: np.ndarray, rate_rad_kn: np.ndarray,
              lo_rad_kn: np.ndarray, hi_rad_kn: np.ndarray, x0_rad_kn: np.ndarray,
              travel_weight: float = 0.0) -> dict:
        """Solve with new numbers. Arrays ``(K, N)`` in rad; ``rate_rad_kn`` the allowed nacelle
        change per step (omega dt). Returns raw results and IPOPT statistics."""
        n, k = self.n, self.k
        p = np.concatenate([self.expect.pack(st) for st in steps]
                           + [np.ravel(c_rad_kn), [travel_weight]])
        big = np.deg2rad(89.0)
        if self.soft:
            lbx = np.concatenate([np.full(n * k, -big), np.zeros(n * k)])
            ubx = np.concatenate([np.full(n * k, big), np.full(n * k, np.inf)])
            x0 = np.concatenate([np.clip(np.ravel(x0_rad_kn), -big, big), np.zeros(n * k)])
        else:
            lbx, ubx = np.ravel(lo_rad_kn), np.ravel(hi_rad_kn)
            x0 = np.clip(np.ravel(x0_rad_kn), lbx, ubx)
        lbg, ubg = [], []
        if self.risk_alpha:
            # the scenarios' aligned farm powers (the gains' base) and a feasible start
            s = self.s
            extra = np.zeros(k + s * k)
            _, base = self.diagnose(np.concatenate([np.zeros_like(x0), extra]),
                                    np.concatenate([p, np.zeros(s * k)]))
            _, start = self.diagnose(np.concatenate([x0, extra]),
                                     np.concatenate([p, np.zeros(s * k)]))
            gain0 = start - base
            eta0 = gain0.min(1)
            p = np.concatenate([p, np.ravel(base)])
            lbx = np.concatenate([lbx, np.full(k, -np.inf), np.zeros(s * k)])
            ubx = np.concatenate([ubx, np.full(k, np.inf), np.full(s * k, np.inf)])
            x0 = np.concatenate([x0, eta0, np.ravel(np.maximum(eta0[:, None] - gain0, 0.0))])
        if self.rate_limited:
            lbg.append(-np.ravel(rate_rad_kn))
            ubg.append(np.ravel(rate_rad_kn))
        if self.soft:
            lbg += [np.ravel(lo_rad_kn), np.full(n * k, -np.inf)]
            ubg += [np.full(n * k, np.inf), np.ravel(hi_rad_kn)]
        if self.risk_alpha:
            lbg.append(np.zeros(self.s * k))
            ubg.append(np.full(self.s * k, np.inf))
        args = dict(x0=x0, p=p, lbx=lbx, ubx=ubx)
        if lbg:
            args.update(lbg=np.concatenate(lbg), ubg=np.concatenate(ubg))
        t0 = time.perf_counter()
        x = np.empty(self.n_x)
        keep = [np.ascontiguousarray(a, dtype=float) for a in args.values()]
        for name, a in zip(args, keep):
            self._buf.set_arg(self._slot[name], memoryview(a))
        self._buf.set_res(0, memoryview(x))
        try:
            self._run()
            stats = self._buf.stats()
        except RuntimeError as exc:  # IPOPT/CasADi evaluation failure: reported, never raised
            stats = {"return_status": f"error: {exc}".splitlines()[0], "success": False}
            x = x0
        wall = time.perf_counter() - t0
        values, farms = self.diagnose(x, p)
        return dict(gamma_kn=x[:n * k].reshape(k, n), x=x, p=p, step_values=values,
                    farm_ks=farms, stats=stats, wall_s=wall)

    def diagnose(self, x: np.ndarray, p: np.ndarray):
        """Per-step expected powers (K,) and per-scenario farm powers (K, S) at decisions
        ``x`` and parameters ``p`` (normalised graph units)."""
        values, farms = self._diag(x, p)
        return values, farms.reshape(self.k, self.s)
