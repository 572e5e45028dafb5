"""Plots the Schäfer & Turek 2D-1 cylinder table of docs/validation.md (section "Fluid:
loads on static obstacles"): the error of c_D, c_L and Δp outside the reference interval
against the run's wall time, one series per wall treatment (staircase, interpolated
bounce-back, partially saturated disk), each point labelled with its D/h and variant.

    python3 docs/plot_cylinder_re20.py docs/validation.md docs/figures/cylinder_re20.png

A value inside the reference interval has no error to plot on a log axis; it is drawn at
the axis floor with an open marker.
"""
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
from plot_style import finish, table_rows

FLOOR = 0.01  # % : where values inside the reference interval are drawn
SERIES = (("staircase", "staircase (half-way bounce-back)"),
          ("bouzidi", "interpolated bounce-back (Bouzidi)"),
          ("partially saturated", "partially saturated disk (PSM)"))


def error(cell):
    """The signed percentage of `5.685 (+1.70 %)`; 0 inside the interval; None if absent."""
    if "in the interval" in cell:
        return 0.0
    m = re.search(r"\(([+−-][0-9.]+) %\)", cell)
    return float(m.group(1).replace("−", "-")) if m else None


def minutes(cell):
    """`3.5 min`, `107 s`, `about 20 min` as minutes."""
    m = re.search(r"([0-9.]+) (min|s)\b", cell)
    if not m:
        return None
    value = float(m.group(1))
    return value if m.group(2) == "min" else value / 60.0


def variant(wall):
    """A short label of the row's variant: its lattice speed and run length."""
    parts = []
    if "half the lattice velocity" in wall:
        parts.append("Ma/2")
    if "s_q` = 0.5" in wall:
        parts.append("s_q 0.5")
    if "150 s" in wall:
        parts.append("150 s")
    return ", ".join(parts)


def rows(path):
    """The rows `| wall | D/h | steps | c_D | c_L | Δp | wall time | bound |`."""
    out = []
    for cells in table_rows(path, "| wall | D/h | steps | c_D", 8):
        series = next((key for key, _ in SERIES if cells[0].startswith(key)), None)
        if series is None or not cells[1].isdigit():
            continue
        out.append(dict(series=series, d_over_h=int(cells[1]), variant=variant(cells[0]),
                        cd=error(cells[3]), cl=error(cells[4]), dp=error(cells[5]),
                        minutes=minutes(cells[6])))
    return out


def main(src, dst):
    data = [d for d in rows(src) if d["minutes"] is not None]
    if not data:
        sys.exit(f"no Schäfer–Turek table found in {src}")
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.5))
    for ax, key, name in zip(axes, ("cd", "cl", "dp"), ("c_D", "c_L", "Δp")):
        for (series, label), colour in zip(SERIES, ("tab:grey", "tab:blue", "tab:orange")):
            sel = [d for d in data if d["series"] == series and d[key] is not None]
            if not sel:
                continue
            for d in sel:
                inside = d[key] == 0.0
                y = FLOOR if inside else abs(d[key])
                ax.loglog(d["minutes"], y, "o", color=colour,
                          mfc="none" if inside else colour)
                ax.annotate(f"D/h {d['d_over_h']}" + (f", {d['variant']}" if d["variant"] else ""),
                            (d["minutes"], y), fontsize=6, xytext=(4, 2),
                            textcoords="offset points")
            ax.plot([], [], "o", color=colour, label=label)
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            axis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("wall time (min, shared 2-core host; one or two threads, see the table)")
        ax.set_ylabel(f"|{name} error| outside the reference interval (%)")
        ax.set_title(name, fontsize=9)
    finish(fig, axes, "Cylinder in a channel, Re 20 (Schäfer & Turek 2D-1): error against run "
           "time (open markers: inside the interval)", dst)


if __name__ == "__main__":
    main(*sys.argv[1:3])
