"""The model a table runs, resolved: ``model.fit = "floris"`` replaced by the fitted values,
and where every model value came from (``model.md``).

With ``farm.floris`` and no ``data.kw`` / ``data.sigma0`` given, the table's ``kw``,
``sigma0`` and ``deflection_gain`` are fitted to the FLORIS farm at the table's turbulence
intensity (``casadi_wake.bridges.fit``) before its bins are built; the fit's report
(``fit.md``, ``fit.json``, ``fit.csv``, ``steering_check.csv``) goes beside the table.
"""

from __future__ import annotations

import time
from pathlib import Path

from ..config.schema import RunConfig
from ..wake.model import LiftingLineModel
from .synthesis import farm_from_config, floris_turbulence_intensity

#: the model values a table reports the source of
REPORTED = ("data.kw", "data.sigma0", "model.deflection_gain", "model.power_exponent",
            "model.shear_exponent", "model.rotor_points")


def resolve_fit(cfg: RunConfig) -> tuple[RunConfig, dict, object]:
    """``(cfg, sources, write)``: the configuration with a FLORIS fit's values in place of
    ``model.fit = "floris"`` (unchanged otherwise), ``{key: (value, source)}`` for the keys of
    ``REPORTED``, and ``write(folder)``, which writes ``model.md`` and the fit's report
    there (called with the table's other files, so that a run refused later, say by its
    scheduler, leaves nothing behind)."""
    sources = dict(cfg._sources)
    fit = None
    if cfg.model.fit == "floris":
        from ..bridges.fit import FitDesign, fit_floris
        from ..bridges.floris import floris_model

        t0 = time.perf_counter()
        farm = farm_from_config(cfg)
        ti, _ = floris_turbulence_intensity(cfg)
        fit = fit_floris(floris_model(cfg.farm.floris), LiftingLineModel(**cfg.model.options()),
                         farm, [ti], FitDesign(seed=cfg.seed))
        name = Path(cfg.farm.floris).name
        p = fit.at(ti)
        fitted = cfg.replace(model={"fit": "none", "deflection_gain": p["deflection_gain"]},
                             data={"kw": p["kw"], "sigma0": p["sigma0"]})
        seconds = time.perf_counter() - t0
        for key in ("data.kw", "data.sigma0", "model.deflection_gain"):
            sources[key] = (f"fitted to farm.floris {name} at TI {ti:g} (fit.md; "
                            f"{seconds:.1f} s)")
        cfg = fitted
    values = {"data.kw": cfg.data.kw, "data.sigma0": cfg.data.sigma0,
              "model.deflection_gain": cfg.model.deflection_gain,
              "model.power_exponent": cfg.model.power_exponent,
              "model.shear_exponent": cfg.model.shear_exponent,
              "model.rotor_points": cfg.model.rotor_points}
    out = {k: (values[k], sources.get(k, "the configuration" if k in _stated(cfg, k)
                                       else "the default")) for k in REPORTED}
    source = f"farm.floris {Path(cfg.farm.floris).name}" if fit is not None else None

    def write(folder: Path) -> None:
        (Path(folder) / "model.md").write_text(sources_markdown(out))
        if fit is not None:
            from ..bridges.fit import write_fit

            write_fit(fit, folder, source=source)

    return cfg, out, write


def _stated(cfg: RunConfig, key: str) -> set:
    section, name = key.split(".")
    return {key} if name in getattr(cfg, section).model_fields_set else set()


def sources_markdown(sources: dict) -> str:
    """``model.md``: one line per model value and where it came from."""
    lines = ["# The model's values and where they came from", "",
             "| key | value | source |", "|---|---|---|"]
    for key, (value, source) in sources.items():
        lines.append(f"| `{key}` | {value:.6g} | {source} |")
    return "\n".join(lines) + "\n"
