"""``casadi-wake validate``: calibrate on a training period, predict a test period.

1. Prepare (QC, northing) the training and the test period separately, as a user would.
2. Choose: split the training period into ``folds`` blocks of whole months; fit every
   candidate on the other blocks and predict each block in turn. The candidate calibration
   with the lowest pooled cross-validated **CRPS** of its predictive distribution
   (``casadi_wake.skill.predictive``: point prediction, the method's own variance, a
   discrepancy fitted on the other folds and the bin's sampling noise) is *chosen* (the test
   period is never looked at), and so is whether to apply the static yaw misalignment.
3. Test: fit every method on the whole training period and score it on the test period.

Scored cells are the downstream turbine of each aligned pair within ``window_deg`` of the pair's
bearing at the ``eval_speeds_ms`` bins, where the training period has the same bin (so that
persistence exists). The score is the RMSE of the predicted ``P_down / P_ref``, weighted by the
test bin's sample count (a bin of 2 samples has a sampling error of 0.1-0.3, larger than any
model error, and would otherwise weigh as much as one of 200); the unweighted RMSE and the bias
are reported beside it with the predictive scores (coverage of the 50, 80 and 90 % intervals,
CRPS, PIT), and the noise floor (the weighted rms standard error of the test means
themselves) says how far below it no forecast can go.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..data.binning import BinSpec, bin_scada
from ..data.misalignment import static_misalignment
from ..data.prepare import prepare_scada
from ..data.scada import read_layout
from ..data.stability import solar_elevation_deg
from ..wake.model import LiftingLineModel
from .bintable import BinTable, evaluation_cells
from .methods import METHODS, PeriodData, make_method
from .predictive import discrepancy_var, gaussian_scores, pit

DEFAULT_TRAIN = ("2014-01-01", "2014-09-01")
DEFAULT_TEST = ("2014-09-01", "2015-01-01")
MISALIGNMENT = " + static misalignment"


@dataclass
class Validation:
    cells: pd.DataFrame         # per scored test cell and method
    scores: pd.DataFrame        # per method and pair (pair "all" pools them)
    cv: pd.DataFrame            # per method: cross-validated scores on the training period
    chosen: str                 # the calibration chosen by cross-validation
    misalignment: pd.DataFrame  # static misalignment per turbine, training and test period
    descriptions: dict          # method -> fitted parameters / set-up on the training period
    noise_floor: dict           # rms standard error of the scored test means (weighted, not)
    realisation: str | None     # the tables' per-bin EnKF realisation of the chosen method
    config: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)


def _period_data(clean: pd.DataFrame, farm, spec, column, day_mask) -> PeriodData:
    def table(rows):
        if rows.empty:
            return None
        b = bin_scada(rows, farm, spec, direction_column=column, fit_weibull=False)
        return BinTable.from_bins(b, farm.names) if len(b.conditions) else None

    full = table(clean)
    if full is None:
        raise ValueError("no bin has enough samples in this period")
    return PeriodData(full, table(clean[day_mask]), table(clean[~day_mask]))


def _month_blocks(times: pd.Series, folds: int) -> list[np.ndarray]:
    months = (times.dt.tz_convert("UTC").dt.tz_localize(None) if times.dt.tz is not None
              else times).dt.to_period("M")
    unique = np.array(sorted(months.unique()))
    if folds < 2 or unique.size < folds:
        raise ValueError(f"folds must be between 2 and the {unique.size} training months, "
                         f"got {folds}")
    return [months.isin(block).to_numpy() for block in np.array_split(unique, folds)]


def _offsets(mis: pd.DataFrame, names) -> np.ndarray:
    m = mis.set_index("turbine").reindex(list(names))
    return np.where(m.significant.fillna(False).to_numpy(bool),
                    m.static_misalignment_deg.to_numpy(float), 0.0)


def _shift(data: PeriodData, offset) -> PeriodData:
    return PeriodData(*(None if t is None else t.with_yaw_offset(offset)
                        for t in (data.all, data.day, data.night)))


def _predict_all(names, train: PeriodData, test: PeriodData, model, farm, seed,
                 offset=None, describe=None, variances=None, times=None):
    """Every method fitted on ``train`` and predicting ``test``; ``times[name]``: the wall
    seconds of its fit and predictive distribution."""
    out = {}
    for name in names:
        t0 = time.perf_counter()
        base = name.removesuffix(MISALIGNMENT)
        tr, te = (train, test) if base == name else (_shift(train, offset), _shift(test, offset))
        m = make_method(base, seed).fit(tr, model, farm)
        out[name] = m.predict(te, model, farm)
        if describe is not None:
            describe[name] = m.describe()
        if variances is not None:
            variances[name] = m.predict_var(te, model, farm)
        if times is not None:
            times[name] = time.perf_counter() - t0
    return out


def _se2(table: BinTable) -> np.ndarray:
    """(B, N) the sampling variance of each bin's mean ratio."""
    return table.std ** 2 / np.maximum(table.n[:, None], 1.0)


