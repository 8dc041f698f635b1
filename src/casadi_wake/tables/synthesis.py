"""Lookup-table tasks: one robust IPOPT solve per (speed, direction, strategy) bin.

``build_tasks`` turns a configuration (and a calibration, if the bins come from SCADA) into
plain, picklable task dicts; ``solve_task`` solves one on any worker, keeping one model and
its built solvers per process so thousands of bins do not rebuild anything.
"""

from __future__ import annotations

import functools

from pathlib import Path

import numpy as np
import pandas as pd

from ..runs.cache import CACHE
from ..control.setpoints import solve_setpoints
from ..data.scada import read_layout
from ..wake.farm import WindFarm
from ..wake.model import LiftingLineModel
from ..wake.scenarios import ScenarioSet
from .config import strategy_list

def farm_from_config(cfg) -> WindFarm:
    """The configured layout, with the configured turbine's curves (``farm.turbine``)."""
    f = cfg.farm
    if f.floris is not None:            # layout and turbines from a FLORIS input YAML
        from ..bridges.floris import farm_from_floris

        return farm_from_floris(f.floris)
    if f.grid is not None:
        g = f.grid
        farm = WindFarm.grid(g.rows, g.cols, g.spacing_d, g.diameter_m)
    elif f.layout == "la_haute_borne":
        farm = read_layout()[1]
    elif not isinstance(f.layout, str):
        lay = f.layout
        farm = WindFarm(lay.x_m, lay.y_m, lay.diameter_m, tuple(lay.names))
    else:
        farm = read_layout(f.layout)[1]
    turbine = turbine_from_config(cfg)
    if turbine is None:
        return farm
    if abs(turbine.rotor_diameter_m - farm.diameter_m) > 1e-9 * farm.diameter_m:
        if f.grid is None:
            raise ValueError(f"farm.turbine {turbine.name!r} has rotor diameter "
                             f"{turbine.rotor_diameter_m:g} m but the layout's is "
                             f"{farm.diameter_m:g} m")
        # a grid is laid out in diameters: lay it out with the turbine's own
        g = f.grid
        return WindFarm.grid(g.rows, g.cols, g.spacing_d, turbine=turbine)
    return farm.with_turbines(turbine)


def turbine_from_config(cfg):
    """The ``Turbine`` of ``farm.turbine`` (None for ``"none"``)."""
    src = cfg.farm.turbine
    if src == "none":
        return None
    return _turbine(src, cfg.data.scada, tuple(cfg.data.time_range or ()) or None,
                    None if cfg.farm.layout == "la_haute_borne" or
                    not isinstance(cfg.farm.layout, str) else cfg.farm.layout)


@functools.lru_cache(maxsize=8)
def _turbine(src, scada, time_range, layout):
    from ..wake.turbine import Turbine, floris_library_yaml

    if src == "empirical":
        from ..data.power_curve import scada_turbine

        return scada_turbine(time_range, scada, layout)[0]
    if src.startswith("floris:"):
        return Turbine.from_floris_yaml(floris_library_yaml(src.split(":", 1)[1]))
    if src.lower().endswith(".csv"):
        return Turbine.from_csv(src)
    return Turbine.from_floris_yaml(src)


def speed_centres(cfg, farm=None) -> list[float]:
    """The speed-bin centres (m/s): ``bins.speeds_ms``, or for ``"turbine"`` the centres on
    the grid of step ``2 h`` (h the half-width) from the first covering the turbine's cut-in
    to the last within its cut-out."""
    b = cfg.bins
    if b.speeds_ms != "turbine":
        return [float(x) for x in b.speeds_ms]
    farm = farm or farm_from_config(cfg)
    types = farm.turbine_types
    lo = min(t.cut_in_ms for t in types)
    hi = max(t.cut_out_ms for t in types)
    step = 2.0 * b.speed_half_width_ms
    first = np.ceil((lo - b.speed_half_width_ms) / step) * step
    first = max(first, step)
    return [float(x) for x in np.arange(first, hi + 1e-9, step)]


def bin_key(ws, wd, strategy) -> str:
    return f"{strategy}|{ws:g}|{wd:g}"


