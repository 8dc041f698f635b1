"""Expected farm power over S scenarios as one CasADi expression (spec section 5).

    E(gamma) = sum_s w_s sum_j P_j(c_s, psi_s, P_s gamma + e_s)

``gamma`` (N,) are the yaw set-points in the farm's original order (rad). Each scenario s carries
its own upstream-first order as a permutation matrix ``P_s`` (a parameter, so one graph serves
every wind direction), its sorted yaw error ``e_s``, its four packed pair arrays and its weight
(probability mass x speed factor x normalisation). Everything but ``gamma`` is an NLP parameter:
the graph is built once per (N, S) and re-used with new numbers.

On a pruned graph (``PairStructure``) the order is the structure's own,
fixed for every scenario it serves, so there is no permutation parameter: ``gamma`` is
re-indexed symbolically and the pair arrays hold only the structure's pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .wake import WakeGraph

PAIR_INPUTS = ("amp", "inv_width", "integral", "y")


@dataclass(frozen=True)
class StepNumbers:
    """Numbers of one horizon step, original-order inputs already sorted per scenario.

    ``perm_s_nn`` (S, N, N): ``perm[s, j, i] = 1`` if sorted position j holds turbine i
    (None on a pruned graph, whose order is fixed); ``yaw_error_sn`` (S, N) rad, sorted; pair
    arrays (S, P); ``weight_s`` (S,); with turbine curves ``speed_s`` (S,) m/s free-stream
    speeds (and ``kind_snt`` (S, N, T) with several turbine types).
    """

    perm_snn: np.ndarray
    yaw_error_sn: np.ndarray
    amp_sp: np.ndarray
    inv_width_sp: np.ndarray
    integral_sp: np.ndarray
    y_sp: np.ndarray
    weight_s: np.ndarray
    speed_s: np.ndarray | None = None      # (S,) m/s, graphs with turbine curves
    kind_snt: np.ndarray | None = None     # (S, N, T) one-hot sorted types, T > 1 only


class ExpectedPower:
    """Symbolic expected power for N turbines and S scenarios.

    Attributes ``p`` (the parameter vector symbol) and ``expression`` build the objective;
    ``pack`` turns ``StepNumbers`` into the matching numeric parameter vector.
    """

    def __init__(self, graph: WakeGraph, n_scenarios: int):
        self.graph = graph
        self.n = graph.n
        self.s = n_scenarios
        n, s, p = self.n, self.s, graph.n_pairs
        self.order = None if graph.structure is None else graph.structure.order_n
        self.extra = graph.opts.extra_inputs
        widths = {"speed": 1, "kind": n * graph.opts.n_types}
        self._shapes = ([("perm", (n * s, n))] if self.order is None else []) + [
            ("yaw_error", (n, s))] + [(name, (p, s)) for name in PAIR_INPUTS] + [
            (name, (widths[name], s)) for name in self.extra] + [("weight", (s, 1))]
        self.size = sum(a * b for _, (a, b) in self._shapes)

    def split(self, p: ca.MX) -> dict:
        out, k = {}, 0
        for name, (a, b) in self._shapes:
            out[name] = ca.reshape(p[k:k + a * b], a, b)
            k += a * b
        return out

    def _sorted(self, gamma: ca.MX, q: dict) -> ca.MX:
        """(N, S) each scenario's yaw in its upstream-first order, plus its yaw error."""
        if self.order is None:
            gs = ca.reshape(ca.mtimes(q["perm"], gamma), self.n, self.s)
        else:
            gs = ca.repmat(gamma[self.order.tolist()], 1, self.s)
        return gs + q["yaw_error"]

    def expression(self, gamma: ca.MX, p: ca.MX):
        """``(expected power, per-scenario farm power (S,))``."""
        q = self.split(p)
        gamma_sorted = self._sorted(gamma, q)
        farm_s = self.graph.mapped_total(self.s)(
            gamma_sorted, *(q[k] for k in PAIR_INPUTS + self.extra)).T
        return ca.dot(farm_s, q["weight"]), farm_s

    def value_gradient(self, gamma: ca.MX, p: ca.MX):
        """``(expected power, its gradient with respect to gamma (N,))`` from the per-scenario
        SX reverse sweeps mapped over the scenarios (``WakeGraph.mapped_gradient``): about
        half the cost of differentiating ``expression`` through the MX graph."""
        q = self.split(p)
        n, s = self.n, self.s
        gamma_sorted = self._sorted(gamma, q)
        total_s, grad_ns = self.graph.mapped_gradient(s)(
            gamma_sorted, *(q[k] for k in PAIR_INPUTS + self.extra))
        w = q["weight"]
        value = ca.mtimes(total_s, w)
        gw = grad_ns * ca.repmat(w.T, n, 1)
        if self.order is None:
            grad = ca.mtimes(q["perm"].T, ca.vec(gw))
        else:
            grad = ca.sum2(gw)[np.argsort(self.order).tolist()]   # back to original order
        return value, grad

    def pack(self, step: StepNumbers) -> np.ndarray:
        """Numeric parameter vector (column-major, as CasADi stores matrices)."""
        s, n = self.s, self.n
        if step.weight_s.shape != (s,):
            raise ValueError(f"scenario set has {step.weight_s.shape[0]} scenarios but the "
                             f"problem was built for {s}")
        parts = []
        if self.order is None:
            parts.append(step.perm_snn.reshape(s * n, n))
        parts += [step.yaw_error_sn.T, step.amp_sp.T, step.inv_width_sp.T,
                  step.integral_sp.T, step.y_sp.T]
        parts += [a.T for a in self.graph.extras(step.speed_s, step.kind_snt)]
        parts.append(step.weight_s[:, None])
        return np.concatenate([np.asarray(a, float).ravel(order="F") for a in parts])

    def function(self) -> ca.Function:
        """``(gamma, p) -> (value, gradient, farm_s)``: used by the gradient-ascent baseline."""
        gamma = ca.MX.sym("gamma", self.n)
        p = ca.MX.sym("p", self.size)
        value, farm_s = self.expression(gamma, p)
        return ca.Function("expected_power", [gamma, p],
                           [value, ca.gradient(value, gamma), farm_s],
                           ["gamma", "p"], ["value", "grad", "farm_s"])
