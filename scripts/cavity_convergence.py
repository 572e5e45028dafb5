#!/usr/bin/env python3
"""Grid and lid-speed convergence of the Re 1000 lid-driven cavity (docs/validation.md).

    python3 scripts/cavity_convergence.py run N U_LAT [--sq S]   # one case, results/<case>.json
    python3 scripts/cavity_convergence.py table                  # the table of docs/validation.md

Each case is scenarios/cavity/re1000.toml (unit square, lid speed 1 m/s, viscosity
1e-3 m^2/s, MRT defaults) on N x N nodes (N odd, so that both centrelines pass through
node centres) at lattice lid speed U_LAT (c = 1/U_LAT m/s), run by `lbm-service run --threads 1` to
max|du|/max|u| < 1e-7 per 1000 steps. The probes sample the centrelines at the node
centres, so every sample is a node value; an extremum is that of the quartic through the
five nodes around the extreme node. References: Botella & Peyret (1998),
reference/botella_peyret1998_cavity_re1000.csv. Richardson extrapolation and the observed
order follow Celik et al. (2008), J. Fluids Eng. 130:078001, doi:10.1115/1.2960953, for
the three finest grids of a lid speed (refinement ratios N2/N1, N3/N2).
"""
import argparse, csv, json, math, os, re, subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RESULTS = os.path.join(ROOT, "out", "cavity_convergence")
QUANTITIES = ("u_min", "v_max", "v_min", "psi_min")


def scene(n, ulat, sq=None):
    """scenarios/cavity/re1000.toml on n x n nodes at lattice lid speed ulat, its probes at
    the node centres of the two centrelines (as lbm-service/tests/cavity_botella.rs)."""
    text = open(os.path.join(ROOT, "scenarios", "cavity", "re1000.toml")).read()
    h = 1.0 / n
    a, b = 0.5 * h, 1 - 0.5 * h
    title = f'"lid-driven cavity, Re 1000, {n}x{n}, lattice lid speed {ulat}"'
    for key, value in (("title", title), ("steps", "20000000"), ("nodes_x", n), ("nodes_y", n), ("spacing_m", repr(h)),
                       ("lattice_speed_m_s", repr(1.0 / ulat)), ("points", n)):
        text = re.sub(rf"^{key} = .*$", f"{key} = {value}", text, flags=re.M)
    ends = iter([f"[0.5, {a!r}]", f"[0.5, {b!r}]", f"[{a!r}, 0.5]", f"[{b!r}, 0.5]"])
    text = re.sub(r"^(from_m|to_m) = .*$", lambda m: f"{m.group(1)} = {next(ends)}", text, flags=re.M)
    if sq is not None:
        text = text.replace("[fluid.boundaries]", f"[fluid.mrt]\ns_q = {sq!r}\n\n[fluid.boundaries]")
    return text


def reference():
    path = os.path.join(ROOT, "reference", "botella_peyret1998_cavity_re1000.csv")
    rows = csv.DictReader(line for line in open(path) if not line.startswith("#"))
    return {r["quantity"]: float(r["value"]) for r in rows}


def read_probe(path, coord, comp):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return [float(r[coord]) for r in rows], [float(r[comp]) for r in rows]


def lagrange(xs, ys, x):
    total = 0.0
    for i in range(len(xs)):
        t = ys[i]
        for j in range(len(xs)):
            if j != i:
                t *= (x - xs[j]) / (xs[i] - xs[j])
        total += t
    return total


def extremum(s, v, sign):
    """Position and value of the extremum of the quartic through the five samples
    around the extreme sample (Newton on its derivative, by central differences)."""
    k = max(range(len(v)), key=lambda i: sign * v[i])
    k = min(max(k, 2), len(v) - 3)
    xs, ys = s[k - 2:k + 3], v[k - 2:k + 3]
    x, e = xs[2], 1e-4 * (xs[1] - xs[0])
    for _ in range(50):
        d1 = (lagrange(xs, ys, x + e) - lagrange(xs, ys, x - e)) / (2 * e)
        d2 = (lagrange(xs, ys, x + e) - 2 * lagrange(xs, ys, x) + lagrange(xs, ys, x - e)) / e**2
        dx = -d1 / d2
        x = min(max(x + dx, xs[0]), xs[4])
        if abs(dx) < 1e-12:
            break
    return x, lagrange(xs, ys, x)


def analyse(out):
    sm = json.load(open(os.path.join(out, "summary.json")))
    u_lid, length = sm["lid_speed_si"], sm["length_si"]
    y, u = read_probe(os.path.join(out, "probes", "u_vertical.csv"), "y", "ux")
    x, v = read_probe(os.path.join(out, "probes", "v_horizontal.csv"), "x", "uy")
    y, u = [t / length for t in y], [t / u_lid for t in u]
    x, v = [t / length for t in x], [t / u_lid for t in v]
    return {
        "steps": sm["steps"], "wall_s": sm["wall_time_s"], "status": sm["status"],
        "residual": sm.get("final_residual"), "tau": sm["tau"],
        "u_min": extremum(y, u, -1), "v_max": extremum(x, v, +1), "v_min": extremum(x, v, -1),
        "psi_min": [None, sm["vortex_psi_m2_s"] / (u_lid * length)],
    }


