"""Mutation testing with mutmut 3, a module at a time with the tests that exercise it, in a
scratch copy of the project (the working tree is never touched), and a committed report.

    python tools/mutation.py                       # every module of MODULES
    python tools/mutation.py --only pairing tracking
    python tools/mutation.py --report-only         # rewrite the report from earlier runs

For each module a scratch folder ``--work/<name>/`` gets ``src/``, ``tests/``, ``examples/``,
``studies/``, ``tools/``, ``results/`` and a ``pyproject.toml`` whose ``[tool.mutmut]`` mutates that module
only and selects its test files; ``mutmut run`` (its fork isolation, its per-mutant test selection from a stats
run, its CPU-time timeouts) writes the verdicts, read back from mutmut's own ``.meta`` files.
A mutant whose change cannot alter any output is listed in :data:`EQUIVALENT` with the
reason, never given a test. A module with more mutants than a bounded run allows (``SAMPLE``)
runs a seeded random draw of them, and its killed share is an estimate with a 95 % interval. Writes ``results/mutation/summary.md`` (per module: tried,
killed, timed out, survived, equivalent, the score) and ``results/mutation/<name>.md`` (each
survivor's diff and, for an equivalent one, why).

Each module's verdicts are kept in ``results/mutation/records/<name>.json`` (mutant name ->
mutmut exit code, the survivors' diffs, the sha256 of the source that was mutated, the test
files), so that the report can be written again and ``--survivors`` rerun on another machine
without running the whole module again; a record is reused only while its module's source
still has that sha256. A module run before records were kept has its row carried over from
the committed summary (said so in the report) until it is run again.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

#: name -> (module under src/, the test files that exercise it)
MODULES = {
    "pairing": ("casadi_wake/closedloop/pairing.py", ["tests/test_closed_loop_parts.py"]),
    "tracking": ("casadi_wake/estimation/tracking.py", ["tests/test_filter_equations.py"]),
    "predictive": ("casadi_wake/skill/predictive.py", ["tests/test_scores_by_hand.py",
                                                       "tests/test_predictive.py"]),
    "pooling": ("casadi_wake/estimation/pooling.py", ["tests/test_scores_by_hand.py",
                                                     "tests/test_pooling_by_hand.py"]),
    "turbine": ("casadi_wake/wake/turbine.py", ["tests/test_turbine.py",
                                               "tests/test_turbine_contract.py"]),
    "windrose": ("casadi_wake/energy/windrose.py", ["tests/test_energy.py",
                                                   "tests/test_windrose_contract.py"]),
    "aep": ("casadi_wake/energy/aep.py", ["tests/test_energy.py", "tests/test_aep_contract.py",
                                          "tests/test_independent_checks.py"]),
    # test_posterior.py's coverage study (a minute of MCMC) is left out: run per mutant it
    # would take hours; the intervals' tests check the sampler's bookkeeping by hand
    "posterior": ("casadi_wake/estimation/posterior.py", ["tests/test_intervals_by_hand.py",
                                                         "tests/test_posterior_likelihood.py"]),
    "steering": ("casadi_wake/estimation/steering.py", ["tests/test_steering_by_hand.py",
                                                       "tests/test_intervals_by_hand.py",
                                                       "tests/test_closed_loop_earns.py"]),
    "campaign": ("casadi_wake/control/campaign.py", ["tests/test_campaign_by_hand.py",
                                                    "tests/test_closed_loop_earns.py"]),
    "geometry": ("casadi_wake/wake/geometry.py", ["tests/test_geometry_by_hand.py",
                                                 "tests/test_pairs.py", "tests/test_reference.py",
                                                 "tests/test_independent_checks.py",
                                                 "tests/test_fidelity.py"]),
    "bintable": ("casadi_wake/skill/bintable.py", ["tests/test_bintable_by_hand.py",
                                                  "tests/test_independent_checks.py"]),
    "methods": ("casadi_wake/skill/methods.py", ["tests/test_methods_by_hand.py",
                                                "tests/test_independent_checks.py",
                                                "tests/test_bounds_flag.py"]),
    "study": ("casadi_wake/skill/study.py", ["tests/test_study_by_hand.py",
                                            "tests/test_skill.py"]),
    # the summary's sentences and the figures, checked in test_study_by_hand.py against the
    # validation's numbers (test_skill.py reaches them only through a CLI smoke run)
    "report": ("casadi_wake/skill/report.py", ["tests/test_study_by_hand.py"]),
    "outputs": ("casadi_wake/runs/outputs.py", ["tests/test_outputs_by_hand.py",
                                               "tests/test_commit_journal_by_hand.py",
                                               "tests/test_crafted_folders.py",
                                               "tests/test_outputs.py"]),
    "floris": ("casadi_wake/bridges/floris.py", ["tests/test_floris_bridge_by_hand.py",
                                                "tests/test_floris_bridge.py",
                                                "tests/test_independent_checks.py",
                                                "tests/test_like_for_like.py"]),
    "peers": ("casadi_wake/closedloop/peers.py", ["tests/test_peers_by_hand.py",
                                                 "tests/test_closed_loop_parts.py",
                                                 "tests/test_closed_loop_earns.py"]),
    "planning": ("casadi_wake/closedloop/planning.py", ["tests/test_planning_by_hand.py",
                                                       "tests/test_closed_loop_parts.py",
                                                       "tests/test_closed_loop_earns.py"]),
    # tests/test_closed_loop.py is left out: its runs start Dask clusters, which hang in
    # mutmut's forked workers
    "setup": ("casadi_wake/closedloop/setup.py", ["tests/test_setup_by_hand.py",
                                                 "tests/test_closed_loop_parts.py"]),
}

#: the folders a scratch copy holds (tests run examples and studies as scripts and read the
#: committed results)
COPIED = ("src", "tests", "examples", "studies", "tools", "results")

#: name -> mutants drawn at random (seeded) where running every mutant does not fit a bounded
#: time on a 2-core machine; the score is then an estimate, reported with its 95 % interval
SAMPLE = {"steering": 80, "geometry": 80, "methods": 60, "study": 60, "report": 60,
          "outputs": 80, "floris": 80, "peers": 80, "planning": 60}
SAMPLE_SEED = 0

#: mutant name -> why its change cannot alter any output (reviewed by hand)
_NONE_IS_MISSING = ("the default of a missing turbulence-intensity column becomes None instead "
                    "of NaN: pandas treats both as missing, in the groupby (dropna=False) and "
                    "in the output column, so every row and value is the same")
_FALSY = ("pandas' groupby reads None as False for this flag (it tests the flag's truth), so "
          "the groups and their order are the same")
EQUIVALENT: dict[str, str] = {
    "casadi_wake.closedloop.pairing.x_paired_table__mutmut_16": _NONE_IS_MISSING,
    "casadi_wake.closedloop.pairing.x_paired_table__mutmut_18": _NONE_IS_MISSING,
    "casadi_wake.closedloop.pairing.x_paired_table__mutmut_34": _FALSY + " (sort=None)",
    "casadi_wake.closedloop.pairing.x_paired_table__mutmut_35": _FALSY + " (dropna=None)",
}
_T = "casadi_wake.estimation.tracking.xǁ"
_DTYPE = ("np.asarray(x, float) made np.asarray(x): every input here is numeric and every "
          "use promotes it to float (a log, a sum with float draws), so the numbers are the "
          "same")
_CENTRED = ("the members' predictions are centred (ha sums to zero over the members), so "
            "shifting xa by any constant leaves the cross-covariance xa^T ha unchanged")
_SYMMETRIC = ("the Gauss-Hermite nodes and weights are symmetric about zero, so flipping "
              "their sign (or transposing the 2-D grid, whose weights are an outer product) "
              "gives the same set of scenarios in another order; every use is a weighted sum")
EQUIVALENT.update({
    **{f"{_T}ParameterFilterǁ__post_init____mutmut_{i}": _DTYPE for i in (8, 10, 15, 17)},
    **{f"{_T}ParameterFilterǁforecast__mutmut_{i}": _DTYPE for i in (4, 6)},
    **{f"{_T}ParameterFilterǁanalyse__mutmut_{i}": _DTYPE
       for i in (3, 5, 9, 11, 28, 30, 102, 104)},
    **{f"{_T}TrackingSettingsǁ__post_init____mutmut_{i}": _DTYPE for i in (14, 16, 38, 40)},
    **{f"{_T}ParameterFilterǁanalyse__mutmut_{i}": _CENTRED for i in (51, 52)},
    **{f"{_T}ParameterFilterǁscenarios__mutmut_{i}": _SYMMETRIC for i in (36, 60, 72)},
    f"{_T}ParameterFilterǁscenarios__mutmut_43": (
        "the 1e-12 ridge added to a covariance of order 1e-2 only keeps eigh stable; its "
        "sign moves the scenarios by 1e-10 relative"),
    f"{_T}ParameterFilterǁscenarios__mutmut_65": (
        "reshape(2, -2) is numpy's reshape(2, -1): any negative size is the one inferred"),
})
_P = "casadi_wake.skill.predictive.x_"
_BRACKET = ("the upper end of the bounded search for the discrepancy's sd: the CRPS minimum "
            "lies well inside either bracket (the fit is tested on a known spread), so the "
            "same sd is found")
_SCIPY = ("scipy's minimize_scalar takes a bounded search for this call either way (bounds "
          "given; the method name is read case-insensitively; an unknown option is only warned "
          "about and the default xatol is 1e-5 too)")
EQUIVALENT.update({
    **{f"{_P}discrepancy_var__mutmut_{i}": _DTYPE for i in (9, 11)},
    **{f"{_P}gaussian_scores__mutmut_{i}": _DTYPE for i in (3, 5)},
    **{f"{_P}pit__mutmut_{i}": _DTYPE for i in (5, 7, 9, 11)},
    **{f"{_P}discrepancy_var__mutmut_{i}": _BRACKET for i in (59, 60, 68, 70, 71, 72, 73)},
    **{f"{_P}discrepancy_var__mutmut_{i}": _SCIPY for i in (77, 78, 81, 82, 85, 86)},
    f"{_P}discrepancy_var__mutmut_19": ("a cell of zero weight adds nothing to any weighted "
                                         "sum, so letting it through changes no estimate"),
    f"{_P}gaussian_scores__mutmut_21": ("a cell of zero weight adds nothing to any weighted "
                                         "sum, so letting it through changes no score"),
    f"{_P}discrepancy_var__mutmut_24": 'float("NAN") is float("nan")',
    f"{_P}discrepancy_var__mutmut_93": ("the bounded search never evaluates its end point 0 "
                                         "exactly, so the CRPS at 0 never ties the minimum found"),
    f"{_P}gaussian_scores__mutmut_44": ("the Gaussian CRPS is even in z (z (2 Phi(z) - 1) and "
                                         "phi(z) both are), so the sign of z changes nothing"),
    **{f"{_P}gaussian_scores__mutmut_{i}": ("int(101 q) is int(100 q) for q = 0.5, 0.8 and 0.9 "
                                            "(50, 80, 90): the same keys")
       for i in (10, 35)},
})

_Q = "casadi_wake.estimation.pooling.x_"
EQUIVALENT.update({
    **{f"{_Q}at_bounds__mutmut_{i}": _DTYPE for i in (16, 18)},
    **{f"{_Q}fit_pooled__mutmut_{i}": _DTYPE for i in (9, 11, 18, 20)},
    **{f"{_Q}reference_ratios__mutmut_{i}": _DTYPE for i in (5, 7, 29, 31)},
    **{f"{_Q}shrink_power_table__mutmut_{i}": _DTYPE for i in (25, 29, 37, 38, 40, 60, 87)},
    **{f"{_Q}shrink_weights__mutmut_{i}": _DTYPE for i in (7, 9)},
    f"{_Q}fit_pooled__mutmut_28": ("a missing observation's residual is multiplied by a "
                                   "weight of 0, so the value filled in (0 or 1) never counts"),
    f"{_Q}fit_pooled__mutmut_59": "np.nan_to_num's default nan is 0.0: the same call",
    f"{_Q}reference_ratios__mutmut_56": _SYMMETRIC,
    f"{_Q}reference_ratios__mutmut_96": ("numpy's einsum reads upper-case labels as it reads "
                                         "lower-case ones: the same contraction"),
    **{f"{_Q}shrink_power_table__mutmut_{i}": (
        "pivot_table(values=None) pivots every numeric column; the two selected below are "
        "the same") for i in (14, 17)},
    f"{_Q}shrink_power_table__mutmut_11": (
        "the pivot's index is sorted like the conditions' (both by speed, then direction) and "
        "holds the same bins (the calibration bins both from the same samples), so the "
        "reindex changes nothing"),
    **{f"{_Q}shrink_power_table__mutmut_{i}": (
        "a target is NaN only where the bin's own observation is NaN (the pooled prior is "
        "finite), so falling back to the observation or to NaN gives the same NaN")
       for i in (113, 115)},
})

_W = "casadi_wake.wake.turbine."
_FALSY_KW = ("the library reads None as False for this flag (pandas' to_csv index, pyyaml's "
             "sort_keys test its truth): the same file is written")
EQUIVALENT.update({
    **{f"{_W}xǁCurveǁpchip__mutmut_{i}": _DTYPE for i in (3, 5, 7, 9)},
    **{f"{_W}xǁCurveǁlinear__mutmut_{i}": _DTYPE for i in (4, 6, 8, 10)},
    **{f"{_W}xǁCurveǁ__call____mutmut_{i}": _DTYPE for i in (13, 15)},
    f"{_W}xǁCurveǁ__call____mutmut_21": (
        "u is clipped to [k0, kK] first, so searchsorted(..., 'right') - 1 is never below 0: "
        "the lower clip of the interval index does nothing"),
    f"{_W}xǁCurveǁ__call____mutmut_32": (
        "searchsorted 'left' instead of 'right' differs only at a knot, where it evaluates the "
        "interval ending there instead of the one starting there; PCHIP is continuous, so the "
        "value is the same to rounding (1e-16 relative)"),
    f"{_W}xǁCurveǁpchip__mutmut_17": (
        "a single tabulated value is a constant: its second knot at +2 instead of +1 m/s "
        "gives the same value at every speed"),
    f"{_W}x_rotor_speed_factor__mutmut_22": (
        "one point at the hub as one zero or two zeros: the mean of equal values is the value"),
    f"{_W}x_rotor_speed_factor__mutmut_25": (
        "the rotor points are symmetric about the hub (linspace(-0.25, 0.25, n)), so hub + dz "
        "and hub - dz are the same heights in reverse order; the mean is the same"),
    **{f"{_W}xǁTurbineǁ__post_init____mutmut_{i}": (
        "wind_speed_ms is checked strictly increasing before this message, so the first value "
        "below 0 is u[0], which is also the first value <= 0 and the first value < 1")
       for i in (93, 94)},
    f"{_W}xǁTurbineǁto_csv__mutmut_4": _FALSY_KW,
    f"{_W}xǁTurbineǁto_floris_yaml__mutmut_5": _FALSY_KW,
    **{f"{_W}xǁCurveǁlinear__mutmut_{i}": (
        "the corner test's tolerance 1e-12 max(1, |s_i|, |s_i-1|): a straight run's slopes "
        "differ by rounding only (~1e-16 of the slope), far inside the tolerance with or "
        "without the 1 or either slope in the max; two slopes within 1e-12 of each other "
        "have the same magnitude") for i in (39, 40, 41, 46)},
})

_R = "casadi_wake.energy.windrose.x"
_UNREACHABLE_TI = ("the fallback for a rose whose bins with a valid TI all have zero "
                   "frequency: then every bin has zero frequency (a bin with frequency and no "
                   "valid TI is refused just above) and the rose itself is refused (its "
                   "frequencies divided by a zero sum are not finite), so no rose carries the "
                   "value")
EQUIVALENT.update({
    **{f"{_R}_bin_index__mutmut_{i}": _DTYPE for i in (3, 5, 7, 9, 15, 17, 33, 35)},
    **{f"{_R}_scada_records__mutmut_{i}": _DTYPE for i in (13, 41, 43)},
    **{f"{_R}ǁWindRoseǁ__post_init____mutmut_{i}": _DTYPE for i in (81, 83)},
    f"{_R}ǁWindRoseǁbootstrap__mutmut_28": _DTYPE,
    **{f"{_R}ǁWindRoseǁfrom_csv__mutmut_{i}": _DTYPE for i in (41, 46, 47, 94, 110, 111)},
    **{f"{_R}ǁWindRoseǁfrom_floris__mutmut_{i}": _DTYPE for i in (3, 5, 7, 9, 18, 20, 61, 63)},
    **{f"{_R}ǁWindRoseǁfrom_samples__mutmut_{i}": _DTYPE for i in (32, 34, 37, 39)},
    **{f"{_R}ǁWindRoseǁregrid__mutmut_{i}": _DTYPE for i in (3, 5, 7, 9)},
    f"{_R}_scada_records__mutmut_27": (
        "a grid of sectors to 360 inclusive: a direction rounding to 72 sectors takes the "
        "360 deg sector instead of the 0 deg one, the same direction"),
    f"{_R}_scada_records__mutmut_16": (
        "the farm-mean direction is a circular mean already in [0, 360): mod 361 and mod 360 "
        "leave it as it is"),
    f"{_R}ǁWindRoseǁbootstrap__mutmut_32": (
        "every day index occurs among the records (the days are the records' own), so "
        "bincount's minlength is never needed"),
    f"{_R}ǁWindRoseǁbootstrap__mutmut_64": (
        "p holds the bins' frequencies and the outside share, which sum to one, so p / p.sum() "
        "and p * p.sum() are p"),
    **{f"{_R}ǁWindRoseǁfrom_floris__mutmut_{i}": (
        "None or 0.5 as the TimeSeries' half-widths: from_samples' defaults on its 1 deg x "
        "1 m/s grid are half the spacing, 0.5 and 0.5") for i in (122, 123, 129, 130)},
    **{f"{_R}ǁWindRoseǁfrom_floris__mutmut_{i}": (
        "np.arange(0, 360, None) steps by 1, the value given") for i in (134, 137)},
    **{f"{_R}ǁWindRoseǁfrom_floris__mutmut_{i}": _UNREACHABLE_TI
       for i in (82, 90, 92, 93, 94, 95, 96, 97, 98, 99)},
    f"{_R}ǁWindRoseǁfrom_samples__mutmut_92": 'pandas reads the frequency "d" as "D" (a day)',
    f"{_R}ǁWindRoseǁto_csv__mutmut_2": _FALSY_KW,
})

_A = "casadi_wake.energy.aep.x_"
EQUIVALENT.update({
    **{f"{_A}_per_bin__mutmut_{i}": _DTYPE for i in (3, 5)},
    **{f"{_A}bin_mean_power__mutmut_{i}": _DTYPE for i in (15, 17)},
    **{f"{_A}bin_nodes__mutmut_{i}": (
        "the mask as given instead of as bool: np.nonzero reads its truth either way")
       for i in (16, 18)},
    **{f"{_A}bin_nodes__mutmut_{i}": "+ 0 * x and - 0 * x are the same broadcast"
       for i in (26, 32)},
    f"{_A}free_stream_power__mutmut_22": (
        "every type in farm.turbine_types is some turbine's (the farm lists the types its "
        "turbines use), so bincount's minlength is never needed"),
    **{f"{_A}setpoints_from_table__mutmut_{i}": (
        "itertuples with the index adds a first field; the fields are read by name")
       for i in (18, 19)},
    f"{_A}setpoints_from_table__mutmut_7": _FALSY + " (sort=None)",
    f"{_A}setpoints_from_table__mutmut_41": "np.nan_to_num's default nan is 0.0: the same call",
})

_PO = "casadi_wake.estimation.posterior.x"
_B = "casadi_wake.skill.bintable.x"
EQUIVALENT.update({
    **{f"{_PO}_sample_posterior__mutmut_{i}": _DTYPE
       for i in (12, 14, 17, 19, 22, 24, 39, 41, 48, 50, 53, 55, 61, 63)},
    **{f"{_PO}_sample_posterior__mutmut_{i}": "x * ones and x / ones are x"
       for i in (106, 114)},
    **{f"{_PO}_sample_posterior__mutmut_{i}": (
        "emcee's run_mcmc shows no progress bar by default, and reads None as False")
       for i in (295, 298)},
    f"{_PO}_sample_posterior__mutmut_30": "None assigned into a bool array is False",
    f"{_PO}ǁPosteriorǁscenario_set__mutmut_8": ("numpy's choice reads replace=None as False "
                                                "(it tests the flag's truth)"),
    **{f"{_B}_evaluation_cells__mutmut_{i}": _DTYPE for i in (24, 26)},
    **{f"{_B}ǁBinTableǁfrom_bins__mutmut_{i}": _DTYPE for i in (51, 55, 59, 63, 64, 65, 69)},
    **{f"{_B}ǁBinTableǁwith_yaw_offset__mutmut_{i}": _DTYPE for i in (7, 9)},
    **{f"{_B}_period_bins__mutmut_{i}": 'pandas reads the time zone "utc" as "UTC"'
       for i in (18, 26)},
    **{f"{_B}ǁBinTableǁfrom_bins__mutmut_{i}": (
        "pivot_table without values pivots every numeric column; the three read below are "
        "selected by name, the same columns") for i in (17, 20)},
})

_S = "casadi_wake.estimation.steering.x_"
EQUIVALENT.update({
    **{f"{_S}_block_arrays__mutmut_{i}": _DTYPE for i in (2, 8, 11, 13)},
    f"{_S}replay_blocks__mutmut_4": _DTYPE,
    f"{_S}model_block_powers__mutmut_54": (
        "reshape(b, k, -2) is numpy's reshape(b, k, -1): any negative size is the one inferred"),
    f"{_S}steering_campaign__mutmut_97": "the side is +1 or -1, so off * side is off / side",
})

_G = "casadi_wake.wake.geometry.x_"
_M = "casadi_wake.skill.methods.x"
EQUIVALENT.update({
    **{f"{_G}{f}__mutmut_{i}": _DTYPE for f, i in (("mixed_diameter_pairs", 7),
                                                    ("pair_terms", 58))},
    **{f"{_G}deflection_integral__mutmut_{i}": (
        "the one-kw fast path skipped (or taken from 5 points instead of 4): the general path "
        "computes the same integral from the same per-kw tables (integral_by_kw), to "
        "rounding") for i in (13, 21)},
    f"{_G}deflection_integral__mutmut_60": (
        "the negative-kw points are integrated when there are any; with none, the mutant "
        "integrates an empty selection and assigns nothing"),
    f"{_G}pair_terms__mutmut_19": (
        "argsort's default order differs from the stable one only for ties: turbines abreast "
        "of the wind (dx = 0), which carry no wake on each other, so any order of a tie gives "
        "the same pair terms per turbine and the same powers"),
    f"{_G}pair_values__mutmut_66": (
        "reshape(-2) is numpy's reshape(-1): any negative size is the one inferred"),
    f"{_M}_make_method__mutmut_55": ('a method name holds one "=": split and rsplit at it '
                                      'give the same parts'),
    **{f"{_M}ǁFlorisǁ_ratios__mutmut_{i}": _DTYPE for i in (29, 31)},
})

_P2 = "casadi_wake.closedloop.peers.x"
EQUIVALENT.update({
    f"{_P2}ǁFlorisTableǁvalue__mutmut_4": (
        "np.interp holds a table's first value below its first direction, so clipping the "
        "direction to it first changes nothing"),
})

_PL = "casadi_wake.closedloop.planning.x"
EQUIVALENT.update({
    f"{_PL}_quantile_nodes__mutmut_6": _DTYPE,
    f"{_PL}ǁModelControllerǁ_solve__mutmut_14": (
        "no controller has parameter scenarios without condition scenarios, so cond is never "
        "None where pscen is not"),
    f"{_PL}ǁModelControllerǁpredicted_gain__mutmut_78": (
        "the aligned farm's expected power is positive, so the NaN branch never runs"),
    f"{_PL}ǁModelControllerǁ_filter_nodes__mutmut_11": (
        "the applied misalignment is within the yaw bounds (+-30 deg) and a 1-s direction "
        "node within a few tens of degrees, so gamma + d never passes 89 deg"),
})

_F = "casadi_wake.bridges.floris.x_"
EQUIVALENT.update({
    f"{_F}evaluate_in_floris__mutmut_59": (
        "the baseline run with yaw_angles=None keeps the model copy's yaw angles, and "
        "FlorisModel.copy() does not carry the angles a caller set (the baseline test sets "
        "the caller's model to 20 deg first): they are zero"),
})

_SU = "casadi_wake.closedloop.setup.x_"
EQUIVALENT.update({
    f"{_F}_floris_error__mutmut_73": (
        "a class not in the table is named by its own name lower-cased: Farm's entry and the "
        "fallback both say \"in farm\""),
    f"{_SU}window_direction_sd__mutmut_11": "generate_inflow's default seed is 0, the one given",
    **{f"{_SU}make_plant__mutmut_{i}": ("ModelPlant's model defaults to LiftingLineModel() "
                                         "with default options, the one given")
       for i in (29, 33)},
    f"{_SU}window_direction_sd__mutmut_40": (
        "range's end one further: 3 h of 1-s samples (10,800) in 600-s windows start at the "
        "same 18 offsets either way"),
})
EQUIVALENT.update({
    "casadi_wake.skill.study.x__month_blocks__mutmut_5": (
        "tz_convert(None) converts to UTC and drops the zone, the same as tz_convert('UTC') "
        "followed by tz_localize(None); the tz_localize(None) that follows is then a no-op "
        "on naive times"),
})
_R = "casadi_wake.skill.report.x_"
EQUIVALENT.update({
    f"{_R}plot_pit__mutmut_16": "plt.subplots tests squeeze for truth: None is False, the "
                                "same 2-D array of axes",
})
_SKILL_ACCEPTED = {
    **{f"{_R}plot_predicted_vs_observed__mutmut_{i}": (
        "the figure's layout only (a font size or the figure's size): every plotted number "
        "is the same and is tested") for i in (50, 52, 141, 145)},
    "casadi_wake.skill.study.x_validate__mutmut_175": (
        "the day/night split's threshold (solar elevation > 0 deg, here > 1 deg) reaches "
        "only the day/night method's fits, which no test compares with numbers computed "
        "by hand; the split itself is tested on _period_data"),
}
_O = "casadi_wake.runs.outputs.x"
EQUIVALENT.update({
    f"{_O}__shown__mutmut_5": (
        "json.dumps's default is called only for a value JSON cannot encode; _shown is given "
        "values read from a JSON file (a manifest's or journal's entries), which always encode"),
    f"{_O}__write_json__mutmut_8": (
        "json.dumps writes pure ASCII (ensure_ascii, its default): the file's bytes are the "
        "same in UTF-8 and in any locale encoding Python runs with"),
    f"{_O}ǁOutputSetǁ_discard__mutmut_2": (
        "_discard runs only for a folder read as unfinished under the lock, whose staging "
        "folder holds a readable run record: rmtree finds it and has no error to ignore"),
})

#: mutant name -> why a surviving (not equivalent) mutant is accepted without a test
ACCEPTED: dict[str, str] = {
    **{f"{_Q}at_bounds__mutmut_{i}": (
        "> for >= at the bound minus its tolerance: differs only for a fitted value exactly "
        "on the tolerance edge, a set of measure zero for a least-squares result")
       for i in (20, 23)},
    f"{_Q}at_bounds__mutmut_19": ("rounding the fitted values to 7 digits instead of 6 "
                                  "before naming them: two values within 1e-6 of each other "
                                  "are named twice instead of once; no decision changes"),
    **{f"{_Q}fit_pooled__mutmut_{i}": (
        "a setting of scipy's least_squares path (finite-difference step, variable scale): "
        "the fit converges to the same optimum, checked to 1e-4 on exact data")
       for i in (98, 99, 103, 104, 105, 106)},
    f"{_Q}fit_pooled__mutmut_60": ("a NaN prediction needs a reference turbine making no "
                                   "power; the calibration keeps no such bin"),
}

ACCEPTED.update({
    f"{_W}xǁCurveǁlinear__mutmut_33": (
        "< for <= in the corner test: differs only when two slopes differ by exactly the "
        "tolerance, a set of measure zero"),
    f"{_W}xǁCurveǁlinear__mutmut_42": (
        "a tolerance of 2e-12 instead of 1e-12 for slopes below 1: a straight run's rounding "
        "(~1e-16) lies far inside either; only slopes differing by 1e-12 to 2e-12 (a corner "
        "no table has) are read differently"),
})

_EDGE = ("< for <= (or >= for >) at a tolerance edge already widened by 1e-9 (or 1e-12): "
         "differs only for a value exactly on the widened edge, a set of measure zero")
ACCEPTED.update({
    **{f"{_R}_bin_index__mutmut_{i}": _EDGE for i in (26, 44)},
    f"{_R}ǁWindRoseǁ__post_init____mutmut_47": _EDGE,
    f"{_R}ǁWindRoseǁfrom_csv__mutmut_66": _EDGE,
    f"{_R}ǁWindRoseǁregrid__mutmut_64": _EDGE,
    f"{_R}ǁWindRoseǁregrid__mutmut_170": _EDGE,
    f"{_R}ǁWindRoseǁto_floris__mutmut_3": _EDGE,
})

ACCEPTED.update({
    **{f"{_PO}_sample_posterior__mutmut_{i}": (
        "a setting of the walkers' start search (the coarse grid, or Nelder-Mead's method, "
        "tolerances and iterations): the search finds the posterior's maximum either way "
        "(the test checks the start is at least as probable as a fine grid's best point), "
        "and the chain forgets its start within the burn-in")
       for i in (204, 205, 206, 207, 208, 209, 213, 214, 215, 216, 217, 218, 221, 226, 227,
                 230, 231, 237, 238, 239, 240, 241, 244, 245, 246, 247, 248, 249, 250)},
})

ACCEPTED.update({
    f"{_S}fit_steering__mutmut_91": (
        "the least-squares start of the steering response (2 instead of 1): the fit "
        "converges to the same optimum (the perfect-model campaign's fit is checked against "
        "the response it was made with)"),
})

ACCEPTED.update({
    f"{_P2}_oracle_offsets__mutmut_139": (
        "one more step (1.5 half-spacings) in the oracle's fine pass: the coarse pass picked "
        "the best of a grid of that spacing, so for an energy with one peak near it the "
        "farther candidates are never better (checked on a plant with a known best)"),
})

ACCEPTED.update({
    f"{_PO}_sample_posterior__mutmut_262": (
        "the walkers' ball shifted by one of its scales (2e-3 in kw, 5e-3 in sigma0, 0.02 in "
        "log sd) from the maximum: they still start beside it, and the chain forgets its "
        "start within the burn-in; the test checks the ball's shape exactly, not the "
        "maximum's position to a fraction of its scale"),
})

EQUIVALENT.update({
    f"{_SU}peer_options__mutmut_54": (
        "the table's last direction: arange's end widened by 1 deg instead of 1e-9 adds the "
        "next 2-deg direction only when the half-width is within 1 deg of a step, which "
        "the half-width (20 or 2 ceil(...), an even number of degrees) never is: the same "
        "directions"),
})
ACCEPTED.update(_SKILL_ACCEPTED)   # (written above, before ACCEPTED exists)

KILLED = {1, 3}
#: mutmut's exit code of a mutant that no selected test reaches
NO_TEST = 33
TIMEOUT = {36, -24, 24, 152, 255}


def _pyproject(module: str, tests: list[str]) -> str:
    text = (ROOT / "pyproject.toml").read_text()
    return text + "\n\n[tool.mutmut]\n" + "\n".join([
        'source_paths = ["src/"]',
        f'only_mutate = ["src/{module}"]',
        "pytest_add_cli_args_test_selection = " + json.dumps(tests),
        'pytest_add_cli_args = ["-p", "no:cacheprovider", "-q", "-x", "-p", "no:randomly"]',
        "also_copy = " + json.dumps([f"{part}/" for part in COPIED[2:]]),
        "timeout_multiplier = 20.0",
        "timeout_constant = 10.0",
    ]) + "\n"


def _scratch(name: str, work: Path) -> tuple[Path, dict]:
    """A fresh scratch copy ``work/<name>/`` of the project for one module's run, and the
    environment mutmut runs in there."""
    module, tests = MODULES[name]
    folder = work / name
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    for part in COPIED:
        shutil.copytree(ROOT / part, folder / part,
                        ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    (folder / "pyproject.toml").write_text(_pyproject(module, tests))
    env = {**os.environ, "MPLBACKEND": "Agg", "CI": "true"}
    env.pop("PYTHONPATH", None)
    return folder, env


def _show(folder: Path, env: dict, key: str) -> str:
    """The diff of mutant ``key`` (``mutmut show``)."""
    return subprocess.run([sys.executable, "-m", "mutmut", "show", key], cwd=folder, env=env,
                          capture_output=True, text=True).stdout.strip()


def run_module(name: str, work: Path, timeout_s: float) -> dict:
    module, tests = MODULES[name]
    folder, env = _scratch(name, work)
    t0 = time.time()
    run = [sys.executable, "-m", "mutmut", "run", "--max-children", "2"]
    meta = folder / "mutants" / "src" / (module + ".meta")
    sample = SAMPLE.get(name)
    drawn = None
    if sample:
        # generate the mutants and the stats only (a name that matches nothing stops mutmut
        # after both), then run a seeded random draw of them by name
        subprocess.run(run + ["no-such-mutant"], cwd=folder, env=env, capture_output=True,
                       text=True, timeout=timeout_s)
        keys = sorted(json.loads(meta.read_text())["exit_code_by_key"])
        rng = np.random.default_rng(SAMPLE_SEED)
        drawn = sorted(rng.choice(keys, size=min(sample, len(keys)), replace=False).tolist())
        run = run + drawn
    proc = subprocess.run(run, cwd=folder, env=env, capture_output=True, text=True,
                          timeout=timeout_s)
    wall = time.time() - t0
    codes = json.loads(meta.read_text())["exit_code_by_key"] if meta.exists() else {}
    if drawn is not None:
        population = len(codes)
        codes = {k: codes.get(k) for k in drawn}
    else:
        population = len(codes)
    diffs = {k: _show(folder, env, k) for k in sorted(k for k, v in codes.items() if v == 0)}
    out = dict(name=name, module=module, tests=tests, wall_s=round(wall, 1),
               source_sha256=_sha(folder / "src" / module),
               returncode=proc.returncode, codes=codes, diffs=diffs, population=population,
               sampled=drawn is not None, sample_seed=SAMPLE_SEED if drawn else None,
               stderr=proc.stderr[-2000:], stdout=proc.stdout[-2000:])
    (work / f"{name}.json").write_text(json.dumps(out, indent=1))
    _keep_record(out)
    return out


#: the committed verdicts, one file per module (see the module docstring)
RECORDS = ROOT / "results" / "mutation" / "records"
_RECORD_KEYS = ("name", "module", "tests", "wall_s", "source_sha256", "codes", "diffs",
                "population", "sampled", "sample_seed", "reruns")


def _keep_record(rec: dict, folder: Path = RECORDS) -> None:
    """The verdicts of a module's run as a committed record (no logs)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{rec['name']}.json").write_text(
        json.dumps({k: rec[k] for k in _RECORD_KEYS if k in rec}, indent=1, sort_keys=True)
        + "\n")


