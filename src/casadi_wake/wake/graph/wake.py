"""The yaw-dependent lifting-line farm graph (spec sections 2-3) as a CasADi function.

One scenario, turbines in upstream-first order (see ``casadi_wake.wake.geometry`` for the pair
packing). Inputs, all in normalised units (lengths in D, speeds in U, angles in rad):

``gamma``    (N,)  yaw misalignment of each turbine (set-point plus yaw error)
``amp``      (P,)  footprint mask x decay r/d_w^2 x line-average prefactor
``inv_width``(P,)  1 / (sqrt(2) sigma0 d_w)
``integral`` (P,)  deflection integral int_0^x r/d_w^2
``y``        (P,)  lateral offset of the downstream turbine
``speed``    (1,)  free-stream speed U in m/s (only with turbine curves)
``kind``     (N*T,) one-hot turbine type of each sorted position (only with T > 1 types)

With turbine curves (``TurbineCurves``, one per type), each turbine's thrust coefficient is
``Ct(u_j)`` and its power ``P(u_j) cos^Pp(gamma_j)`` at its rotor speed ``u_j = ue_j U`` (m/s),
through the PCHIP interpolants of ``casadi_wake.wake.turbine``, and ``power`` is in units of the
farm's largest rated power (``TurbineCurves.power_scale``) instead of a free-stream turbine's.

Outputs (N,) each: ``power`` normalised by the free-stream zero-yaw power, ``ue`` rotor-averaged
speed / U, ``du0`` initial wake deficit / U, ``tilt`` = total initial lateral velocity / the speed
scaling the wake (the deflection is ``y_c(x) = -tilt * integral(x)``). The same ``casadi.Function`` is evaluated numerically (mapped over thousands of
scenarios), differentiated, and embedded in the IPOPT problems.
"""

from __future__ import annotations

import os

import numpy as np
from dataclasses import dataclass

import casadi as ca

from ..geometry import pair_index

#: Threads of the mapped scenario evaluations (None: the machine's cores, at most 8). A process
#: that shares the machine with others of its kind (a Dask worker per core) sets 1.
MAX_THREADS: int | None = None

UE_FLOOR = 1e-6  # smallest rotor speed (in U) used to scale a wake; guards 0/0 in deep arrays


@dataclass(frozen=True)
class TurbineCurves:
    """One turbine type's curves as the graph needs them: PCHIP ``knots`` (K,) m/s and
    ``coefficients`` (K-1, 4) of thrust and power, the power divided by ``power_scale`` (kW)."""

    ct_knots: tuple
    ct_coefficients: tuple
    power_knots: tuple
    power_coefficients: tuple
    power_scale: float


@dataclass(frozen=True)
class GraphOptions:
    ct: float
    ct_prime: float | None
    power_exponent: float
    superposition: str
    secondary_steering: bool
    jit: bool = False
    curves: tuple = ()           # TurbineCurves per type; empty: constant Ct, normalised power
    #: where the yaw loss acts with turbine curves: "power" (``P(u) cos^p``, the paper's) or
    #: "rotor-speed" (``P(u cos^(p/3))``, FLORIS's cosine-loss model: a yawed turbine above
    #: rated keeps its power while ``u cos^(p/3)`` stays above rated); the same below rated
    yaw_loss: str = "power"

    @property
    def n_types(self) -> int:
        return len(self.curves)

    @property
    def extra_inputs(self) -> tuple[str, ...]:
        """Graph inputs beyond the five of every graph."""
        return (("speed",) if self.curves else ()) + (("kind",) if len(self.curves) > 1 else ())


