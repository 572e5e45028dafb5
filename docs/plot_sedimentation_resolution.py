"""Plots the sedimentation drag against resolution (docs/validation.md, section
"Sedimentation: drag against resolution"): λ = F/(μU) against R/h, and its distance from
the finest lattice of the same Re against the cost in node updates.

    python3 docs/plot_sedimentation_resolution.py docs/validation.md docs/figures/sedimentation_resolution.png
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.ticker import NullFormatter
from plot_style import finish, table_rows

FAXEN_LAMBDA = 10.558  # creeping flow, d/W = 0.125 (reference/cylinder_confined_faxen_stokes.csv)


def rows(path):
    """The rows `| Re | h | Re | C_D | λ | … | node updates | wall s |` of the table."""
    return [dict(target=cells[0], r_over_h=float(cells[1][2:]) / 2.0, lam=float(cells[4]),
                 cost=float(cells[7]))
            for cells in table_rows(path, "| Re (target) | h | Re | C_D | λ |", 9)
            if cells[1].startswith("d/")]


def main(src, dst):
    data = rows(src)
    if not data:
        sys.exit(f"no resolution table found in {src}")
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for target in sorted({d["target"] for d in data}, key=float):
        sel = sorted((d for d in data if d["target"] == target), key=lambda d: d["r_over_h"])
        a.semilogx([d["r_over_h"] for d in sel], [d["lam"] for d in sel], "o-",
                   label=f"Re ≈ {target}")
        finest = sel[-1]
        coarse = sel[:-1]
        b.loglog([d["cost"] for d in coarse],
                 [abs(d["lam"] / finest["lam"] - 1) * 100 for d in coarse], "o-",
                 label=f"Re ≈ {target} (vs R/h = {finest['r_over_h']:g})")
    a.axhline(FAXEN_LAMBDA, color="k", ls="--", lw=0.8, label="Faxén, creeping flow")
    a.set_xlabel("R / h")
    a.set_ylabel("λ = F / (μ U)")
    a.set_xticks([5, 10, 20])
    a.set_xticklabels(["5", "10", "20"])
    a.xaxis.set_minor_formatter(NullFormatter())
    b.set_xlabel("node updates (nodes × steps)")
    b.set_ylabel("|λ / λ_finest − 1|  (%)")
    finish(fig, (a, b), "Disk settling in a channel (d/W = 0.125): drag against resolution", dst)


if __name__ == "__main__":
    main(*sys.argv[1:3])