def case_name(n, ulat, sq):
    return f"n{n}_u{ulat}" + (f"_sq{sq}" if sq is not None else "")


def run(args):
    name = case_name(args.n, args.ulat, args.sq)
    d = os.path.join(RESULTS, name)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "scene.toml"), "w") as f:
        f.write(scene(args.n, args.ulat, args.sq))
    subprocess.run([args.bin, "run", os.path.join(d, "scene.toml"), "--out", os.path.join(d, "out"),
                    "--threads", "1", "--quiet", "--overwrite"], check=True)
    r = analyse(os.path.join(d, "out"))
    with open(os.path.join(RESULTS, name + ".json"), "w") as f:
        json.dump(r, f, indent=1)
    ref = reference()
    print(name, " ".join(f"{q} {r[q][1]:.6f} ({100 * (r[q][1] / ref[q] - 1):+.3f} %)" for q in QUANTITIES),
          f"steps {r['steps']} wall {r['wall_s']:.0f} s")


def richardson(n, f):
    """Observed order p, extrapolated value for grids n[0] < n[1] < n[2] with values f
    (Celik et al. 2008, Eqs. 3-4, fixed-point iteration for unequal ratios)."""
    r21, r32 = n[2] / n[1], n[1] / n[0]
    e21, e32 = f[1] - f[2], f[0] - f[1]
    if e21 == 0 or e32 / e21 <= 0:
        return float("nan"), float("nan")
    s = 1.0
    p = abs(math.log(abs(e32 / e21))) / math.log(r21)
    for _ in range(200):
        q = math.log((r21**p - s) / (r32**p - s))
        p = abs(math.log(abs(e32 / e21)) + q) / math.log(r21)
    return p, (r21**p * f[2] - f[1]) / (r21**p - 1)


def table(args):
    ref = reference()
    cases = {}
    for fn in sorted(os.listdir(RESULTS)):
        if fn.endswith(".json") and "_sq" not in fn:
            n, u = fn[1:-5].split("_u")
            case = json.load(open(os.path.join(RESULTS, fn)))
            if case["status"] == "converged":
                cases.setdefault(float(u), {})[int(n)] = case
    limits = {}
    for u in sorted(cases, reverse=True):
        grids = sorted(cases[u])
        print(f"\nlattice lid speed {u} (Ma {u * math.sqrt(3):.3f})")
        print("| N | steps | wall s | " + " | ".join(f"{q} (err BP, err extrap.)" for q in QUANTITIES) + " |")
        extra = {}
        for q in QUANTITIES:
            if len(grids) >= 3:
                g = grids[-3:]
                extra[q] = richardson(g, [cases[u][k][q][1] for k in g])
        for k in grids:
            c = cases[u][k]
            cells = []
            for q in QUANTITIES:
                v = c[q][1]
                e_ref = 100 * (v / ref[q] - 1)
                e_ex = 100 * (v / extra[q][1] - 1) if q in extra else float("nan")
                cells.append(f"{v:.5f} ({e_ref:+.3f} %, {e_ex:+.3f} %)")
            print(f"| {k} | {c['steps']} | {c['wall_s']:.0f} | " + " | ".join(cells) + " |")
        if extra:
            print("| observed order | | | " + " | ".join(f"{extra[q][0]:.2f}" for q in QUANTITIES) + " |")
            print("| extrapolated | | | " + " | ".join(
                f"{extra[q][1]:.5f} ({100 * (extra[q][1] / ref[q] - 1):+.3f} %)" for q in QUANTITIES) + " |")
            limits[u] = {q: extra[q][1] for q in QUANTITIES}
    if len(limits) >= 2:
        # The grid limits of the two slowest lid speeds, extrapolated to Ma -> 0 assuming an
        # error proportional to Ma^2.
        u1, u2 = sorted(limits)[:2]
        k = (u2 / u1) ** 2 - 1
        mach = {q: limits[u1][q] + (limits[u1][q] - limits[u2][q]) / k for q in QUANTITIES}
        print(f"\ngrid limits of lid speeds {u2} and {u1} extrapolated as Ma^2 to Ma -> 0: " + ", ".join(
            f"{q} {mach[q]:.5f} ({100 * (mach[q] / ref[q] - 1):+.3f} %)" for q in QUANTITIES))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("n", type=int)
    r.add_argument("ulat", type=float)
    r.add_argument("--sq", type=float)
    r.add_argument("--bin", default=os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")),
                                                 "release", "lbm-service"))
    sub.add_parser("table")
    a = ap.parse_args()
    run(a) if a.cmd == "run" else table(a)
