#!/usr/bin/env python3
"""The hydrodynamic load on a frozen bed under injection, for each way the fluid can see
the grains: the partially saturated method (a coupled run with every grain held fixed by
the DEM, `[coupling] fixed_particles`) and the same disks of radius R_h = k R as static
obstacles with interpolated (`obstacle_boundary = "bouzidi"`) or staircase bounce-back
(fluid-only runs). The three runs share the fluidization scene's lattice, fluid,
aperture and closure, so any difference in the load is the grains' boundary alone.

    python3 scripts/fixed_bed_drag.py setup SCENE PARTICLES OUT [--steps N]
    (cd OUT && lbm-service run psm.toml --out out-psm && lbm-service run bouzidi.toml \
        --out out-bouzidi && lbm-service run staircase.toml --out out-staircase)
    python3 scripts/fixed_bed_drag.py analyze OUT

SCENE is the `scene.toml` of a `lbm-service fluidize` run (its fluid, boundaries and
inlet are kept, its `[fluidization]` stages dropped: no settling, the injection from the
first step), PARTICLES a `particles_final.csv` of a run on it (the bed to freeze).
`analyze` prints, per run, the total vertical force on the grains over time, the final
force on all grains and on the grains whose centre lies in the column of width d_i above
the aperture (against their buoyant weight), and the pressure along the aperture's axis
(probe `axis`).
"""
import csv
import math
import re
import sys
from pathlib import Path

METHODS = ["psm", "bouzidi", "staircase"]


def setup(scene_path, particles_path, out, steps):
    src = Path(scene_path).read_text()
    grains = list(csv.DictReader(open(particles_path)))
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "packing_fixed.txt", "w") as f:
        f.write("# chimney packing v1 (id x_m y_m radius_m, SI)\n")
        f.write(f"# title: frozen bed of {particles_path}\n")
        for g in grains:
            f.write(f"{g['id']} {g['x_m']} {g['y_m']} {g['radius_m']}\n")
    k = float(re.search(r"hydraulic_radius_factor = ([0-9.eE+-]+)", src).group(1))
    (x0, x1) = aperture(src)
    probes = (
        f'\n[[probe]]\nname = "axis"\nfrom_m = [{(x0 + x1) / 2}, 0.0]\n'
        f'to_m = [{(x0 + x1) / 2}, {height(src)}]\npoints = 800\n'
    )
    output = "\n[output]\nseries_every_steps = 500\nvtk_every_steps = 0\npng = true\n"

    def with_run(s, title):
        s = re.sub(r'^title = ".*"', f'title = "{title}"', s, flags=re.M)
        return re.sub(r"\[run\]\n[^\[]*", f"[run]\nsteps = {steps}\n\n", s, count=1)

    coupled = with_run(src.split("[fluidization]")[0], "frozen bed, partially saturated cells")
    coupled = coupled.replace('packing_file = "packing.txt"', 'packing_file = "packing_fixed.txt"')
    ids = ",".join(g["id"] for g in grains)
    coupled = coupled.replace("[coupling]\n", f"[coupling]\nfixed_particles = [{ids}]\n")
    (out / "psm.toml").write_text(coupled + probes + output)
    fluid_only = src.split("[dem]")[0]
    disks = "".join(
        f'[[fluid.obstacle]]\nshape = "circle"\ncenter_m = [{g["x_m"]}, {g["y_m"]}]\n'
        f'radius_m = {k * float(g["radius_m"])}\n\n'
        for g in grains
    )
    for kind in ["bouzidi", "staircase"]:
        s = with_run(fluid_only, f"frozen bed, {kind} obstacles")
        s = s.replace("[fluid]\n", f'[fluid]\nobstacle_boundary = "{kind}"\n', 1)
        s = s.replace("[[fluid.inlet]]", disks + "[[fluid.inlet]]", 1)
        (out / f"{kind}.toml").write_text(s + probes + output)
    print(f"wrote {', '.join(m + '.toml' for m in METHODS)} to {out}")


def aperture(src):
    inlet = src.split("[[fluid.inlet]]")[1]
    lo = re.search(r"min_m = \[\s*([0-9.eE+-]+),", inlet).group(1)
    hi = re.search(r"max_m = \[\s*([0-9.eE+-]+),", inlet).group(1)
    return float(lo), float(hi)


def height(src):
    ny = int(re.search(r"nodes_y = (\d+)", src).group(1))
    h = float(re.search(r"spacing_m = ([0-9.eE+-]+)", src).group(1))
    return ny * h


def number(src, key):
    return float(re.search(rf"{key} = ([0-9.eE+-]+)", src).group(1))


def analyze(out):
    src = (out / "psm.toml").read_text()
    rho_f = number(src, "density_kg_m3")
    rho_g = float(re.findall(r"density_kg_m3 = ([0-9.eE+-]+)", src)[1])
    g = abs(float(re.search(r"gravity_m_s2 = \[\s*[0-9.eE+-]+,\s*([0-9.eE+-]+)", src).group(1)))
    c = number(src, "lattice_speed_m_s")
    x0, x1 = aperture(src)
    grains = [l.split() for l in open(out / "packing_fixed.txt") if not l.startswith("#")]
    weight = {int(i): math.pi * float(r) ** 2 * (rho_g - rho_f) * g for i, _, _, r in grains}
    column = [int(i) for i, x, _, _ in grains if x0 <= float(x) <= x1]
    print(
        f"{len(grains)} grains, buoyant weight {sum(weight.values()):.2f} N/m; "
        f"{len(column)} with their centre above the aperture, {sum(weight[i] for i in column):.3f} N/m"
    )
    print("| method | steps | total F_y on the grains (N/m) | F_y on the column's grains (N/m) | F_y / weight, column | axis pressure at the bed's base (Pa) |")
    print("|---|---|---|---|---|---|")
    for m in METHODS:
        d = out / f"out-{m}"
        if not (d / "summary.json").exists():
            continue
        rows = list(csv.reader(open(d / "series.csv")))
        head, last = rows[0], rows[-1]
        if m == "psm":
            fin = {
                int(p["id"]): float(p["fy_n_m"])
                for p in csv.DictReader(open(d / "particles_final.csv"))
            }
        else:
            # Obstacles 0 and 1 are the bottom wall's two halves; the grains follow in order.
            n_walls = len(head) - 6 - 3 * len(grains)
            assert n_walls % 3 == 0
            first = n_walls // 3
            fin = {
                j: float(last[head.index(f"obstacle{j + first}_fy_n_m")]) for j in range(len(grains))
            }
        axis = list(csv.DictReader(open(d / "probes" / "axis.csv")))
        p = [(float(q["y"]), (float(q["rho"]) - rho_f) * c * c / 3) for q in axis]
        top = [v for y, v in p if y > 0.9 * p[-1][0]]
        base = [v for y, v in p if y < 2e-3]
        dp = sum(base) / len(base) - sum(top) / len(top)
        col = sum(fin[i] for i in column)
        print(
            f"| {m} | {last[0]} | {sum(fin.values()):.2f} | {col:.3f} | "
            f"{col / sum(weight[i] for i in column):.2f} | {dp:.0f} |"
        )


def main():
    if len(sys.argv) >= 5 and sys.argv[1] == "setup":
        steps = int(sys.argv[sys.argv.index("--steps") + 1]) if "--steps" in sys.argv else 12500
        setup(sys.argv[2], sys.argv[3], Path(sys.argv[4]), steps)
    elif len(sys.argv) == 3 and sys.argv[1] == "analyze":
        analyze(Path(sys.argv[2]))
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()