def _parts(pred, var, table: BinTable, mask):
    """Errors, sampling variances, method variances and weights of the scored cells."""
    e, w = _errors(pred, table, mask)
    return e, _se2(table)[mask], np.broadcast_to(var, mask.shape)[mask], w


def _pscore(pred, var, sig2, table: BinTable, mask) -> dict:
    """RMSE scores and the predictive scores with discrepancy variance ``sig2``."""
    e, se2, v, w = _parts(pred, var, table, mask)
    return {**_stats(e, w), **gaussian_scores(e, np.sqrt(se2 + v + sig2), w)}


def _errors(pred, table: BinTable, mask):
    """Errors (K,) of the scored cells and their weights (the bins' test samples)."""
    return (pred - table.obs)[mask], np.broadcast_to(table.n[:, None], mask.shape)[mask]


def _stats(e: np.ndarray, w: np.ndarray) -> dict:
    if not e.size:
        return dict(n_cells=0, n_samples=0, rmse_weighted=np.nan, rmse=np.nan, bias=np.nan)
    return dict(n_cells=int(e.size), n_samples=int(w.sum()),
                rmse_weighted=float(np.sqrt(np.sum(w * e ** 2) / w.sum())),
                rmse=float(np.sqrt(np.mean(e ** 2))), bias=float(np.mean(e)))


def _score(pred, table: BinTable, mask) -> dict:
    return _stats(*_errors(pred, table, mask))


def _scored_mask(preds: dict, test: BinTable, mask) -> np.ndarray:
    ok = mask & np.isfinite(test.obs)
    for p in preds.values():
        ok &= np.isfinite(p)
    return ok