def _record(name: str, work: Path, records: Path = RECORDS) -> dict | None:
    """A module's last verdicts: this machine's run (``work``) or the committed record,
    either only while the module's source is the one that was mutated."""
    for path in (work / f"{name}.json", records / f"{name}.json"):
        if path.exists():
            rec = json.loads(path.read_text())
            if rec.get("source_sha256") == _sha(ROOT / "src" / MODULES[name][0]):
                return rec
    return None


def _sha(path: Path) -> str:
    import hashlib

    return hashlib.sha256(path.read_bytes()).hexdigest()


def rerun_survivors(name: str, work: Path, timeout_s: float) -> dict:
    """Run again only the survivors of the module's last run that are neither equivalent nor
    accepted, after tests were added: the module's source must be byte for byte the one that
    run mutated (its scratch copy's sha256) and its test files may only have grown, so the
    mutant names mean the same mutants; every other verdict stands."""
    module, tests = MODULES[name]
    old = _record(name, work)
    if old is None:
        raise SystemExit(f"{name}: no record of a run of this source (the source changed, or "
                         f"it never ran here); run it whole (--only {name})")
    ran = old["source_sha256"]
    if not set(old["tests"]) <= set(tests):
        raise SystemExit(f"{name}: the source changed or a test file left the list since its "
                         f"last run; run it whole (--only {name})")
    # survivors, and mutants no selected test reached (a new test file may reach them)
    todo = [k for k, v in old["codes"].items()
            if v in (0, NO_TEST) and k not in EQUIVALENT and k not in ACCEPTED]
    if not todo:
        return old
    folder, env = _scratch(name, work)
    t0 = time.time()
    proc = subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children", "2", *todo],
                          cwd=folder, env=env, capture_output=True, text=True,
                          timeout=timeout_s)
    meta = folder / "mutants" / "src" / (module + ".meta")
    new = json.loads(meta.read_text())["exit_code_by_key"]
    codes = dict(old["codes"])
    codes.update({k: new.get(k) for k in todo})
    diffs = {k: d for k, d in old["diffs"].items() if codes.get(k) == 0}
    for k in todo:                      # a mutant no test reached before, surviving now
        if codes.get(k) == 0 and k not in diffs:
            diffs[k] = _show(folder, env, k)
    out = dict(old, codes=codes, diffs=diffs, source_sha256=ran, tests=tests,
               wall_s=round(old["wall_s"] + time.time() - t0, 1),
               reruns=old.get("reruns", 0) + 1, returncode=proc.returncode,
               stderr=proc.stderr[-2000:], stdout=proc.stdout[-2000:])
    (work / f"{name}.json").write_text(json.dumps(out, indent=1))
    _keep_record(out)
    return out