def directions(cfg) -> np.ndarray:
    b = cfg.bins
    if b.directions_deg is not None:
        return np.asarray(b.directions_deg, float)
    return np.arange(0.0, 360.0, b.direction_step_deg)


SHRINK_SAMPLES = 50   # prior weight (in samples) of the pooled yaw-error spread


def pooled_yaw_sd(conditions: pd.DataFrame) -> float:
    """The vane spread pooled over all bins (deg), weighted by their samples."""
    c = conditions[np.isfinite(conditions.yaw_error_sd_deg) & (conditions.n > 1)]
    if c.empty:
        return 0.0
    return float(np.sqrt(np.sum((c.n - 1) * c.yaw_error_sd_deg ** 2) / np.sum(c.n - 1)))


def shrunk_sd(sd_bin: float, n: int, sd_pool: float, k: float = SHRINK_SAMPLES) -> float:
    """A bin's yaw-error spread shrunk toward the pooled one: a bin of ``n`` samples counts
    ``n`` against the pooled value's ``k``."""
    if not np.isfinite(sd_bin) or n < 2:
        return sd_pool
    return float(np.sqrt(((n - 1) * sd_bin ** 2 + k * sd_pool ** 2) / (n - 1 + k)))


def static_corrections(cfg, calibration, names) -> list[float]:
    """Per turbine, the vane correction ``-s`` (deg) of a significant static misalignment
    ``s`` when ``data.static_misalignment = "significant"``, else 0. It is reported beside the
    wake-steering set-point, never folded into it (nor into its gain)."""
    mis = getattr(calibration, "misalignment", None)
    if cfg.data.static_misalignment != "significant" or mis is None or mis.empty:
        return [0.0] * len(names)
    m = mis.set_index("turbine").reindex(names)
    sig = m.significant.fillna(False).to_numpy(bool)
    return [float(-x) if ok else 0.0 for x, ok in zip(m.static_misalignment_deg, sig)]


def with_correction(rows: list[dict], t: dict) -> list[dict]:
    """Add ``static_correction_deg`` and ``vane_setpoint_deg`` (= set-point + correction: the
    vane reading that realises the wake-steering set-point) to a bin's rows."""
    corr = dict(zip(t["names"], t.get("static_correction_deg") or [0.0] * len(t["names"])))
    for r in rows:
        r["static_correction_deg"] = corr[r["turbine"]]
        r["vane_setpoint_deg"] = r["yaw_deg"] + corr[r["turbine"]]
    return rows


def _no_wake_scenarios(t: dict, n_scen: int) -> dict:
    # no wake in this bin: the scenarios would all equal the prior
    return dict(kw_scen=[t["kw"]] * n_scen, sigma0_scen=[t["sigma0"]] * n_scen,
                weights_scen=[1.0 / n_scen] * n_scen)


def posterior_scenarios(cfg, calibration, farm, n_scen: int) -> dict:
    """The MCMC posterior of farm-wide ``(kw, sigma0)`` (with its model-inadequacy term,
    ``casadi_wake.estimation.posterior``) on the calibration's bins; ``n_scen`` of its
    draws as equally weighted parameter scenarios of every bin (seeded by the config's
    ``seed``)."""
    from ..estimation.posterior import sample_posterior
    from ..wake.model import LiftingLineModel
    from ..skill.bintable import BinTable

    t = BinTable.from_bins(calibration.binned, list(farm.names))
    post = sample_posterior(LiftingLineModel(**cfg.model.options()), farm, t.direction_deg,
                            t.speed_ms, t.yaw_deg, t.ref, t.obs,
                            t.std ** 2 / np.maximum(t.n[:, None], 1.0), t.direction_sd_deg,
                            n_walkers=12, n_steps=300, burn=150, thin=3, seed=cfg.seed)
    sc = post.scenario_set(n_scen, seed=cfg.seed)
    n = farm.n_turbines
    return dict(kw_scen=np.repeat(sc.kw[:, :1], n, 1).tolist(),
                sigma0_scen=np.repeat(sc.sigma0[:, :1], n, 1).tolist(),
                weights_scen=(sc.weights / sc.weights.sum()).tolist(),
                parameter_scenarios="posterior")


