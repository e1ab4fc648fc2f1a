"""Reproduce the optimiser comparison of dissertation appendix A (tables A.2-A.6).

    python benchmarks/appendix_a.py                # 10 runs, 2 processes, into docs/figures
    python benchmarks/appendix_a.py --runs 3 --jobs 1 --out /tmp/a

    python benchmarks/appendix_a.py --render docs/figures/appendix_a.json

Any option of ``activetouch benchmark`` can be given (see ``--help``); this
script only changes the defaults to the ones used for ``docs/benchmarks.md``.
``--render JSON`` redraws the tables, CSV and plot of a saved study beside it.
"""

import sys
from pathlib import Path

from activetouch.cli import main
from activetouch.experiments.study import load_summary, render

ROOT = Path(__file__).resolve().parents[1]

if __name__ == "__main__":
    if sys.argv[1:2] == ["--render"]:
        saved = Path(sys.argv[2])
        for path in render(load_summary(saved), saved.parent, saved.stem).values():
            print(f"wrote {path}")
        sys.exit(0)
    defaults = ["--runs", "10", "--jobs", "2", "--out", str(ROOT / "docs" / "figures")]
    sys.exit(main(["benchmark", *defaults, *sys.argv[1:]]))
