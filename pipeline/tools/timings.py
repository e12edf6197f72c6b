"""``python -m pipeline.tools.timings DIR``: the wall time of each stage of the last run (``make timings``).

The stages write ``<DIR>/<stage>.json`` (``dvc.yaml`` sets ``timings=logs/timings``): a
record no stage depends on and DVC does not hash, so timing noise never reaches an output.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from pipeline.core.app import read_timings


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m pipeline.tools.timings DIR (make timings: the timings= folder of dvc.yaml)",
              file=sys.stderr)
        return 2
    folder = Path(argv[0])
    records = read_timings(folder) if folder.is_dir() else []
    if not records:
        print(f"no timings in {folder} (run `dvc repro` first)")
        return 0
    frame = pd.DataFrame(records)[["stage", "seconds", "finished"]].rename(columns={"seconds": "wall time (s)"})
    total = pd.DataFrame([{"stage": "total", "wall time (s)": frame["wall time (s)"].sum(), "finished": ""}])
    print(pd.concat([frame, total]).to_markdown(index=False, floatfmt=".1f"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