def build_tasks(cfg, calibration=None) -> list[dict]:
    """Task dicts for every (strategy, speed, direction) bin of the configuration."""
    farm = farm_from_config(cfg)
    names = list(farm.names)
    n = farm.n_turbines
    strategies = strategy_list(cfg)
    ye = cfg.yaw_error
    ye_plain = ye.model_dump() if hasattr(ye, "model_dump") else ye
    n_scen = cfg.data.n_scenarios
    tasks = []
    bins = scen = cond = posterior = None
    if cfg.data.source == "calibration":
        if calibration is None:
            raise ValueError("data.source = 'calibration' needs a calibration")
        missing = sorted(set(names) - set(calibration.bins.turbine))
        if missing:
            raise ValueError(f"the calibration has no turbine(s) {missing} of the layout")
        bins = calibration.bins.set_index(["wind_speed_ms", "wind_direction_deg", "turbine"])
        cond = calibration.conditions.set_index(["wind_speed_ms", "wind_direction_deg"])
        scen = calibration.scenarios
        scen_groups = {k: g for k, g in scen.groupby(["wind_speed_ms", "wind_direction_deg"])} \
            if len(scen) else {}
        pooled_sd = pooled_yaw_sd(calibration.conditions)
        if cfg.data.parameter_scenarios == "posterior":
            posterior = posterior_scenarios(cfg, calibration, farm, n_scen)
        correction = static_corrections(cfg, calibration, names)
    if bins is None:
        correction = [0.0] * n
    common = dict(model=cfg.model.options(), x_m=farm.x_m.tolist(), y_m=farm.y_m.tolist(),
                  diameter_m=farm.diameter_m, names=names, static_correction_deg=correction,
                  turbines=[t.to_dict() for t in farm.turbine_types],
                  turbine_index=farm.type_index.tolist() if farm.has_turbines else [],
                  yaw_bounds_deg=list(cfg.table.yaw_bounds_deg),
                  yaw_error_nodes=cfg.table.yaw_error_nodes,
                  deflection_gain_sd=cfg.data.deflection_gain_sd)
    for st in strategies:
        for ws in speed_centres(cfg, farm):
            for wd in directions(cfg):
                t = dict(common, key=bin_key(ws, wd, st.name), strategy=st.name,
                         half_width_deg=st.half_width_deg, n_direction=st.n_direction,
                         use_parameters=st.parameters, wind_speed_ms=float(ws),
                         wind_direction_deg=float(wd), status="ok")
                if bins is None:
                    t.update(kw=[cfg.data.kw] * n, sigma0=[cfg.data.sigma0] * n,
                             n_samples=None, yaw_error=ye_plain)
                elif (ws, wd) not in cond.index:
                    t.update(status="empty bin", n_samples=0)
                else:
                    c = cond.loc[(ws, wd)]
                    b = bins.loc[(ws, wd)].loc[names]
                    t.update(kw=b.kw.tolist(), sigma0=b.sigma0.tolist(), n_samples=int(c.n),
                             fit_status=c.fit_status, wind_direction_mean_deg=float(
                                 c.direction_mean_deg))
                    t["yaw_error"] = (dict(mean_deg=0.0, sd_deg=shrunk_sd(
                        float(c.yaw_error_sd_deg), int(c.n), pooled_sd))
                                      if ye == "from_bins" else ye_plain)
                    if st.parameters and posterior is not None:
                        t.update(posterior)
                    elif st.parameters:
                        g = scen_groups.get((ws, wd))
                        if g is not None:
                            g = g.sort_values(["scenario", "turbine"])
                            kw = g.pivot(index="scenario", columns="turbine", values="kw")[names]
                            sg = g.pivot(index="scenario", columns="turbine",
                                         values="sigma0")[names]
                            w = g.drop_duplicates("scenario").sort_values("scenario").weight
                            t.update(kw_scen=kw.to_numpy().tolist(),
                                     sigma0_scen=sg.to_numpy().tolist(),
                                     weights_scen=(w / w.sum()).tolist())
                        else:
                            t.update(_no_wake_scenarios(t, n_scen))
                tasks.append(t)
    return tasks