def validate(scada=None, layout=None, train=DEFAULT_TRAIN, test=DEFAULT_TEST,
             methods=None, folds: int = 4, speeds_ms=(5.0, 7.0, 9.0),
             eval_speeds_ms=(7.0,), window_deg: float = 15.0,
             model: LiftingLineModel | None = None, seed: int = 0, n_boot: int = 100,
             northing: bool = True, floris: bool = True, progress=None) -> Validation:
    """Score candidate calibrations out of sample (see the module docstring).

    ``scada``: path or DataFrame (default: the shipped La Haute Borne 2014 file); ``layout``:
    turbine table with ``latitude``/``longitude`` (default: shipped); ``train``, ``test``:
    ``(start, end)`` UTC; ``methods``: names from ``METHODS`` (FLORIS
    methods need the ``floris`` extra, ``day/night`` a layout with latitude/longitude), or
    None for every method the data and the installation support (the others are listed in
    ``config["not_run"]`` with the reason); ``speeds_ms``: bin centres (m/s) fitted;
    ``eval_speeds_ms``: bin centres scored; ``window_deg``: scored half-window around each
    pair's bearing (deg); ``n_boot``: bootstrap draws of the static misalignment;
    ``northing``: calibrate the direction frame per period; ``floris``: False leaves the
    FLORIS baselines out of the default methods; ``folds``: blocks of training months of
    the cross-validation that chooses the method (>= 2); ``model``: the lifting-line model
    (default: the utility settings, ``power_exponent`` 2); ``seed``: seed of every draw;
    ``progress``: a progress callback or None."""
    t0 = time.perf_counter()
    say = progress or (lambda msg: None)
    table, farm = read_layout(layout)
    not_run = {}
    if methods is None:
        methods = list(METHODS)
        if not {"latitude", "longitude"} <= set(table.columns):
            not_run["day/night"] = "the layout has no latitude/longitude columns"
        try:
            import floris as _floris  # noqa: F401
            why = None if floris else "not asked for (--no-floris)"
        except ImportError:
            why = "FLORIS is not installed (the floris extra)"
        if why:
            not_run.update({m: why for m in methods if m.startswith("floris")})
        methods = [m for m in methods if m not in not_run]
    methods = list(dict.fromkeys(methods))
    for name in methods:
        make_method(name)
    if "persistence" not in methods:
        methods.insert(0, "persistence")
    for label, period in (("train", train), ("test", test)):
        start, end = (pd.Timestamp(x) for x in period)
        if not start < end:
            raise ValueError(f"{label} period must be (start, end) with start < end, got "
                             f"{tuple(period)}")
    months = pd.period_range(pd.Timestamp(train[0]), pd.Timestamp(train[1]) - pd.Timedelta(
        "1s"), freq="M").size
    if not 2 <= folds <= months:
        raise ValueError(f"folds must be between 2 and the {months} training months, got "
                         f"{folds}")
    if pd.Timestamp(train[1]) > pd.Timestamp(test[0]):
        raise ValueError(f"the test period {tuple(test)} must start after the training period "
                         f"{tuple(train)} ends")
    model = model or LiftingLineModel(ct=0.75, power_exponent=2.0, negative_kw="allow")
    if "day/night" in methods and not {"latitude", "longitude"} <= set(table.columns):
        raise ValueError("method 'day/night' needs latitude and longitude columns in the layout")
    lat = float(table.latitude.mean()) if "latitude" in table else 0.0
    lon = float(table.longitude.mean()) if "longitude" in table else 0.0
    spec = BinSpec(speed_centres_ms=tuple(speeds_ms))
    prep = {}
    for label, period in (("train", train), ("test", test)):
        say(f"preparing the {label} period {period[0]} .. {period[1]}")
        prep[label] = prepare_scada(scada, farm, table, time_range=tuple(period),
                                    northing=northing, what=f"{label} period")
    col = prep["train"].direction_column

    def day_mask(clean):
        return solar_elevation_deg(clean.time, lat, lon) > 0.0

    clean_tr = prep["train"].clean
    data_tr = _period_data(clean_tr, farm, spec, col, day_mask(clean_tr))
    data_te = _period_data(prep["test"].clean, farm, spec, col, day_mask(prep["test"].clean))
    timings = {"prepare_s": time.perf_counter() - t0}

    # --- choose by cross-validation over blocks of training months
    t1 = time.perf_counter()
    candidates = [m for m in methods if make_method(m).kind == "calibration"]
    cv_rows, cv_preds, cv_vars = [], {m: [] for m in methods}, {m: [] for m in methods}
    blocks = _month_blocks(pd.to_datetime(clean_tr.time, utc=True), folds)
    fold_data = []
    for k, held in enumerate(blocks):
        say(f"cross-validation fold {k + 1}/{folds}")
        part_tr = clean_tr[~held]
        fit = _period_data(part_tr, farm, spec, col, day_mask(part_tr))
        out = _period_data(clean_tr[held], farm, spec, col, day_mask(clean_tr[held]))
        fold_data.append((fit, out))
        fvars: dict = {}
        preds = _predict_all(methods, fit, out, model, farm, seed, variances=fvars)
        mask, _ = evaluation_cells(out.all, farm, eval_speeds_ms, window_deg)
        ok = _scored_mask(preds, out.all, mask)
        for name in methods:
            cv_preds[name].append((preds[name], out.all, ok))
            cv_vars[name].append(fvars[name])
            cv_rows.append(dict(method=name, fold=k + 1, **_score(preds[name], out.all, ok)))
    cv = _pooled_cv(cv_preds, cv_vars)
    # chosen by the cross-validated CRPS of its predictive distribution (RMSE beside it)
    best = min(candidates, key=lambda m: cv.loc[m, "crps"]) if candidates else \
        "persistence"
    # the static misalignment: applied only if it improves the chosen method in CV as well
    variant = best + MISALIGNMENT
    var_preds = []
    for k, (fit, out) in enumerate(fold_data):
        offset = _offsets(static_misalignment(fit.all.bins.samples, farm, n_boot=n_boot,
                                              seed=seed + k), farm.names)
        vv: dict = {}
        p = _predict_all([variant], fit, out, model, farm, seed, offset=offset,
                         variances=vv)[variant]
        var_preds.append((p, out.all, cv_preds[best][k][2] & np.isfinite(p)))
        cv_vars.setdefault(variant, []).append(vv[variant])
        cv_rows.append(dict(method=variant, fold=k + 1, **_score(p, out.all,
                                                                 var_preds[-1][2])))
    cv_preds[variant] = var_preds
    cv = _pooled_cv(cv_preds, cv_vars)
    chosen = variant if cv.loc[variant, "crps"] < cv.loc[best, "crps"] else best
    cv = cv.join(pd.DataFrame(cv_rows).pivot(index="method", columns="fold",
                                             values="rmse_weighted").add_prefix("fold_"))
    timings["cross_validation_s"] = time.perf_counter() - t1

    # --- test
    t1 = time.perf_counter()
    say("fitting on the whole training period and predicting the test period")
    mis_tr = static_misalignment(data_tr.all.bins.samples, farm, n_boot=n_boot, seed=seed)
    mis_te = static_misalignment(data_te.all.bins.samples, farm, n_boot=n_boot, seed=seed)
    descriptions: dict = {}
    realisation = None
    if best.startswith("shrunk k="):      # what the lookup tables fit: the EnKF of the targets
        realisation = "shrunk EnKF k=" + best.split("=", 1)[1] + chosen[len(best):]
    names = methods + [variant] + ([realisation] if realisation else [])
    tvars: dict = {}
    fit_s: dict = {}
    preds = _predict_all(names, data_tr, data_te, model, farm, seed,
                         offset=_offsets(mis_tr, farm.names), describe=descriptions,
                         variances=tvars, times=fit_s)
    mask, pairs = evaluation_cells(data_te.all, farm, eval_speeds_ms, window_deg)
    ok = _scored_mask(preds, data_te.all, mask)
    te = data_te.all
    floor = _stats(*_errors(te.obs + te.std / np.sqrt(te.n[:, None]), te, ok))
    noise = dict(weighted=floor["rmse_weighted"], unweighted=floor["rmse"])
    rows = []
    sig2 = {name: _discrepancy(cv_preds, cv_vars, name) for name in names}
    if realisation:          # not cross-validated itself: its parent's discrepancy
        sig2[realisation] = sig2[chosen]
    for name in names:
        for pr in pairs.itertuples():
            rows.append(dict(method=name, up=pr.up, down=pr.down, spacing_d=pr.spacing_d,
                             bearing_deg=pr.bearing_deg,
                             **_pscore(preds[name], tvars[name], sig2[name], te, ok & pr.mask)))
        rows.append(dict(method=name, up="all", down="all", spacing_d=np.nan,
                         bearing_deg=np.nan, **_pscore(preds[name], tvars[name], sig2[name],
                                                       te, ok)))
    scores = pd.DataFrame(rows)
    scores["discrepancy_sd"] = [np.sqrt(sig2[m]) for m in scores.method]
    scores["fit_time_s"] = [fit_s[m] for m in scores.method]
    cells = _cells(preds, te, ok, pairs, tvars, sig2)
    timings["test_s"] = time.perf_counter() - t1
    timings["total_s"] = time.perf_counter() - t0
    mis = pd.concat([mis_tr.assign(period="train"), mis_te.assign(period="test")],
                    ignore_index=True)
    config = dict(train=list(train), test=list(test), methods=names, folds=folds,
                  speeds_ms=list(speeds_ms), eval_speeds_ms=list(eval_speeds_ms),
                  window_deg=window_deg, model=model.options(), seed=seed, n_boot=n_boot,
                  site_latitude_deg=lat, site_longitude_deg=lon, northing=northing,
                  not_run=not_run, n_untrained_test_cells=int((mask & np.isfinite(te.obs)).sum() - ok.sum()))
    return Validation(cells, scores, cv.reset_index(), chosen, mis, descriptions, noise,
                      realisation, config, timings)


