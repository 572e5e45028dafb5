#!/usr/bin/env python3
"""Speed of two builds side by side on the same host: the fluid-only kernel
(`lbm-service bench --json`, MRT, 2 threads) and the S10 coupled step
(`lbm-service run scenarios/fluidization/s10_bench.toml`, `summary.json` step_breakdown),
in alternating runs (the order swapped every pair), medians over the pairs.

    python3 scripts/speed_ratio.py BASE_BIN_DIR NEW_BIN_DIR [PAIRS]

Each BIN_DIR holds `lbm-service` and `dem-adapter` of one build (e.g. `git worktree add`
of the older commit, built with its own CARGO_TARGET_DIR, binaries copied to a folder).
The new build is also run with `fluid.precision = "f32"`; a build without that key
(older than the f32 storage) is measured in f64 only. Run from the repository root.
"""
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

SCENE = Path("scenarios/fluidization/s10_bench.toml")


def bench(bin_dir):
    out = subprocess.run(
        [str(bin_dir / "lbm-service"), "bench", "--json", "--reps", "5", "--steps", "10"],
        check=True, capture_output=True, text=True).stdout
    r = {}
    for c in json.loads(out)["cases"]:
        if c["collision"] == "mrt" and c["threads"] == 2:
            r[(c.get("precision", "f64"), c["boundaries"])] = c["mlups"]
    return r


def coupled(bin_dir, precision, tmp):
    scene = SCENE
    if precision == "f32":
        text = SCENE.read_text().replace("\n[fluid]\n", '\n[fluid]\nprecision = "f32"\n', 1)
        scene = Path(tmp) / "s10_f32.toml"
        scene.write_text(text.replace('"../packings/', f'"{SCENE.parent.resolve()}/../packings/'))
    out = Path(tmp) / f"run-{precision}"
    subprocess.run([str(bin_dir / "lbm-service"), "run", str(scene), "--out", str(out)],
                   check=True, capture_output=True, text=True)
    b = json.loads((out / "summary.json").read_text())["step_breakdown"]
    subprocess.run(["rm", "-rf", str(out)], check=True)
    return b["total_s"], b["fluid_kernel_s"], b["fluid_only_mlups"]


def main():
    base, new = Path(sys.argv[1]), Path(sys.argv[2])
    pairs = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    runs = {"base": [], "new": [], "new f32": []}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(pairs):
            order = [("base", base, "f64"), ("new", new, "f64"), ("new f32", new, "f32")]
            if k % 2:
                order.reverse()
            for name, d, precision in order:
                mlups = bench(d) if name != "new f32" else None
                step = coupled(d, precision, tmp)
                runs[name].append((mlups, step))
                print(f"pair {k + 1} {name}: bench {mlups}, coupled step {step}", flush=True)
    med = statistics.median
    print("\n| build | fluid-only MRT 2 thr f64 periodic / walls | f32 periodic / walls "
          "| S10 step total | S10 fluid kernel | S10 run's fluid-only MLUPS |")
    print("|---|---|---|---|---|---|")
    for name in runs:
        rs = runs[name]
        cols = []
        if name != "new f32":
            for p in ["f64", "f32"]:
                vals = [[r[0].get((p, w)) for r in rs] for w in ["periodic", "walls"]]
                cols.append(" / ".join("-" if None in v else f"{med(v):.0f}" for v in vals))
        else:
            cols = ["(above)", "(above)"]
        total = med(r[1][0] for r in rs) * 1e3
        kernel = med(r[1][1] for r in rs) * 1e3
        fo = med(r[1][2] for r in rs)
        print(f"| {name} | {cols[0]} | {cols[1]} | {total:.2f} ms | {kernel:.2f} ms | {fo:.0f} |")
    for name in ["new", "new f32"]:
        ratio = med(b[1][0] / n[1][0] for b, n in zip(runs["base"], runs[name]))
        print(f"S10 step, base / {name}: median of the pairs' ratios {ratio:.2f}")
    for p in ["f64", "f32"]:
        for w in ["periodic", "walls"]:
            rs = [n[0].get((p, w), 0) / b[0][("f64", w)] for b, n in zip(runs["base"], runs["new"])]
            print(f"fluid-only MRT 2 threads {w}, new {p} / base f64: median ratio {med(rs):.2f}")


if __name__ == "__main__":
    main()
