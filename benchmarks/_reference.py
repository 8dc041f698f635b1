"""What the closed-loop benchmarks read of a finished study (``bench_sweep``, ``bench_bounds``)."""

from __future__ import annotations

import sys


def chosen_plants(tool: str, requested, cfg: dict) -> list | None:
    """The plants to rerun: ``requested`` (``--plants``) or all of the study's (``cfg``, its
    metadata's config); None after a one-line error naming those not in the study."""
    plants = list(requested or cfg["plants"])
    unknown = sorted(set(plants) - set(cfg["plants"]))
    if unknown:
        print(f"{tool}: --plants {' '.join(unknown)}: not in the reference's plants "
              f"({', '.join(cfg['plants'])})", file=sys.stderr)
        return None
    return plants
