"""Tables and figures of the learning section of docs/results.md, from the training logs.

    python docs/figures/make_learning_figures.py --root runs/learning   # read the runs, redraw everything
    python docs/figures/make_learning_figures.py                        # redraw from docs/figures/learning-data.json

With ``--root`` the run directories (``ROOT/LABEL/seedN``, written by ``run_learning.py`` or
``drystone sweep``) are condensed (``drystone.train.report.condense``) into ``learning-data.json``
(final evaluations per gap and down-sampled curves, committed), which every figure and table is drawn
from, so a clean clone redraws them without the runs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
DATA = HERE / "learning-data.json"


def main() -> int:
    from drystone.train.report import condense, draw, thesis_groups, write_tables

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--root", help="directory of the runs (omit: redraw from learning-data.json)")
    ap.add_argument("--out", default=str(HERE), help="figure directory (default docs/figures)")
    ap.add_argument("--data", default=str(DATA), help="condensed data file (default docs/figures/learning-data.json)")
    args = ap.parse_args()
    data_path = Path(args.data)
    if args.root:
        data = condense(Path(args.root))
        tmp = data_path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(data, separators=(",", ":")) + "\n")
        tmp.replace(data_path)
    else:
        if not data_path.exists():
            sys.stderr.write(f"make_learning_figures: no {data_path}; run with --root RUNS first\n")
            return 2
        data = json.loads(data_path.read_text())
    out = Path(args.out)
    for p in draw(data, out, thesis_groups(data)):
        print(p)
    print(write_tables(data, out / "learning-tables.md"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
