#!/usr/bin/env python3
"""Writes a variant of the demo scene (`scenarios/fluidization/demo.toml`) for the reduced-bed
studies of docs/fluidization.md: another viscosity (set I: 2e-6 m²/s), injection velocity,
coupling, friction coefficient, hydraulic-radius factor or stopping rule. The packing path
is made absolute, so the scene runs from anywhere.

    python3 scripts/demo_variant.py OUT.toml --viscosity 2e-6 --velocity 0.1 \
        [--method psm|bouzidi] [--friction 0.3] [--k 0.8] [--until chimney|steady|duration]
    target/release/lbm-service run OUT.toml --out DIR --threads 1

Each option replaces one line of the demo scene; a line that is not found once is an error
(the demo scene changed: update this script).
"""
import argparse
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEMO = ROOT / "scenarios" / "fluidization" / "demo.toml"


def replace_line(text, pattern, line):
    """`text` with the one line matching `pattern` (a regex anchored at a line) replaced."""
    new, count = re.subn(pattern, line, text, flags=re.M)
    if count != 1:
        raise SystemExit(f"{DEMO}: expected one line matching {pattern!r}, found {count}")
    return new


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out", type=Path)
    p.add_argument("--viscosity", type=float, required=True, help="m²/s")
    p.add_argument("--velocity", type=float, required=True, help="injection velocity U, m/s")
    p.add_argument("--method", choices=["psm", "bouzidi"], default="psm")
    p.add_argument("--friction", type=float, default=0.3)
    p.add_argument("--k", type=float, default=0.8, help="hydraulic radius factor")
    p.add_argument("--until", choices=["chimney", "steady", "duration"], default="chimney")
    a = p.parse_args()
    text = DEMO.read_text()
    title = (f"Demo bed, nu = {a.viscosity:g} m2/s, U = {a.velocity:g} m/s, {a.method}, "
             f"friction {a.friction:g}, k = {a.k:g}")
    text = replace_line(text, r"^title = .*$", f'title = "{title}"')
    text = replace_line(text, r"^viscosity_m2_s = .*$", f"viscosity_m2_s = {a.viscosity!r}")
    text = replace_line(text, r"^velocity_m_s = \[0\.0, .*\]$",
                        f"velocity_m_s = [0.0, {a.velocity!r}]")
    packing = (DEMO.parent / "../packings/demo.txt").resolve()
    text = replace_line(text, r"^packing_file = .*$", f'packing_file = "{packing}"')
    text = replace_line(text, r"^friction = .*$", f"friction = {a.friction!r}")
    text = replace_line(text, r"^hydraulic_radius_factor = .*$",
                        f'method = "{a.method}"\nhydraulic_radius_factor = {a.k!r}')
    text = replace_line(text, r"^until = .*$", f'until = "{a.until}"')
    header = (f"# Written by scripts/demo_variant.py from scenarios/fluidization/demo.toml: "
              f"{title}, until {a.until}.\n# The comments below are the demo's and describe "
              f"it, not this variant.\n")
    a.out.write_text(header + text)


if __name__ == "__main__":
    main()