def task_scenarios(t: dict) -> ScenarioSet:
    sc = ScenarioSet.uniform_direction(t["half_width_deg"], t["n_direction"])
    if t.get("use_parameters"):
        sc = sc * ScenarioSet.parameters(np.asarray(t["kw_scen"]), np.asarray(t["sigma0_scen"]),
                                         np.asarray(t["weights_scen"]))
        if t.get("deflection_gain_sd", 0.0) > 0:
            sc = sc * ScenarioSet.steering_response(t["model"].get("deflection_gain", 1.0),
                                                    t["deflection_gain_sd"])
    ye = t.get("yaw_error")
    if ye and t["yaw_error_nodes"] > 1 and ye["sd_deg"] > 0:
        sc = sc * ScenarioSet.gaussian_yaw_error(ye["mean_deg"], ye["sd_deg"],
                                                 t["yaw_error_nodes"])
    return sc


def _model_farm(t):
    turbines = t.get("turbines") or []
    key = (tuple(sorted(t["model"].items())), tuple(t["x_m"]), tuple(t["y_m"]), t["diameter_m"],
           tuple(t["names"]), repr(turbines), tuple(t.get("turbine_index") or ()))

    def build():
        from ..wake.turbine import Turbine

        types = [Turbine.from_dict(d) for d in turbines]
        per = [types[i] for i in t.get("turbine_index") or []]
        return (LiftingLineModel(**t["model"]),
                WindFarm(t["x_m"], t["y_m"], t["diameter_m"], tuple(t["names"]), per))

    return CACHE.get("task-model-farm", key, build)


def wake_reaches_a_turbine(model, farm, t: dict, sc: ScenarioSet, tol: float = 1e-6) -> bool:
    """Whether, in any scenario of the bin at zero yaw, some turbine's rotor speed is below the
    free stream by more than ``tol`` (relative)."""
    r = sc.resolve(farm.n_turbines, t["wind_direction_deg"], t["wind_speed_ms"],
                   np.asarray(t["kw"]), np.asarray(t["sigma0"]))
    ue = model.evaluate(farm, r["wind_direction_deg"], r["wind_speed_ms"],
                        np.clip(r["yaw_error_deg"], -89.0, 89.0), r["kw"], r["sigma0"])["ue"]
    return bool(ue.min() < 1.0 - tol)


NO_GAIN = 1e-9     # expected gains at or below this (relative) are reported as zero yaw


def solve_task(t: dict, previous: list[dict] | None = None) -> list[dict]:
    """Solve one bin; returns tidy rows (one per turbine), each with the bin's static
    correction beside its set-point. Never raises for a failed solve.

    ``previous``: the rows of the bin before it in its warm-start chain (the neighbouring
    direction at the same speed and strategy, ``chain_tasks``). When that bin was solved
    and steers (``warm_start_of``), IPOPT is started from its set-points *and* from the
    default start, and the better optimum is kept: a neighbour's start alone can hold the
    solve in the neighbour's local optimum (measured: -1.37 points of farm gain in the
    open-loop Cluster B low-turbulence case, where the optimum at 265 deg flips the second
    row's sign), so the second start can only add gain."""
    return with_correction(_solve_bin(t, warm_start_of(previous, t["names"])), t)


def warm_start_of(rows: list[dict] | None, names) -> list[float] | None:
    """(N,) deg set-points of a solved, steering bin's rows in the order ``names``, or None."""
    if not rows:
        return None
    by = {r["turbine"]: r for r in rows}
    if any(n not in by for n in names):
        return None
    yaw = [float(by[n]["yaw_deg"]) for n in names]
    if not all(bool(by[n].get("success")) for n in names) or not np.all(np.isfinite(yaw)) \
            or not np.any(yaw) or by[names[0]].get("status") in NO_SOLVE_STATUSES:
        return None
    return yaw


NO_SOLVE_STATUSES = ("no wake", "empty bin", "above cut-out", "below cut-in")