def _fold_parts(cv_preds, cv_vars, name):
    return [_parts(p, v, t, m) for (p, t, m), v in zip(cv_preds[name], cv_vars[name])]


def _discrepancy(cv_preds, cv_vars, name, leave_out=None) -> float:
    """A method's discrepancy variance from its cross-validated errors (all folds, or all but
    ``leave_out``); 0 for a method that was not cross-validated (the tables' realisation
    takes its parent's, see ``validate``)."""
    if name not in cv_preds or name not in cv_vars:
        return 0.0
    parts = [p for k, p in enumerate(_fold_parts(cv_preds, cv_vars, name)) if k != leave_out]
    if not parts:
        return 0.0
    sig2 = discrepancy_var(*(np.concatenate([p[i] for p in parts]) for i in range(4)))
    return 0.0 if not np.isfinite(sig2) else sig2


def _pooled_cv(cv_preds: dict, cv_vars: dict | None = None) -> pd.DataFrame:
    """Per method: the pooled cross-validated RMSE scores and, with ``cv_vars``, the pooled
    predictive scores of every fold with the discrepancy fitted on the other folds."""
    rows = {}
    for name, parts in cv_preds.items():
        ew = [_errors(*part) for part in parts]
        rows[name] = _stats(np.concatenate([e for e, _ in ew]),
                            np.concatenate([w for _, w in ew]))
        if cv_vars is not None and len(cv_vars.get(name, [])) == len(parts):
            fp = _fold_parts(cv_preds, cv_vars, name)
            sd = [np.sqrt(se2 + v + _discrepancy(cv_preds, cv_vars, name, k))
                  for k, (e, se2, v, w) in enumerate(fp)]
            rows[name].update(gaussian_scores(np.concatenate([p[0] for p in fp]),
                                              np.concatenate(sd),
                                              np.concatenate([p[3] for p in fp])))
            rows[name]["discrepancy_sd"] = float(np.sqrt(_discrepancy(cv_preds, cv_vars,
                                                                      name)))
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("method")