def summarise(rec: dict) -> dict:
    codes = rec["codes"]
    equivalent = {k for k in codes if k in EQUIVALENT}
    counted = {k: v for k, v in codes.items() if k not in equivalent and v is not None}
    killed = sum(v in KILLED for v in counted.values())
    timeout = sum(v in TIMEOUT for v in counted.values())
    survived = sum(v == 0 for v in counted.values())
    accepted = sum(v == 0 and k in ACCEPTED for k, v in counted.items())
    other = len(counted) - killed - timeout - survived
    score = (killed + timeout) / len(counted) if counted else float("nan")
    return dict(tried=len(codes), checked=len(counted) + len(equivalent), killed=killed,
                timeout=timeout, survived=survived, accepted=accepted, other=other,
                equivalent=len(equivalent), score=score,
                interval=wilson(killed + timeout, len(counted)))


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The Wilson score interval (95 %) of a share ``k / n``: the killed share of a random
    sample of mutants estimates the module's."""
    if n == 0:
        return float("nan"), float("nan")
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return float(centre - half), float(centre + half)


def report(work: Path, out: Path) -> str:
    out.mkdir(parents=True, exist_ok=True)
    failed = []
    rows, total = [], dict(tried=0, killed=0, timeout=0, survived=0, accepted=0, equivalent=0,
                           other=0)
    carried, kept = _committed_rows(out / "summary.md"), []
    for name in MODULES:
        rec = _record(name, work, out / "records")
        if rec is not None and (work / f"{name}.json").exists():
            _keep_record(rec, out / "records")        # this machine's run, kept with it
        if rec is None:
            row = carried.get(MODULES[name][0])
            if row is not None and (out / f"{name}.md").exists():
                rows.append(row["line"])
                kept.append(f"`{MODULES[name][0]}`")
                for k in total:
                    total[k] += row[k]
            continue
        if not any(v is not None for v in rec["codes"].values()):
            failed.append(f"`{rec['module']}` (mutmut ran no mutant: exit code "
                          f"{rec['returncode']}; its clean test run failed or was cut off)")
            continue
        s = summarise(rec)
        for k in total:
            total[k] += s[k]
        lo, hi = s["interval"]
        tried = (f"{s['tried']} drawn of {rec['population']}" if rec.get("sampled")
                 else f"{s['tried']}")
        share = (f"{100 * s['score']:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"
                 if rec.get("sampled") else f"{100 * s['score']:.0f} %")
        rows.append(f"| `{rec['module']}` | {', '.join(f'`{t}`' for t in rec['tests'])} | "
                    f"{tried} | {s['killed']} | {s['timeout']} | {s['survived']} "
                    f"({s['accepted']} accepted) | "
                    f"{s['equivalent']} | {s['other']} | {share} | "
                    f"{rec['wall_s']:.0f} s |")
        lines = [f"# Mutants of `{rec['module']}`", "",
                 f"Tests: {', '.join(rec['tests'])}. {s['tried']} mutants; killed "
                 f"{s['killed']}, timed out {s['timeout']}, survived {s['survived']}, "
                 f"equivalent {s['equivalent']}."
                 + (f" The survivors were run again {rec['reruns']} time(s) after tests were "
                    f"added (`--survivors`); the other verdicts are the whole run's."
                    if rec.get("reruns") else ""), ""]
        for k, diff in rec["diffs"].items():
            why = EQUIVALENT.get(k)
            accepted = ACCEPTED.get(k)
            lines += [f"## `{k}`" + (" (equivalent)" if why else " (survived, accepted)"
                                     if accepted else " (survived)"), "",
                      why or (f"Accepted: {accepted}" if accepted
                              else "No test tells this mutant from the code."), "", "```diff",
                      diff, "```", ""]
        (out / f"{name}.md").write_text("\n".join(lines) + "\n")
    listed = {r.split("`")[1] for r in rows}
    not_run = [f"`{MODULES[n][0]}`" for n in MODULES if MODULES[n][0] not in listed]
    counted = total["killed"] + total["timeout"] + total["survived"] + total["other"]
    score = (total["killed"] + total["timeout"]) / counted if counted else float("nan")
    text = "\n".join([
        "# Mutation testing (mutmut 3)", "",
        "`python tools/mutation.py`: each module mutated alone by mutmut 3 in a scratch copy, "
        "with the tests that exercise it (mutmut runs, per mutant, the tests its stats run "
        "saw reach the mutated function). A timed-out mutant counts as killed (the mutation "
        "made the tests run far longer than the unmutated code did); an equivalent one is "
        "left out of the score with the reason in its module's page; a mutant no selected "
        "test reaches counts as not killed. Where a module's mutants are too many to run in "
        "a bounded time on this 2-core machine, a seeded random draw of them is run (\"drawn "
        "of\"; `SAMPLE` in the tool, seed "
        f"{SAMPLE_SEED}) and the killed share is an estimate of the module's, given with its "
        "95 % Wilson interval.", "",
        "| module | tests | mutants | killed | timed out | survived | equivalent | "
        "no test reached | killed share | wall |", "|---|---|---|---|---|---|---|---|---|---|", *rows, "",
        f"All modules: {counted} non-equivalent mutants checked, "
        f"{total['killed'] + total['timeout']} killed ({100 * score:.0f} %), "
        f"{total['survived']} survived ({total['accepted']} of them accepted, each with its "
        f"reason in its module's page), {total['equivalent']} equivalent.", "",
        *([f"Tried but without a verdict: {'; '.join(failed)}.", ""] if failed else []),
        *([f"Carried over from the committed report (run before per-mutant records were "
           f"kept in `records/`; its page is that run's): {', '.join(kept)}.", ""]
          if kept else []),
        *([f"Configured but not run into this report: {', '.join(not_run)} "
           f"(`python tools/mutation.py --only NAME` adds one).", ""] if not_run else [])])
    (out / "summary.md").write_text(text)
    return text


