"""Predictors of a period's binned power ratios: baselines and candidate calibrations.

Every method is fitted on a training period (``Method.fit``) and predicts the ratios
``P_j / P_ref`` (B, N) of another period's bins with *that* period's bin conditions (mean
direction, mean speed, vane means) where it can (``Method.predict``):

``persistence``
    the training period's bin means (NaN for a bin the training period lacks).
``no wake``
    1 everywhere.
``shared`` / ``per-turbine``
    one ``(kw, sigma0)`` pair for the farm / one per turbine, least squares over all training
    bins (every speed and direction), each bin weighted by its sample count.
``day/night``
    ``per-turbine`` fitted separately on daytime and night-time samples (sun above or below
    the horizon, a stability proxy: the SCADA has no turbulence channel); a bin is predicted
    as the sample-weighted mix of its day and night parts.
``per-bin EnKF``
    the calibration the tables used before: one deterministic EnKF fit per training bin
    (``kw``, ``sigma0`` per turbine), evaluated at the test bin's conditions.
``shrunk k=K``
    ``per-turbine`` plus the training bin's residual shrunk by ``n / (n + K)`` (an empirical-
    Bayes compromise between the pooled fit and the bin's own mean; ``n`` training samples).
``shrunk EnKF k=K``
    the per-bin EnKF fitted to the ``shrunk k=K`` targets: the lookup tables' realisation of
    ``shrunk k=K`` (``data.shrinkage_samples = K``).
``posterior``
    the MCMC posterior of farm-wide ``kw``, ``sigma0`` and a model-inadequacy sd (emcee).
``floris TI=X %``
    FLORIS 4 defaults (GCH/Gauss, its NREL 5 MW turbine, layout scaled to its rotor in
    diameters) at turbulence intensity X; ``floris fitted`` picks X on the training period.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ..runs.cache import model_key
from ..estimation.pooling import at_bounds, fit_pooled, reference_ratios, shrink_weights
from ..wake.model import LiftingLineModel
from .bintable import BinTable

FLORIS_TI_GRID = (0.04, 0.06, 0.08, 0.10, 0.12, 0.15, 0.20, 0.25)


@dataclass
class PeriodData:
    """A period's bins: all samples, and its daytime and night-time samples apart."""

    all: BinTable
    day: BinTable | None = None
    night: BinTable | None = None
    fits: dict = field(default_factory=dict, repr=False)   # pooled fits made on these bins


def model_ratios(model: LiftingLineModel, farm, table: BinTable, kw, sigma0,
                 smear: bool = True) -> np.ndarray:
    """Model ``P_j / P_ref`` (B, N) at the table's bin conditions, averaged over the bin's
    direction spread (``smear``); ``kw``, ``sigma0`` (N,) or (B, N)."""
    return reference_ratios(model, farm, table.direction_deg, table.speed_ms, table.yaw_deg,
                            table.ref, kw, sigma0, table.direction_sd_deg if smear else None)


class Method:
    name = "?"
    kind = "calibration"          # or "baseline"

    def fit(self, train: PeriodData, model, farm) -> "Method":
        return self

    def predict(self, test: PeriodData, model, farm) -> np.ndarray:
        raise NotImplementedError

    def describe(self) -> str:
        return ""

    def predict_var(self, test: PeriodData, model, farm) -> np.ndarray:
        """(B, N) the method's own predictive variance of each test cell (0: a point fit; the
        discrepancy and the test bin's noise are added by ``casadi_wake.skill.predictive``)."""
        return np.zeros_like(test.all.obs)


class Persistence(Method):
    name, kind = "persistence", "baseline"

    def fit(self, train, model, farm):
        self.train = train.all
        return self

    def predict(self, test, model, farm):
        return test.all.align(self.train, self.train.obs)

    def predict_var(self, test, model, farm):
        """The training bin's standard error squared (its mean is the forecast)."""
        t = self.train
        return test.all.align(t, t.std ** 2 / np.maximum(t.n[:, None], 1.0))