JIT_OPTIONS = {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O2"]}}


def function_options(opts: GraphOptions) -> dict:
    """CasADi options of the graph's numeric functions: JIT-compiled to C with the system
    compiler when ``opts.jit`` (and a compiler is found), else the SX virtual machine."""
    if not opts.jit:
        return {}
    import shutil

    if not (shutil.which("gcc") or shutil.which("cc")):
        import warnings

        warnings.warn("jit=True but no C compiler (gcc/cc) found: using the SX virtual "
                      "machine", RuntimeWarning, stacklevel=3)
        return {}
    return dict(JIT_OPTIONS)


def _thrust(opts: GraphOptions, cos2, ct_zero=None):
    """Ct(gamma): constant (``ct`` mode) or from a constant local Ct' (``ct-prime`` mode);
    ``ct_zero`` (SX) the zero-yaw value of a thrust curve, else the model's constant."""
    if ct_zero is None:
        if opts.ct_prime is None:
            return opts.ct
        ct_prime = opts.ct_prime
    else:
        if opts.ct_prime is None:
            return ct_zero
        a0 = 0.5 * (1.0 - ca.sqrt(1.0 - ct_zero))
        ct_prime = ct_zero / (1.0 - a0) ** 2
    return 16.0 * ct_prime / (4.0 + ct_prime * cos2) ** 2


def pchip_sx(knots, coefficients, u):
    """A PCHIP interpolant (``casadi_wake.wake.turbine.Curve`` data) of an SX speed ``u``:
    C1, exact at the knots, end values outside them."""
    k = list(knots)
    c = list(coefficients)
    uc = ca.fmin(ca.fmax(u, k[0]), k[-1])

    def seg(i):
        t = uc - k[i]
        c0, c1, c2, c3 = c[i]
        return c0 + t * (c1 + t * (c2 + t * c3))

    out = seg(0)
    for i in range(1, len(c)):
        out = ca.if_else(uc >= k[i], seg(i), out)
    return out


def _curve_values(opts: GraphOptions, u, onehot):
    """(Ct, power / power_scale) at rotor speed ``u`` (m/s) for a position whose type is given
    by ``onehot`` (T SX entries; None with one type)."""
    cts, pws = [], []
    for tc in opts.curves:
        cts.append(pchip_sx(tc.ct_knots, tc.ct_coefficients, u))
        pws.append(pchip_sx(tc.power_knots, tc.power_coefficients, u) / tc.power_scale)
    if onehot is None:
        return cts[0], pws[0]
    return (sum(h * x for h, x in zip(onehot, cts)), sum(h * x for h, x in zip(onehot, pws)))


def farm_expressions(n: int, opts: GraphOptions, up_q=None, down_q=None) -> "FarmExpressions":
    """Build the single-scenario farm graph for ``n`` turbines (upstream-first order).

    Pairs: every pair in the dense packing, or only ``(up_q, down_q)`` (positions, sorted by
    downstream then upstream position; a pruned ``PairStructure``)."""
    if up_q is None:
        i_p, j_p = pair_index(n)
    else:
        i_p, j_p = np.asarray(up_q, int), np.asarray(down_q, int)
    p = i_p.size
    starts = np.searchsorted(j_p, np.arange(n + 1))
    gamma = ca.SX.sym("gamma", n)
    amp = ca.SX.sym("amp", p)
    inv_width = ca.SX.sym("inv_width", p)
    integral = ca.SX.sym("integral", p)
    y = ca.SX.sym("y", p)
    modified = opts.superposition == "modified-linear"
    n_types = opts.n_types
    speed = ca.SX.sym("speed", 1) if n_types else None
    kind = ca.SX.sym("kind", n * n_types) if n_types > 1 else None
    power_j = []

    du0, dv0, tilt, ue_all = [], [], [], []
    for j in range(n):
        a0, a1 = int(starts[j]), int(starts[j + 1])
        if a1 == a0:
            ue_j, v_j = ca.SX(1.0), ca.SX(0.0)
        else:
            sl = slice(a0, a1)
            ups = i_p[a0:a1].tolist()
            yc = -ca.vertcat(*[tilt[i] for i in ups]) * integral[sl]
            arg = inv_width[sl] * (y[sl] - yc)
            w = amp[sl] * (ca.erf(arg + 0.5 * inv_width[sl]) - ca.erf(arg - 0.5 * inv_width[sl]))
            ue_j = ca.fmax(1.0 - ca.dot(ca.vertcat(*[du0[i] for i in ups]), w), 0.0)
            v_j = (ca.dot(ca.vertcat(*[dv0[i] for i in ups]), w) if opts.secondary_steering
                   else ca.SX(0.0))
        g = gamma[j]
        cos_g = ca.cos(g)
        cos2 = cos_g**2
        if n_types:
            onehot = None if kind is None else [kind[j * n_types + t] for t in range(n_types)]
            ct0, p0 = _curve_values(opts, ue_j * speed, onehot)
            ct = _thrust(opts, cos2, ct0)
            if opts.yaw_loss == "rotor-speed":
                _, p_yawed = _curve_values(opts, ue_j * speed
                                           * cos_g ** (opts.power_exponent / 3.0), onehot)
                power_j.append(p_yawed)
            else:
                power_j.append(p0 * cos_g**opts.power_exponent)
        else:
            ct = _thrust(opts, cos2)
        a = 0.5 * (1.0 - ca.sqrt(1.0 - ct * cos2))
        scale = ca.fmax(ue_j, UE_FLOOR) if modified else ca.SX(1.0)
        du0.append(2.0 * a * scale)
        dv_prim = 0.25 * ct * scale * cos2 * ca.sin(g)
        dv0.append(dv_prim)
        tilt.append((dv_prim + v_j) / scale)
        ue_all.append(ue_j)
    ue = ca.vertcat(*ue_all)
    power = (ca.vertcat(*power_j) if n_types else
             ca.cos(gamma) ** opts.power_exponent * ue**3)
    extra = [a for a in (speed, kind) if a is not None]
    return FarmExpressions([gamma, amp, inv_width, integral, y] + extra,
                           ["gamma", "amp", "inv_width", "integral", "y", *opts.extra_inputs],
                           [power, ue, ca.vertcat(*du0), ca.vertcat(*tilt)],
                           ["power", "ue", "du0", "tilt"])


@dataclass
class FarmExpressions:
    """The single-scenario farm graph as SX expressions: every function of it (all outputs, the
    powers, the total, its gradient) is made from these, not by re-tracing a function."""

    inputs: list
    input_names: list
    outputs: list
    output_names: list

    def function(self, name: str, outputs: list, output_names: list, opts: dict) -> ca.Function:
        return ca.Function(name, self.inputs, outputs, self.input_names, output_names, opts)


def build_farm_function(n: int, opts: GraphOptions, up_q=None, down_q=None) -> ca.Function:
    """The single-scenario farm function (see ``farm_expressions``).

    Parameters
    ----------
    n : int
        Turbines.
    opts : GraphOptions
        The model's options as the graph needs them (superposition, secondary steering,
        yaw mode, turbine curves).
    up_q, down_q : array (Q,) of int, optional
        A pruned pair structure: the upstream and downstream turbine of each of the Q pairs
        the graph holds (in upstream-first order); None: every pair (dense).

    Returns
    -------
    casadi.Function
        ``(gamma (N,) rad, amp, inv_width, integral, y (pair arrays)) -> (power (N,), ue
        (N,), du0 (N,), tilt (N,))``.
    """
    ex = farm_expressions(n, opts, up_q, down_q)
    return ex.function("farm", ex.outputs, ex.output_names, function_options(opts))


class WakeGraph:
    """A farm function for ``n`` turbines plus cached mapped/derived functions.

    ``evaluate`` maps the single-scenario function over S scenarios (threads over the machine's
    cores); ``objective_gradient`` returns the weighted total power and its exact gradient with
    respect to every scenario's yaw vector. Mapped functions are cached per S.

    Parameters
    ----------
    n : int
        Turbines.
    opts : GraphOptions
        The model's graph options.
    structure : PairStructure, optional
        A pruned pair structure (``casadi_wake.wake.pairs``): the graph holds only its pairs,
        in its upstream-first order. None: dense packing, every pair.
    """

    def __init__(self, n: int, opts: GraphOptions, structure=None):
        self.n = n
        self.opts = opts
        self.structure = structure          # None: dense packing, original order per scenario
        if structure is None:
            self._ex = farm_expressions(n, opts)
        else:
            self._ex = farm_expressions(n, opts, structure.up_q, structure.down_q)
        self.function = self._ex.function("farm", self._ex.outputs, self._ex.output_names,
                                          function_options(opts))
        self.n_pairs = self.function.nnz_in(1)
        self._functions: dict[str, ca.Function] = {"farm": self.function}
        self._maps: dict[tuple[str, int], ca.Function] = {}
        self._buffers: dict[tuple[str, int], BufferedCall] = {}
        self.n_threads = max(1, min(MAX_THREADS or os.cpu_count() or 1, 8))

    def farm_total(self) -> ca.Function:
        """Single-scenario ``(gamma, amp, inv_width, integral, y) -> sum_j power_j`` (SX).

        The lean scalar function the NLP maps over scenarios: with one output, CasADi's reverse
        and forward-over-reverse sweeps carry nothing unused."""
        if "total" not in self._functions:
            self._functions["total"] = self._ex.function(
                "farm_total", [ca.sum1(self._ex.outputs[0])], ["total"],
                function_options(self.opts))
        return self._functions["total"]

    def farm_powers(self) -> ca.Function:
        """Single-scenario turbine powers only (the ``power`` output of the farm function):
        what ``powers`` maps, without writing the three other outputs."""
        if "powers" not in self._functions:
            self._functions["powers"] = self._ex.function(
                "farm_powers", [self._ex.outputs[0]], ["power"], function_options(self.opts))
        return self._functions["powers"]

    def scenario_gradient(self) -> ca.Function:
        """Single-scenario ``(gamma, amp, inv_width, integral, y) -> (sum_j power_j, gradient)``.

        Built in SX from ``farm_total``, so that mapping it over S scenarios evaluates one
        compact reverse sweep per scenario (much faster than differentiating the mapped MX call).
        """
        if "grad" not in self._functions:
            total = ca.sum1(self._ex.outputs[0])
            self._functions["grad"] = self._ex.function(
                "farm_grad", [total, ca.gradient(total, self._ex.inputs[0])], ["total", "grad"],
                function_options(self.opts))
        return self._functions["grad"]

    def _mapped(self, kind: str, s: int) -> ca.Function:
        """``kind`` in {"farm", "total", "grad"} mapped over ``s`` scenarios (cached; threads)."""
        if (kind, s) not in self._maps:
            f = {"farm": lambda: self.function, "total": self.farm_total,
                 "powers": self.farm_powers,
                 "grad": self.scenario_gradient}[kind]()
            self._maps[(kind, s)] = f if s == 1 else f.map(s, "thread", self.n_threads)
        return self._maps[(kind, s)]

    def mapped(self, s: int) -> ca.Function:
        return self._mapped("farm", s)

    def mapped_total(self, s: int) -> ca.Function:
        return self._mapped("total", s)

    def mapped_gradient(self, s: int) -> ca.Function:
        return self._mapped("grad", s)

    def extras(self, speed_s=None, kind_snt=None) -> list:
        """The extra numeric inputs: ``speed_s`` (S,) m/s and ``kind_snt`` (S, N, T) one-hot
        types of the sorted positions, as the graph's options need them."""
        out = []
        for name in self.opts.extra_inputs:
            val = speed_s if name == "speed" else kind_snt
            if val is None:
                raise ValueError(f"this graph (turbine curves) needs the input {name!r}")
            out.append(np.asarray(val, float).reshape(np.shape(val)[0], -1))
        return out

    def evaluate(self, gamma_sn, amp_sp, inv_width_sp, integral_sp, y_sp, speed_s=None,
                 kind_snt=None):
        """Numeric evaluation for S scenarios (numpy in, numpy out; upstream-first order).

        ``gamma_sn`` (S, N) rad; pair arrays (S, P); with turbine curves ``speed_s`` (S,) m/s
        (and ``kind_snt`` (S, N, T) with several types). Returns a dict of (S, N) arrays
        ``power``, ``ue``, ``du0``, ``tilt`` (see the module docstring).
        """
        s = gamma_sn.shape[0]
        outs = self._buffered("eval", s)(gamma_sn, amp_sp, inv_width_sp, integral_sp, y_sp,
                                         *self.extras(speed_s, kind_snt))
        return {name: o.reshape(s, self.n) for name, o in zip(self.function.name_out(), outs)}

    def powers(self, gamma_sn, amp_sp, inv_width_sp, integral_sp, y_sp, speed_s=None,
               kind_snt=None) -> np.ndarray:
        """(S, N) turbine powers only (upstream-first order); inputs as ``evaluate``."""
        s = gamma_sn.shape[0]
        (out,) = self._buffered("powers", s)(gamma_sn, amp_sp, inv_width_sp, integral_sp, y_sp,
                                             *self.extras(speed_s, kind_snt))
        return out.reshape(s, self.n)

    def objective_gradient(self, gamma_sn, amp_sp, inv_width_sp, integral_sp, y_sp, weight_s,
                           speed_s=None, kind_snt=None):
        """Weighted total power ``sum_s w_s sum_j P_sj`` and its gradient (S, N) with respect to
        each scenario's yaw vector (upstream-first order, per radian)."""
        s = gamma_sn.shape[0]
        total_s, grad = self._buffered("grad", s)(gamma_sn, amp_sp, inv_width_sp, integral_sp,
                                                  y_sp, *self.extras(speed_s, kind_snt))
        return float(total_s @ weight_s), grad.reshape(s, self.n) * weight_s[:, None]

    def _buffered(self, kind: str, s: int) -> "BufferedCall":
        key = (kind, s)
        if key not in self._buffers:
            fn = self._mapped({"eval": "farm", "powers": "powers"}.get(kind, "grad"), s)
            self._buffers[key] = BufferedCall(fn)
        return self._buffers[key]


class BufferedCall:
    """Zero-copy numeric calls of a CasADi function on numpy arrays.

    CasADi stores matrices column-major, so a C-ordered numpy array of shape (S, K) is exactly
    the memory of a CasADi (K, S) input: arguments and results are handed over as memoryviews,
    avoiding the slow element-wise numpy <-> DM conversion (about 70 ns per number).
    """

    def __init__(self, fn: ca.Function):
        self.fn = fn
        self.buf, self.run = fn.buffer()
        self.nnz_in = [fn.nnz_in(i) for i in range(fn.n_in())]
        self.nnz_out = [fn.nnz_out(i) for i in range(fn.n_out())]

    def __call__(self, *args) -> list[np.ndarray]:
        keep = []
        for i, a in enumerate(args):
            a = np.ascontiguousarray(a, dtype=float).reshape(-1)
            if a.size != self.nnz_in[i]:
                raise ValueError(f"{self.fn.name_in(i)}: expected {self.nnz_in[i]} numbers, "
                                 f"got {a.size}")
            keep.append(a)
            self.buf.set_arg(i, memoryview(a))
        outs = [np.empty(k) for k in self.nnz_out]
        for i, o in enumerate(outs):
            self.buf.set_res(i, memoryview(o))
        self.run()
        return outs
