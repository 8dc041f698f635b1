"""What a closed-loop study will cost before it runs: its wall time from measured per-run
costs, and the memory of the 1-s series it keeps; a study that would not fit is refused and a
long one says so (split from ``casadi_wake.closedloop.study``)."""

from __future__ import annotations

import os

#: Measured wall seconds per simulated hour of one run (one controller, one update period) on
#: this 2-core machine with both cores busy (in-process, or two single-threaded Dask workers,
#: whose per-worker times are twice these): the issue-20 sweep (git 1c517e5, 10 seeds x 3 h x
#: 3 TI, T = 12.5 min, 2 workers; runs.csv / 2). The oracle's serial refine in the plant is
#: the costliest controller. The own model's: a 1-h run, another study sharing the cores.
#: The estimate before a long study is their sum over its runs.
SECONDS_PER_RUN_HOUR = {
    "floris": {"aligned": 2.2, "deterministic": 2.5, "stochastic_conditions": 2.4,
               "stochastic_parameters": 2.8, "floris_table": 2.3, "oracle": 10.3},
    "floris-cc": {"aligned": 3.1, "deterministic": 3.3, "stochastic_conditions": 3.3,
                  "stochastic_parameters": 3.5, "floris_table": 3.0, "oracle": 13.1},
    "model": {"aligned": 0.25, "deterministic": 0.5, "stochastic_conditions": 1.8,
              "stochastic_parameters": 2.2, "floris_table": 0.2, "oracle": 0.4}}
ESTIMATE_SAY_S = 600.0        # a study estimated longer than this says so before it starts


def estimate_cost(hours: float, n_seeds: int, periods_min, controllers, plant: str,
                  n_turbines: int = 9) -> tuple[float, float]:
    """``(seconds, bytes)`` a study will take: wall time from ``SECONDS_PER_RUN_HOUR``
    and the memory of the 1-s arrays it keeps (the inflow of one seed, three (T, N) series per
    run of every seed, 8 bytes each) plus about 400 MB of libraries."""
    rates = SECONDS_PER_RUN_HOUR.get(plant, SECONDS_PER_RUN_HOUR["floris"])
    per_hour = sum(rates.get(c, 4.3) for c in controllers) * len(periods_min)
    seconds = 5.0 + hours * n_seeds * per_hour
    samples = hours * 3600.0 * n_turbines * 8.0
    runs = n_seeds * len(periods_min) * len(controllers)
    return seconds, 4.0e8 + samples * (2 + 3 * runs)


def _memory_bytes() -> float | None:
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


def check_study_size(hours, seeds, periods_min, controllers, plant,
                     n_turbulence: int = 1) -> tuple[float, float]:
    """Refuse a study in which no controller ever updates, or whose arrays would not fit in
    this machine's memory; say the estimate of one longer than ``ESTIMATE_SAY_S``."""
    shortest = min(periods_min)
    if hours * 60.0 < shortest:
        raise ValueError(f"--hours {hours:g} ({hours * 60:g} min) is shorter than the shortest "
                         f"update period ({shortest:g} min): no controller would ever update; "
                         f"give at least {shortest / 60:.3g} h")
    plants = (plant,) if isinstance(plant, str) else tuple(plant)
    sec, mem = 0.0, 0.0
    for p in plants:
        s_p, m_p = estimate_cost(hours, len(seeds) * n_turbulence, periods_min, controllers, p)
        sec, mem = sec + s_p, mem + m_p
    total = _memory_bytes()
    if total is not None and mem > 0.8 * total:
        raise ValueError(f"this study would keep about {mem / 1e9:.1f} GB of 1-s series "
                         f"({hours:g} h x {len(seeds)} seeds x {len(periods_min)} periods x "
                         f"{len(controllers)} controllers); the machine has "
                         f"{total / 1e9:.1f} GB: run fewer hours or seeds per study")
    if sec > ESTIMATE_SAY_S:
        from ..runs.progress import log

        log.warning("closed-loop: estimated %.0f min and %.1f GB for %g h x %d seeds x %d "
                    "periods x %d controllers x %d turbulence intensities on %s (Ctrl-C stops "
                    "it)",
                    sec / 60, mem / 1e9, hours, len(seeds), len(periods_min), len(controllers),
                    n_turbulence, " and ".join(plants))
    return sec, mem