class NoWake(Method):
    name, kind = "no wake", "baseline"

    def predict(self, test, model, farm):
        return np.ones_like(test.all.obs)


class Pooled(Method):
    def __init__(self, shared: bool):
        self.shared = shared
        self.name = "shared" if shared else "per-turbine"

    def fit(self, train, model, farm):
        # per-turbine and every shrunk k share one pooled fit of the same bins
        key = ("pooled", self.shared, model_key(model))
        if key not in train.fits:
            t = train.all
            train.fits[key] = fit_pooled(model, farm, t.direction_deg, t.speed_ms, t.yaw_deg,
                                         t.ref, t.obs, t.n, self.shared, t.direction_sd_deg)
        self.kw, self.sigma0 = train.fits[key]
        return self

    def predict(self, test, model, farm):
        return model_ratios(model, farm, test.all, self.kw, self.sigma0)

    def describe(self):
        text = ("kw " + " ".join(f"{k:.3f}" for k in np.unique(self.kw)) if self.shared else
                "kw " + ", ".join(f"{k:.3f}" for k in self.kw) + "; sigma0 " + ", ".join(
                    f"{s:.3f}" for s in self.sigma0))
        pinned = at_bounds(self.kw, self.sigma0)
        return text + (f" (**at a bound**: {'; '.join(pinned)})" if pinned else "")


class DayNight(Method):
    name = "day/night"

    def fit(self, train, model, farm):
        if train.day is None or train.night is None:
            raise ValueError("day/night needs the period's day and night bins")
        self.day = Pooled(False).fit(PeriodData(train.day), model, farm)
        self.night = Pooled(False).fit(PeriodData(train.night), model, farm)
        return self

    def predict(self, test, model, farm):
        t = test.all
        out = np.zeros_like(t.obs)
        weight = np.zeros((t.size, 1))
        for part, fitted in ((test.day, self.day), (test.night, self.night)):
            if part is None:
                continue
            pred = t.align(part, fitted.predict(PeriodData(part), model, farm))
            n = t.align(part, part.n[:, None])
            use = np.isfinite(pred[:, :1]) & np.isfinite(n)
            out += np.where(use, np.nan_to_num(pred) * np.nan_to_num(n), 0.0)
            weight += np.where(use, np.nan_to_num(n), 0.0)
        with np.errstate(invalid="ignore"):
            return np.where(weight > 0, out / np.where(weight > 0, weight, 1.0), np.nan)

    def describe(self):
        return f"day: {self.day.describe()}; night: {self.night.describe()}"


class PerBinEnKF(Method):
    """One deterministic EnKF fit per training bin; with ``k``, of the bin targets shrunk
    toward the per-turbine pooled fit (what the lookup tables use with
    ``data.shrinkage_samples = k``)."""

    def __init__(self, seed: int = 0, k: float | None = None):
        self.seed, self.k = seed, k
        self.name = "per-bin EnKF" if k is None else f"shrunk EnKF k={k:g}"

    def fit(self, train, model, farm):
        from dataclasses import replace

        from ..estimation.calibration import fit_bins
        from ..estimation.pooling import shrink_power_table

        binned = train.all.bins
        if self.k is not None:
            power, self.pooled = shrink_power_table(model, farm, binned.power,
                                                    binned.conditions, self.k)
            binned = replace(binned, power=power)
        bins, _, _, _ = fit_bins(model, farm, binned, n_scenarios=1, seed=self.seed)
        names = list(farm.names)
        piv = bins.pivot_table(index=["wind_speed_ms", "wind_direction_deg"],
                               columns="turbine", values=["kw", "sigma0"])
        self.train = train.all
        self.kw = piv["kw"][names].reindex(train.all.keys).to_numpy(float)
        self.sigma0 = piv["sigma0"][names].reindex(train.all.keys).to_numpy(float)
        return self

    def predict(self, test, model, farm):
        kw = test.all.align(self.train, self.kw)
        sg = test.all.align(self.train, self.sigma0)
        have = np.isfinite(kw).all(1) & np.isfinite(sg).all(1)
        out = np.full_like(test.all.obs, np.nan)
        if have.any():
            sub = test.all.subset(have)
            # the per-bin fit was made at the bin's mean direction: evaluated the same way
            out[have] = model_ratios(model, farm, sub, kw[have], sg[have], smear=False)
        return out