def chain_tasks(tasks: list[dict]) -> list[dict]:
    """Mark each task with its warm-start chain (one per strategy and speed, in direction
    order): ``chain`` (a label) and ``after`` (the key of the bin it starts from, None for the
    first of a chain). The chains, and so the results, do not depend on the scheduler."""
    last: dict = {}
    out = []
    for t in sorted(tasks, key=lambda t: (t["strategy"], t["wind_speed_ms"],
                                          t["wind_direction_deg"])):
        chain = f"{t['strategy']}|{t['wind_speed_ms']:g}"
        out.append(dict(t, chain=chain, after=last.get(chain)))
        last[chain] = t["key"]
    order = {t["key"]: i for i, t in enumerate(tasks)}
    return sorted(out, key=lambda t: order[t["key"]])


def _solve_bin(t: dict, yaw_init=None) -> list[dict]:
    names = t["names"]
    base = dict(key=t["key"], strategy=t["strategy"], wind_speed_ms=t["wind_speed_ms"],
                wind_direction_deg=t["wind_direction_deg"], n_samples=t.get("n_samples"))
    if t["status"] != "ok":
        return [dict(base, turbine=name, yaw_deg=np.nan, expected_power=np.nan,
                     baseline_power=np.nan, expected_gain=np.nan, status=t["status"],
                     success=False, iterations=0) for name in names]
    model, farm = _model_farm(t)
    if farm.has_turbines:
        ws = t["wind_speed_ms"]
        status = ("above cut-out" if ws > max(x.cut_out_ms for x in farm.turbine_types) else
                  "below cut-in" if ws < min(x.cut_in_ms for x in farm.turbine_types) else None)
        if status:   # no turbine makes power at the bin's centre: nothing to steer, said so
            return [dict(base, turbine=name, yaw_deg=0.0, expected_power=0.0,
                         baseline_power=0.0, expected_gain=0.0, status=status, success=True,
                         iterations=0, n_scenarios=0) for name in names]
    sc = task_scenarios(t)
    if not wake_reaches_a_turbine(model, farm, t, sc):
        # nothing to steer: zero wake-steering set-points and zero gain (a per-bin yaw-error
        # mean would otherwise be "compensated" and reported as a gain where no wake exists)
        from ..control.setpoints import expected_power

        p0 = expected_power(model, farm, np.zeros(farm.n_turbines), t["wind_direction_deg"],
                            t["wind_speed_ms"], np.asarray(t["kw"]), np.asarray(t["sigma0"]),
                            sc)
        return [dict(base, turbine=name, yaw_deg=0.0, expected_power=p0, baseline_power=p0,
                     expected_gain=0.0, status="no wake", success=True, iterations=0,
                     n_scenarios=sc.n) for name in names]
    res = solve_setpoints(model, farm, t["wind_direction_deg"], t["wind_speed_ms"],
                          np.asarray(t["kw"]), np.asarray(t["sigma0"]), scenarios=sc,
                          yaw_bounds_deg=tuple(t["yaw_bounds_deg"]), yaw_init_deg=yaw_init,
                          also_default_start=True)
    start = "neighbour" if res.info.get("start") == "warm" else "default"
    if not (res.success and res.gain > NO_GAIN):
        # no gain (or no convergence) from the small default start: a flat stretch (a power
        # curve above rated, a wake just missing a rotor) can hold IPOPT there while
        # steering pays further out; started halfway to either bound, the better of the
        # two is kept if it converges and gains
        lo, hi = (float(b) for b in t["yaw_bounds_deg"])
        for x0 in (0.5 * hi, 0.5 * lo):
            other = solve_setpoints(model, farm, t["wind_direction_deg"], t["wind_speed_ms"],
                                    np.asarray(t["kw"]), np.asarray(t["sigma0"]),
                                    scenarios=sc, yaw_bounds_deg=(lo, hi),
                                    yaw_init_deg=np.full(farm.n_turbines, x0))
            if other.success and other.gain > max(res.gain if res.success else 0.0,
                                                   NO_GAIN):
                other.iterations += res.iterations
                res, start = other, "wide"
    yaw = np.asarray(res.yaw_deg, float)
    if res.success and not res.gain > NO_GAIN:
        # a flat objective (e.g. at cut-in, where no turbine makes power) leaves IPOPT at its
        # tie-breaking start: nothing to gain, so nothing to steer
        yaw = np.zeros_like(yaw)
    zeroed = not np.any(yaw)
    return [dict(base, turbine=name, yaw_deg=float(yaw[j]) + 0.0,
                 expected_power=res.baseline_power if zeroed else res.expected_power,
                 baseline_power=res.baseline_power,
                 expected_gain=0.0 if zeroed else res.gain, status=res.status,
                 success=res.success, iterations=res.iterations, n_scenarios=sc.n,
                 warm_start=yaw_init is not None, start=start)
            for j, name in enumerate(names)]


