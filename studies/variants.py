"""The variants of one study (seeds, posterior scenarios, a calibrated steering response) as
the sections of one summary.

    python studies/variants.py results/open_loop seed0 seed1 posterior steering steering_seed1
    python studies/variants.py results/steering seed0 seed1

Each ``FOLDER/<variant>/`` is a run of the study's command (its own output set, with its
manifest); this writes ``FOLDER/summary.md``: one section per variant, in the order given,
holding that run's ``table1.md`` or ``summary.md`` (its headings one level down) and linking
its folder. A ``summary.md`` in ``FOLDER`` that this script did not write is never replaced.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

MARK = "<!-- written by studies/variants.py: the variants of one study -->"
#: what a variant's folder name says, for its section heading
NAMES = {"seed0": "inflow / sample seed 0 (the baseline)", "seed1": "seed 1",
         "posterior": "MCMC posterior draws as the parameter scenarios (seed 0)",
         "steering": "each cluster's calibrated steering response (seed 0)",
         "steering_seed1": "each cluster's calibrated steering response (seed 1)"}


def section(folder: Path, variant: str) -> list[str]:
    src = next((folder / variant / n for n in ("table1.md", "summary.md")
                if (folder / variant / n).is_file()), None)
    if src is None:
        raise SystemExit(f"variants.py: error: {folder / variant} holds no table1.md or "
                         f"summary.md")
    meta = {}
    try:
        meta = json.loads((folder / variant / "metadata.json").read_text())
    except (OSError, ValueError):
        pass
    lines = src.read_text().splitlines()
    if lines and lines[0].startswith("# "):
        lines = lines[1:]
    body = [("#" + ln) if ln.startswith("#") else ln for ln in lines]
    head = [f"## {variant}: {NAMES.get(variant, variant)}", "",
            f"The run in [`{variant}/`]({variant}/{src.name}) (git "
            f"{meta.get('git_revision', '?')}); its own {src.name} below.", ""]
    return head + body + [""]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("variants", nargs="+")
    ap.add_argument("--title", default=None, help="the summary's title (default: the first "
                    "variant's own)")
    args = ap.parse_args(argv)
    out = args.folder / "summary.md"
    if out.exists() and MARK not in out.read_text():
        print(f"variants.py: error: {out} was not written by this script; move it away",
              file=sys.stderr)
        return 2
    first = next((args.folder / args.variants[0] / n for n in ("table1.md", "summary.md")
                  if (args.folder / args.variants[0] / n).is_file()), None)
    title = args.title or (first.read_text().splitlines()[0].lstrip("# ") if first else
                           args.folder.name)
    lines = [f"# {title}: every variant", "", MARK, "",
             f"`python studies/variants.py {args.folder} {' '.join(args.variants)}`. One "
             f"section per run of the study: " + ", ".join(f"`{v}`" for v in args.variants)
             + ".", ""]
    for v in args.variants:
        lines += section(args.folder, v)
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out} ({len(args.variants)} variants)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