class Shrunk(Method):
    def __init__(self, k: float, shared: bool = False):
        self.k, self.pooled = float(k), Pooled(shared)
        self.name = f"shrunk k={k:g}"

    def fit(self, train, model, farm):
        self.pooled.fit(train, model, farm)
        self.train = train.all
        self.resid = train.all.obs - self.pooled.predict(train, model, farm)
        self.weight = shrink_weights(train.all.n, self.k)[:, None]
        return self

    def predict(self, test, model, farm):
        base = self.pooled.predict(test, model, farm)
        shift = test.all.align(self.train, self.weight * self.resid)
        return base + np.nan_to_num(shift)

    def describe(self):
        return f"pooled {self.pooled.describe()}"


class Floris(Method):
    kind = "baseline"

    def __init__(self, ti: float | None = 0.06, config="defaults"):
        self.ti, self.config, self.fitted = ti, config, ti is None
        self.name = "floris fitted" if ti is None else f"floris TI={100 * ti:g} %"
        self._fm = None

    def _model(self, farm):
        if self._fm is None:
            try:
                from floris import FlorisModel
            except ImportError as exc:  # pragma: no cover - depends on the environment
                raise ValueError("the FLORIS baseline needs FLORIS 4.x: pip install "
                                 "'casadi-wake[floris]'") from exc
            fm = FlorisModel(self.config)
            turbine = fm.core.farm.turbine_definitions[0]
            self.diameter_m = float(turbine["rotor_diameter"])
            self.turbine = str(turbine.get("turbine_type", "?"))
            scale = self.diameter_m / farm.diameter_m
            fm.set(layout_x=farm.x_m * scale, layout_y=farm.y_m * scale)
            self._fm = fm
        return self._fm

    def _ratios(self, table: BinTable, farm, ti: float) -> np.ndarray:
        fm = self._model(farm)
        fm.set(wind_directions=table.direction_deg, wind_speeds=table.speed_ms,
               turbulence_intensities=np.full(table.size, ti),
               yaw_angles=np.clip(table.yaw_deg, -60.0, 60.0))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fm.run()
        p = np.asarray(fm.get_turbine_powers(), float)
        return p / p[np.arange(table.size), table.ref][:, None]

    def fit(self, train, model, farm):
        if self.fitted:
            t = train.all
            ok = np.isfinite(t.obs)
            scores = [np.nansum(t.n[:, None] * ok * (self._ratios(t, farm, ti) - t.obs) ** 2)
                      for ti in FLORIS_TI_GRID]
            self.ti = FLORIS_TI_GRID[int(np.argmin(scores))]
        return self

    def predict(self, test, model, farm):
        return self._ratios(test.all, farm, self.ti)

    def describe(self):
        return (f"FLORIS defaults, turbine {getattr(self, 'turbine', '?')} (layout scaled to its "
                f"{getattr(self, 'diameter_m', float('nan')):.2f} m rotor), TI {100 * self.ti:g} %"
                + (" (chosen on the training period from "
                   + ", ".join(f"{100 * t:g}" for t in FLORIS_TI_GRID) + " %)"
                   if self.fitted else ""))