def rate_aware_rows(tasks: list[dict], step_limit_deg: float) -> list[dict]:
    """One joint NLP per (strategy, speed) over all its direction bins (in direction order),
    bounding the set-point change between neighbouring bins by ``step_limit_deg``."""
    from ..control.setpoints import SetpointOptimizer

    rows = []
    groups: dict = {}
    for t in tasks:
        if t["status"] == "ok":
            groups.setdefault((t["strategy"], t["wind_speed_ms"]), []).append(t)
    for (strategy, ws), ts in groups.items():
        ts = sorted(ts, key=lambda t: t["wind_direction_deg"])
        model, farm = _model_farm(ts[0])
        sets = [task_scenarios(t) for t in ts]
        shapes = {s.shape_key for s in sets}
        if len(shapes) > 1:
            raise ValueError(f"rate-aware table for {strategy} at {ws:g} m/s: bins have "
                             f"different scenario shapes {shapes}")
        # nominal kw/sigma0 per bin enter as a one-node parameter factor when none are set
        if sets[0].kw is None:
            sets = [s * ScenarioSet.parameters(np.asarray([t["kw"]]), np.asarray([t["sigma0"]]))
                    for s, t in zip(sets, ts)]
        opt = SetpointOptimizer(model, farm, sets[0].n, horizon=len(ts), rate_limited=True,
                                soft_bounds=False)
        wd = np.array([t["wind_direction_deg"] for t in ts])
        res = opt.solve(wd, ws, 0.1, 0.25, sets, tuple(ts[0]["yaw_bounds_deg"]),
                        dt_s=np.ones(len(ts)), setpoint_step_limit_deg=step_limit_deg)
        # one row of set-points per direction bin, also when the horizon has one step
        yaw_kt = np.asarray(res.yaw_deg, float).reshape(len(ts), farm.n_turbines)
        step_expected = np.atleast_1d(np.asarray(res.step_expected_power, float))
        step_baseline = np.atleast_1d(np.asarray(res.step_baseline_power, float))
        for k, t in enumerate(ts):
            base_p = float(step_baseline[k])
            rows += with_correction([dict(
                key=t["key"] + "|rate", strategy=strategy + "_rate", wind_speed_ms=ws,
                wind_direction_deg=wd[k], n_samples=t.get("n_samples"), turbine=name,
                yaw_deg=float(yaw_kt[k, j]),
                expected_power=float(step_expected[k]), baseline_power=base_p,
                expected_gain=float(step_expected[k]) / base_p - 1,
                status=res.status, success=res.success, iterations=res.iterations,
                n_scenarios=sets[k].n) for j, name in enumerate(t["names"])], t)
    return rows


def to_frame(rows: list[dict]) -> pd.DataFrame:
    df = pd.DataFrame(rows)
    return df.sort_values(["strategy", "wind_speed_ms", "wind_direction_deg", "turbine"],
                          ignore_index=True)


def floris_turbulence_intensity(cfg) -> tuple[float, str]:
    """The turbulence intensity a table's df_opt is labelled with, and where it came from:
    the first of ``farm.floris``'s ``flow_field.turbulence_intensities``, else FLORIS's
    default 0.06 (the lifting-line model itself has no turbulence intensity)."""
    if cfg.farm.floris is not None:
        from ..bridges.floris import floris_model

        ti = np.atleast_1d(floris_model(cfg.farm.floris).core.flow_field.turbulence_intensities)
        if ti.size and np.isfinite(ti[0]):
            return float(ti[0]), f"farm.floris {Path(cfg.farm.floris).name}"
    return 0.06, "FLORIS's default (the table was not built for a turbulence intensity)"
