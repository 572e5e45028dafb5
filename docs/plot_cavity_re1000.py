"""Plots the cavity convergence table of docs/validation.md (section "Fluid: cavity at Re
1000, grid and lid-speed convergence"): the largest of the four extrema's errors against
Botella & Peyret (1998) against the grid and against the run's wall time, one line per
lattice lid speed.

    python3 docs/plot_cavity_re1000.py docs/validation.md docs/figures/cavity_re1000.png
"""
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from plot_style import finish, table_rows


def seconds(cell):
    m = re.fullmatch(r"([0-9]+) s", cell)
    return float(m.group(1)) if m else None


def rows(path):
    """The grid rows `| lid speed (Ma) | N | τ | steps | wall | u_min | v_max | v_min | ψ_min |`,
    each extremum's cell `value: error vs reference / error vs extrapolation`."""
    out = []
    for cells in table_rows(path, "| lid speed (Ma) | N |", 9):
        if not cells[1].endswith("²"):
            continue
        errors = []
        for cell in cells[5:9]:
            m = re.search(r": ([+−-][0-9.]+) /", cell)
            errors.append(abs(float(m.group(1).replace("−", "-"))))
        out.append(dict(lid=cells[0].split()[0], n=int(cells[1][:-1]),
                        wall=seconds(cells[4]), error=max(errors)))
    return out


def main(src, dst):
    data = rows(src)
    if not data:
        sys.exit(f"no cavity convergence table found in {src}")
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for lid in sorted({d["lid"] for d in data}, reverse=True):
        sel = sorted((d for d in data if d["lid"] == lid), key=lambda d: d["n"])
        label = f"lattice lid speed {lid}"
        a.loglog([d["n"] for d in sel], [d["error"] for d in sel], "o-", label=label)
        b.loglog([d["wall"] for d in sel], [d["error"] for d in sel], "o-", label=label)
        for d in sel:
            b.annotate(f"{d['n']}²", (d["wall"], d["error"]), fontsize=7, xytext=(4, 2),
                       textcoords="offset points")
    for ax in (a, b):
        ax.axhline(1.0, color="k", ls=":", lw=0.8, label="1 %")
        ax.axhline(0.1, color="k", ls="--", lw=0.8, label="0.1 %")
        ax.set_ylabel("largest error of u_min, v_max, v_min, ψ_min (%)")
    a.set_xlabel("grid N (nodes per side)")
    a.set_xticks([65, 129, 257])
    a.set_xticklabels(["65", "129", "257"])
    a.minorticks_off()
    b.set_xlabel("wall time (s, one thread, shared 2-core host)")
    finish(fig, (a, b), "Lid-driven cavity, Re 1000, against Botella & Peyret (1998)", dst)


if __name__ == "__main__":
    main(*sys.argv[1:3])
