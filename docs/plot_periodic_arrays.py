"""Plots the periodic-array table of docs/validation.md (section "Both couplings from c =
0.05 to 0.6"): the Stokes drag error against Sangani & Acrivos (1982) against the solid
fraction c, one panel per relaxation time, one line per coupling and resolution.

    python3 docs/plot_periodic_arrays.py docs/validation.md docs/figures/periodic_arrays.png

Values marked `*` in the table (steady to 1e-5 but not to the tool's 1e-7) are drawn with
open markers.
"""
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from plot_style import finish, table_rows

RESOLUTIONS = ("5", "10", "20")


def percent(cell):
    """`−4.53 %` or `−38.67 %*` as (value, marked)."""
    m = re.fullmatch(r"([+−-][0-9.]+) %(\*?)", cell.strip())
    return float(m.group(1).replace("−", "-")), bool(m.group(2))


def rows(path):
    """The rows `| τ | c | K_ref | R/h ≈ 5: PSM / IBB | R/h ≈ 10 … | R/h ≈ 20 … | wall |`."""
    out = []
    for cells in table_rows(path, "| τ | c | K_ref | R/h ≈ 5", 7):
        row = dict(tau=cells[0], c=float(cells[1]))
        for r, cell in zip(RESOLUTIONS, cells[3:6]):
            psm, ibb = cell.split(" / ")
            row[("psm", r)] = percent(psm)
            row[("ibb", r)] = percent(ibb)
        out.append(row)
    return out


def main(src, dst):
    data = rows(src)
    if not data:
        sys.exit(f"no periodic-array table found in {src}")
    taus = sorted({d["tau"] for d in data}, key=float, reverse=True)
    fig, axes = plt.subplots(1, len(taus), figsize=(5 * len(taus), 4.5), sharey=True)
    colours = dict(zip(RESOLUTIONS, ("tab:red", "tab:blue", "tab:green")))
    for ax, tau in zip(axes, taus):
        sel = sorted((d for d in data if d["tau"] == tau), key=lambda d: d["c"])
        for coupling, style, name in (("psm", "-", "PSM exact"), ("ibb", "--", "interpolated")):
            for r in RESOLUTIONS:
                xs = [d["c"] for d in sel]
                ys = [d[(coupling, r)][0] for d in sel]
                ax.plot(xs, ys, style, color=colours[r], label=f"{name}, R/h ≈ {r}")
                for x, d in zip(xs, sel):
                    value, marked = d[(coupling, r)]
                    ax.plot(x, value, "o" if coupling == "psm" else "s", color=colours[r],
                            mfc="none" if marked else colours[r], ms=4)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_xlabel("solid fraction c")
        ax.set_title(f"τ = {tau}", fontsize=9)
    axes[0].set_ylabel("K / K_Sangani-Acrivos − 1 (%)")
    finish(fig, axes, "Fixed disk in a square periodic array, Stokes flow: drag error of both "
           "couplings (open: steady to 1e-5 only)", dst)


if __name__ == "__main__":
    main(*sys.argv[1:3])
