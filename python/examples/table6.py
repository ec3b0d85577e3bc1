"""Notebook-style example: the paper's Table 6 (peak RCF1n with different road
excitation) as a small study, plotted with matplotlib.

    python python/examples/table6.py --replicates 20 --out out/table6-py

Each cell's box shows the peak RCF1n over its road realisations; the cross marks the
value the paper prints for its single realisation.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt

import rollsweep

ROOT = Path(__file__).resolve().parents[2]
PAPER = {  # Table 6 of Li et al. (2013), one realisation per row
    "without road": 0.7227,
    "coh2, class C": 0.8144,
    "coh3, class B": 0.7658,
    "coh3, class C": 0.8105,
    "coh3, class D": 1.068,
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--replicates", type=int, default=20)
    ap.add_argument("--out", type=Path, default=None, help="study folder (new); default a temporary one")
    ap.add_argument("--png", type=Path, default=Path("table6.png"))
    args = ap.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="rollsweep-")) / "table6"

    print(rollsweep.plan(ROOT / "studies/paper/table6.toml", replicates=args.replicates)["plan"]["jobs"], "jobs")
    study = rollsweep.run(ROOT / "studies/paper/table6.toml", out, replicates=args.replicates)

    jobs = study.jobs()  # a pyarrow.Table, one row per job: cell label, seed, every figure
    labels = list(PAPER)
    rows = list(zip(jobs.column("label").to_pylist(), jobs.column("peak_rcf1n").to_pylist()))
    data = [[peak for label, peak in rows if label == row] for row in labels]

    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.boxplot(data, tick_labels=labels)
    ax.plot(range(1, len(labels) + 1), [PAPER[l] for l in labels], "rx", label="paper (one road)")
    ax.set_ylabel("peak RCF1n")
    ax.set_title(f"Table 6: fishhook 1a at 54 km/h on rough roads ({args.replicates} roads per row)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.png, dpi=120)
    print(f"wrote {args.png} ({study})")


if __name__ == "__main__":
    main()