def _committed_rows(path: Path) -> dict:
    """The rows of a committed summary, by module: the line as written and its counts."""
    rows = {}
    if not path.exists():
        return rows
    for line in path.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 10 or not cells[0].startswith("`casadi_wake/"):
            continue
        survived, accepted = cells[5].split(" (")
        rows[cells[0].strip("`")] = dict(
            line=line, tried=int(cells[2].split()[0]), killed=int(cells[3]),
            timeout=int(cells[4]), survived=int(survived),
            accepted=int(accepted.split()[0]), equivalent=int(cells[6]), other=int(cells[7]))
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", default=None, choices=sorted(MODULES))
    ap.add_argument("--work", type=Path, default=Path("/tmp/casadi-wake-mutation"))
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "mutation")
    ap.add_argument("--timeout", type=float, default=5400.0, help="per module (s)")
    ap.add_argument("--report-only", action="store_true")
    ap.add_argument("--survivors", action="store_true",
                    help="run again only each module's open survivors (after adding tests)")
    args = ap.parse_args(argv)
    args.work.mkdir(parents=True, exist_ok=True)
    if not args.report_only:
        for name in args.only or MODULES:
            rec = (rerun_survivors if args.survivors else run_module)(name, args.work,
                                                                      args.timeout)
            s = summarise(rec)
            print(f"{name}: {s['tried']} mutants, killed {s['killed']}, timeout "
                  f"{s['timeout']}, survived {s['survived']} ({rec['wall_s']:.0f} s)",
                  flush=True)
    print(report(args.work, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
