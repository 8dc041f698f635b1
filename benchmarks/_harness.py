"""What every benchmark shares: its command line (``--out``, a folder of its results beside
the peers'), a check before any work that the files it will write are its own (a file of the
same name that this package did not write is never replaced), the metadata of the run and
the writing of its json and Markdown.

    bench = Bench("calibration", __doc__)
    bench.parser.add_argument("--repeats", type=int, default=10)
    args = bench.parse(argv)                      # refuses a foreign calibration.json first
    ...
    bench.write(results, lines, config=vars(args))
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from casadi_wake.runs.metadata import run_metadata


class Bench:
    """One benchmark writing ``OUT/<stem>.json`` and ``OUT/<stem>.md``.

    Parameters
    ----------
    stem : str
        The name of its files (``results/benchmarks/<stem>.json``, ``.md``).
    doc : str
        The script's docstring (its first line is the command's description).
    out : str
        The default ``--out``.
    """

    def __init__(self, stem: str, doc: str, out: str = "results/benchmarks"):
        self.stem = stem
        self.parser = argparse.ArgumentParser(description=(doc or stem).splitlines()[0])
        self.parser.add_argument("--out", default=out, help="the folder of the results")
        self.out: Path | None = None
        self.meta: dict | None = None

    def parse(self, argv=None, stems=None) -> argparse.Namespace:
        """The arguments, after refusing (exit 2, one line) an ``--out`` where a file this
        benchmark would write (``stems``: its file stems, default its own) was not written
        by this package."""
        args = self.parser.parse_args(argv)
        self.out = Path(args.out)
        for stem in stems or (self.stem,):
            why = foreign(self.out, stem)
            if why:
                print(f"{Path(sys.argv[0]).name}: error: --out {self.out}: {why}; choose "
                      f"another --out", file=sys.stderr)
                raise SystemExit(2)
        return args

    def metadata(self, config: dict) -> dict:
        self.meta = run_metadata(config=config)
        return self.meta

    def write(self, payload: dict, lines: list[str], config: dict | None = None,
              stem: str | None = None) -> dict:
        """``OUT/<stem>.json`` (``payload`` with the run's metadata under ``metadata``, unless
        it carries its own) and ``OUT/<stem>.md`` (``lines``); returns the metadata."""
        stem = stem or self.stem
        self.out.mkdir(parents=True, exist_ok=True)
        meta = payload.get("metadata") or self.meta or self.metadata(config or {})
        data = {**payload, "metadata": meta}
        (self.out / f"{stem}.json").write_text(json.dumps(data, indent=2, default=str) + "\n")
        if lines is not None:
            (self.out / f"{stem}.md").write_text("\n".join(lines) + "\n")
        return meta


def foreign(out: Path, stem: str) -> str:
    """Why ``OUT/<stem>.json`` or ``.md`` may not be replaced ('' if they may): a json that is
    not this package's, or a Markdown file without this package's json beside it."""
    js, md = Path(out) / f"{stem}.json", Path(out) / f"{stem}.md"
    if js.exists():
        try:
            meta = json.loads(js.read_text()).get("metadata") or {}
        except (OSError, ValueError, AttributeError):
            meta = {}
        if "casadi-wake" not in (meta.get("versions") or {}) and \
                meta.get("package") != "casadi-wake":
            return f"{js.name} was not written by casadi-wake"
    elif md.exists():
        return f"{md.name} is there without the {js.name} this benchmark writes beside it"
    return ""