def _cells(preds: dict, te: BinTable, ok, pairs, variances=None, sig2=None) -> pd.DataFrame:
    b, j = np.nonzero(ok)
    ws = te.keys.get_level_values(0).to_numpy()[b]
    wd = te.keys.get_level_values(1).to_numpy()[b]
    names = np.asarray(te.names)
    pair_of = []
    for bi, ji in zip(b, j):
        ups = [pr.up for pr in pairs.itertuples() if pr.mask[bi, ji]]
        pair_of.append(";".join(ups))
    base = pd.DataFrame(dict(wind_speed_ms=ws, wind_direction_deg=wd, turbine=names[j],
                             upstream=pair_of, n=te.n[b].astype(int),
                             direction_mean_deg=te.direction_deg[b], observed=te.obs[b, j],
                             observed_se=te.std[b, j] / np.sqrt(te.n[b])))
    se2 = _se2(te)[b, j]
    frames = []
    for name, p in preds.items():
        var = np.zeros_like(se2) if variances is None else \
            np.broadcast_to(variances[name], ok.shape)[b, j]
        sd = np.sqrt(se2 + var + (0.0 if sig2 is None else sig2[name]))
        err = p[b, j] - te.obs[b, j]
        frames.append(base.assign(method=name, predicted=p[b, j], error=err, predictive_sd=sd,
                                  pit=pit(err, sd)))
    return pd.concat(frames, ignore_index=True)


def write_validation(val: Validation, out) -> None:
    """Write a validation's files into the folder ``out``: ``summary.md``,
    ``validation.csv``, ``scores.csv``, ``cross_validation.csv``, ``misalignment.csv``,
    ``predicted_vs_observed.png``, ``pit.png`` and ``metadata.json``.

    Parameters
    ----------
    val : Validation
        The result of ``validate``.
    out : str or Path
        The folder (``casadi-wake validate`` passes the staged folder it owns).
    """
    from ..runs.metadata import write_metadata
    from .report import plot_pit, plot_predicted_vs_observed, summary_markdown

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    val.cells.to_csv(out / "validation.csv", index=False)
    val.scores.to_csv(out / "scores.csv", index=False)
    val.cv.to_csv(out / "cross_validation.csv", index=False)
    val.misalignment.to_csv(out / "misalignment.csv", index=False)
    plot_predicted_vs_observed(val, out / "predicted_vs_observed.png")
    plot_pit(val, out / "pit.png")
    (out / "summary.md").write_text(summary_markdown(val))
    write_metadata(out, config={**val.config, "chosen": val.chosen, "timings": val.timings},
                   seeds={"enkf_and_bootstrap": val.config["seed"]}, command="validate")