class PosteriorMethod(Method):
    """The MCMC posterior of farm-wide ``(kw, sigma0)`` with a model-inadequacy term
    (``casadi_wake.estimation.posterior``): predicts the mean over posterior draws, with
    their spread plus the inadequacy variance as its own predictive variance."""

    name = "posterior"

    def __init__(self, seed: int = 0, n_draws: int = 40):
        self.seed, self.n_draws = seed, n_draws

    def fit(self, train, model, farm):
        from ..estimation.posterior import sample_posterior

        t = train.all
        self.post = sample_posterior(model, farm, t.direction_deg, t.speed_ms, t.yaw_deg, t.ref,
                                     t.obs, t.std ** 2 / np.maximum(t.n[:, None], 1.0),
                                     t.direction_sd_deg, n_walkers=12, n_steps=300,
                                     burn=150, thin=3, seed=self.seed)
        rng = np.random.default_rng(self.seed)
        self.draws = self.post.samples_s3[rng.choice(self.post.samples_s3.shape[0],
                                                     self.n_draws, replace=False)]
        return self

    def _draw_ratios(self, test, model, farm):
        key = id(test.all)
        if getattr(self, "_cache_key", None) != key:
            n = farm.n_turbines
            self._cache = np.array([model_ratios(model, farm, test.all, np.full(n, d[0]),
                                                 np.full(n, d[1])) for d in self.draws])
            self._cache_key = key
        return self._cache

    def predict(self, test, model, farm):
        return self._draw_ratios(test, model, farm).mean(0)

    def predict_var(self, test, model, farm):
        return self._draw_ratios(test, model, farm).var(0) + np.mean(self.draws[:, 2] ** 2)

    def describe(self):
        iv = self.post.interval(0.9)
        return (f"MCMC (emcee, {self.post.config['n_walkers']} walkers x "
                f"{self.post.config['n_steps']} steps, {self.post.time_s:.0f} s, acceptance "
                f"{self.post.acceptance:.2f}): kw {np.median(self.post.kw):.3f} "
                f"[{iv[0, 0]:.3f}, {iv[0, 1]:.3f}], sigma0 {np.median(self.post.sigma0):.3f} "
                f"[{iv[1, 0]:.3f}, {iv[1, 1]:.3f}], model inadequacy sd "
                f"{np.median(self.post.sigma_d):.3f} [{iv[2, 0]:.3f}, {iv[2, 1]:.3f}] (90 %)")


SHRINK_GRID = (10.0, 30.0, 100.0, 300.0)
METHODS = ("persistence", "no wake", "shared", "per-turbine", "day/night", "per-bin EnKF",
           *(f"shrunk k={k:g}" for k in SHRINK_GRID), "posterior", "floris TI=6 %",
           "floris fitted")
"""The methods ``validate`` can score: baselines, candidate calibrations and FLORIS."""


def make_method(name: str, seed: int = 0) -> Method:
    """A fresh, unfitted method by name.

    Parameters
    ----------
    name : str
        One of ``METHODS`` (``"persistence"``, ``"shrunk k=30"``, ``"posterior"``, ...).
    seed : int
        Seed of the method's random draws (EnKF ensembles, posterior chains).
    """
    if name == "persistence":
        return Persistence()
    if name == "no wake":
        return NoWake()
    if name in ("shared", "per-turbine"):
        return Pooled(name == "shared")
    if name == "day/night":
        return DayNight()
    if name == "posterior":
        return PosteriorMethod(seed)
    if name == "per-bin EnKF":
        return PerBinEnKF(seed)
    if name.startswith("shrunk EnKF k="):
        return PerBinEnKF(seed, float(name.split("=", 1)[1]))
    if name.startswith("shrunk k="):
        return Shrunk(float(name.split("=", 1)[1]))
    if name == "floris fitted":
        return Floris(None)
    if name.startswith("floris TI="):
        return Floris(float(name.split("=", 1)[1].rstrip(" %")) / 100.0)
    raise ValueError(f"unknown method {name!r}; methods {list(METHODS)}")
