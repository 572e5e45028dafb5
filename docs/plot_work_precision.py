"""Plots the work-precision table of `lbm-service work-precision` (docs/work_precision.md):
drag error against resolution and against wall time, one line per coupling choice.

    cargo run --release -p lbm-service -- work-precision > docs/work_precision.md
    python3 docs/plot_work_precision.py docs/work_precision.md docs/figures/work_precision.png
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from plot_style import finish


def rows(path):
    out = []
    for line in open(path):
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 9 and cells[0].replace(".", "").isdigit():
            out.append(
                dict(r=float(cells[0]), k=cells[2], method=cells[3],
                     err=abs(float(cells[6].replace("%", "").replace("+", ""))),
                     wall=float(cells[8]))
            )
    return out


def main(src, dst):
    data = rows(src)
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for key in sorted({(d["method"], d["k"]) for d in data}):
        sel = [d for d in data if (d["method"], d["k"]) == key]
        label = f"{key[0]}, k = {key[1]}"
        a.loglog([d["r"] for d in sel], [d["err"] for d in sel], "o-", label=label)
        b.loglog([d["wall"] for d in sel], [d["err"] for d in sel], "o-", label=label)
    a.set_xlabel("R / h")
    a.set_ylabel("|K / K_Sangani-Acrivos - 1|  (%)")
    b.set_xlabel("wall time (s, 2 cores)")
    b.set_ylabel("|error| (%)")
    finish(fig, (a, b), "Fixed disk in a square periodic array, c = 0.1: drag error vs resolution and cost", dst)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
