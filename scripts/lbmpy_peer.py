#!/usr/bin/env python3
"""Peer comparison for the fluid kernel: lbmpy's generated D2Q9 MRT kernels timed on the
benchmark lattice of `lbm-service bench` (1385 × 801, periodic), beside that bench's MRT
2-thread rows run in the same minutes.

    python3 -m venv /tmp/lbmpy-venv          # Python >= 3.12 for lbmpy 2.1; 3.11 gets 2.0
    /tmp/lbmpy-venv/bin/pip install lbmpy py-cpuinfo
    /tmp/lbmpy-venv/bin/python scripts/lbmpy_peer.py \
        --lbm-service target/release/lbm-service [--service-first] [--json] \
        [--steps 10] [--reps 7]

py-cpuinfo is what pystencils asks to detect the host's SIMD instruction sets; without it
no vector target is found. Generating the six kernels takes one to two minutes (sympy;
later runs reuse the compiled kernels from the user cache); g++ with OpenMP must be on
the PATH. Measured with lbmpy 2.1.1 and pystencils 2.1 (Python 3.12); lbmpy 2.0 /
pystencils 2.0 on Python 3.11 run the script unchanged.

The method, as `lbm-service/src/kernel/collision/mrt.rs`: lbmpy's `Method.MRT` with
`weighted=False`, whose unweighted Gram-Schmidt basis for D2Q9 is exactly the
Lallemand–Luo (2000) rows `1, 3|c|²−4, 9c_x²c_y²−6|c|²+4, c_x, (3|c|²−5)c_x, c_y,
(3|c|²−5)c_y, c_x²−c_y², c_x c_y` (lbmpy's default, `weighted=True`, orthogonalises with
the lattice weights and gives other rows, e.g. 3|c|²−2 for the energy: that is the one
choice the API forces to be made explicit), with `compressible=True` (equilibrium moments in ρu, as the
project's; lbmpy's default is the incompressible form) and the equilibrium truncated at
second order. Rates as the bench case (`lbm-service/src/bench.rs`: τ = 0.6, MRT with the
defaults of `MrtRates::resolve` in `scene/src/fluid.rs`): s_ν = 1/τ on
c_x²−c_y² and c_x c_y, s_e = 1.64 on the energy (bulk), s_q = max(8(2−s_ν)/(8−s_ν), 0.8)
= 0.8 on the energy flux, s_ε = 1.54 on the energy square; lbmpy takes them as
`relaxation_rates=[s_ν, s_e, s_q, s_ε]` (shear, bulk, then one per remaining group in
order of moment order). `check_method` asserts the moment-to-rate map before timing.

Storage as the project's: f64 populations as they are, f32 ones as deviations from the
weights (lbmpy's `zero_centered=True`, like `lbm-service/src/kernel/storage.rs`). Differences
that remain: lbmpy's f32 kernels also compute in f32 (the project computes in f64); the
project's periodic bench case runs its Guo forcing with a zero force, lbmpy's has no
force term; lbmpy's periodicity is a ghost layer filled by numpy copies after each step
(`LBMPeriodicityHandling`), timed with the step; g++ compiles with `-Ofast` (fast-math)
where the Rust kernel keeps IEEE semantics.

Code generation: pystencils `CreateKernelConfig` with the best vector target the host
reports (`Target.auto_cpu()`: X86_AVX, i.e. AVX2 + FMA, on a Zen 3; X86_AVX512 where
the host has it), `cpu.vectorize` enabled with `assume_inner_stride_one` (structure-of-
arrays fields, x innermost), no non-temporal stores, unaligned loads; `cpu.openmp`
enabled with `num_threads` = `--threads` (2), static schedule over the rows; pystencils'
default CPU JIT (`g++ -Ofast -fopenmp -march=native`). Streaming patterns: `pull` (two
fields, swapped after each step) and `aa` (one field in place; lbmpy's EVEN kernel, a
local collision, alternated with its ODD kernel, which reads and writes the neighbours).

Timing as `lbm-service bench`: each case is initialised at equilibrium with ρ = 1 and
the bench's u = (0.01, 0), on which a small shear wave u_x += 1e-3 sin(2π·20 y/801)
rides, warmed up by one pair of steps, then timed `--reps` times over `--steps` steps
(even, so AA runs whole pairs); the median gives MLUPS = nodes × steps / time. Then
(`Case.check`, after at least 200 steps in all) the mean density and u_y must be
unchanged and the wave must have decayed at ν = (τ − ½)/3 to 5 %: a kernel that does not
stream, or relaxes the shear at another rate, fails the script.
"""
import argparse
import json
import platform
import statistics
import subprocess
import time

import lbmpy
import numpy as np
import pystencils as ps
import sympy as sp
from lbmpy import LBMConfig, LBMOptimisation, LBStencil, Method, Stencil
from lbmpy.advanced_streaming import LBMPeriodicityHandling, Timestep
from lbmpy.creationfunctions import create_lb_function
from lbmpy.moments import MOMENT_SYMBOLS
from lbmpy.macroscopic_value_kernels import (macroscopic_values_getter,
                                             macroscopic_values_setter)
from pystencils.codegen.config import CpuOptions, OpenMpOptions, VectorizationOptions
from pystencils.jit.cpu.compiler_info import CompilerInfo

NX, NY = 1385, 801
TAU = 0.6
S_NU = 1.0 / TAU
S_E = 1.64
S_EPS = 1.54
S_Q = max(8.0 * (2.0 - S_NU) / (8.0 - S_NU), 0.8)
U0 = (0.01, 0.0)
# A shear wave u_x += WAVE_U sin(WAVE_K y) on the bench flow, for the check after timing.
WAVE_U = 1e-3
WAVE_K = 2.0 * np.pi * 20 / NY
CHECK_STEPS = 200
DTYPES = {"f64": np.float64, "f32": np.float32}


def lbm_config(pattern, precision, timestep):
    """The project's MRT (module docstring) for one streaming pattern and time step."""
    return LBMConfig(stencil=LBStencil(Stencil.D2Q9), method=Method.MRT, weighted=False,
                     compressible=True, zero_centered=precision == "f32",
                     relaxation_rates=[S_NU, S_E, S_Q, S_EPS],
                     streaming_pattern=pattern, timestep=timestep)


def check_method(method):
    """Asserts that `method` relaxes the Lallemand–Luo moments at the project's rates."""
    x, y = MOMENT_SYMBOLS[:2]
    c2 = x**2 + y**2
    expected = {1: 0.0, x: 0.0, y: 0.0, 3 * c2 - 4: S_E,
                9 * x**2 * y**2 - 6 * c2 + 4: S_EPS,
                3 * x * y**2 - 2 * x: S_Q, 3 * x**2 * y - 2 * y: S_Q,
                x**2 - y**2: S_NU, x * y: S_NU}
    got = {}
    for moment, info in method.relaxation_info_dict.items():
        row = [e for e in expected if sp.expand(moment - e) == 0]
        assert row, f"lbmpy relaxes a moment outside the Lallemand-Luo basis: {moment}"
        got[row[0]] = float(info.relaxation_rate)
    assert got == expected, f"lbmpy's rates differ from the project's: {got}"


def kernel_config(precision, threads, target):
    """pystencils options: SIMD for `target`, OpenMP on `threads` threads."""
    cpu = CpuOptions(openmp=OpenMpOptions(enable=True, num_threads=threads),
                     vectorize=VectorizationOptions(enable=True, assume_inner_stride_one=True))
    return ps.CreateKernelConfig(target=target, default_dtype=DTYPES[precision], cpu=cpu)


class Case:
    """One lbmpy kernel set on the periodic lattice, started from the bench's flow."""

    def __init__(self, pattern, precision, threads, target):
        self.pattern = pattern
        self.precision = precision
        self.steps_done = 0
        dtype = DTYPES[precision]
        self.dh = ps.create_data_handling((NX, NY), periodicity=True,
                                          default_target=ps.Target.CPU)
        src = self.dh.add_array("src", values_per_cell=9, dtype=dtype)
        self.dh.add_array("rho", values_per_cell=1, dtype=dtype)
        self.dh.add_array("u", values_per_cell=2, dtype=dtype)
        if pattern == "pull":
            dst = self.dh.add_array_like("dst", "src")
            self.timesteps = [Timestep.BOTH]
            optimisation = LBMOptimisation(symbolic_field=src, symbolic_temporary_field=dst)
        else:
            self.timesteps = [Timestep.EVEN, Timestep.ODD]
            optimisation = LBMOptimisation(symbolic_field=src)
        config = kernel_config(precision, threads, target)
        self.kernels = [create_lb_function(lbm_config=lbm_config(pattern, precision, t),
                                           lbm_optimisation=optimisation, config=config)
                        for t in self.timesteps]
        self.method = self.kernels[0].method
        check_method(self.method)
        self.periodicity = LBMPeriodicityHandling(self.method.stencil, self.dh, "src",
                                                  streaming_pattern=pattern)
        # The populations' layout after a whole number of (even, odd) pairs.
        self.layout = Timestep.BOTH if pattern == "pull" else Timestep.ODD
        self.set_equilibrium()

    def macroscopic(self, setter_or_getter):
        """Runs lbmpy's setter or getter of ρ and u between `src` and `rho`, `u`."""
        fields = self.dh.fields
        assignments = setter_or_getter(self.method, fields["rho"], fields["u"], fields["src"],
                                       streaming_pattern=self.pattern,
                                       previous_timestep=self.layout)
        kernel = ps.create_kernel(assignments, default_dtype=DTYPES[self.precision])
        self.dh.run_kernel(kernel.compile())

    def set_equilibrium(self):
        """Equilibrium at ρ = 1 and u = U0 plus the shear wave; in the AA layout the setter
        writes some populations into the ghost layers, which the periodicity moves in."""
        y = np.arange(-1, NY + 1)
        self.dh.cpu_arrays["rho"][...] = 1.0
        self.dh.cpu_arrays["u"][..., 0] = U0[0] + WAVE_U * np.sin(WAVE_K * y)
        self.dh.cpu_arrays["u"][..., 1] = U0[1]
        self.macroscopic(macroscopic_values_setter)
        self.periodicity(self.layout)

    def step(self):
        """One time step: the kernel of its parity, then the periodic ghost layers."""
        k = self.steps_done % len(self.kernels)
        self.dh.run_kernel(self.kernels[k])
        if self.pattern == "pull":
            self.dh.swap("src", "dst")
        self.periodicity(self.timesteps[k])
        self.steps_done += 1

    def check(self):
        """Raises unless, after at least CHECK_STEPS steps, ρ and u_y kept their means and
        the shear wave decayed at ν = (τ − ½)/3 to 5 % (the start from equilibrium
        lengthens the decay by about two steps): the kernels stream, and relax the shear
        moments at s_ν."""
        while self.steps_done < CHECK_STEPS:
            self.step()
        self.macroscopic(macroscopic_values_getter)
        rho = self.dh.cpu_arrays["rho"][1:-1, 1:-1]
        u = self.dh.cpu_arrays["u"][1:-1, 1:-1].astype(np.float64)
        y = np.arange(NY)
        amplitude = 2.0 * np.mean((u[..., 0] - U0[0]) * np.sin(WAVE_K * y))
        nu = -np.log(amplitude / WAVE_U) / (WAVE_K**2 * self.steps_done)
        tol = 1e-4 if self.precision == "f32" else 1e-10
        if (abs(rho.mean() - 1.0) > tol or abs(u[..., 1].mean() - U0[1]) > tol
                or abs(nu / ((TAU - 0.5) / 3.0) - 1.0) > 0.05):
            raise RuntimeError(f"lbmpy {self.pattern} {self.precision}: after "
                               f"{self.steps_done} steps mean rho {rho.mean()}, u_y "
                               f"{u[..., 1].mean()}, shear-wave viscosity {nu}")


def time_case(case, steps, reps):
    """MLUPS of `case`: median of `reps` timings of `steps` steps after a warm-up pair."""
    case.step()
    case.step()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        for _ in range(steps):
            case.step()
        times.append(time.perf_counter() - t)
    return NX * NY * steps / statistics.median(times) / 1e6


def lbmpy_rows(steps, reps, threads):
    """MLUPS of the four lbmpy cases, each checked after its timing."""
    target = ps.Target.auto_cpu()
    rows = []
    for precision in ("f64", "f32"):
        for pattern in ("pull", "aa"):
            case = Case(pattern, precision, threads, target)
            mlups = time_case(case, steps, reps)
            case.check()
            rows.append({"code": "lbmpy", "pattern": pattern, "precision": precision,
                         "threads": threads, "mlups": mlups})
    return rows


def lbm_service_rows(path, steps, reps):
    """`PATH bench --json`'s MRT 2-thread periodic rows."""
    out = subprocess.run([path, "bench", "--json", "--steps", str(steps), "--reps", str(reps),
                          "--size", str(NX), str(NY)],
                         check=True, capture_output=True, text=True).stdout
    return [{"code": "lbm-service", "pattern": "in-place", "precision": c["precision"],
             "threads": 2, "mlups": c["mlups"]}
            for c in json.loads(out)["cases"]
            if c["collision"] == "mrt" and c["threads"] == 2 and c["boundaries"] == "periodic"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--lbm-service", metavar="PATH",
                        help="also run PATH bench --json and print its MRT 2-thread rows")
    parser.add_argument("--service-first", action="store_true",
                        help="run PATH bench before the lbmpy cases (to alternate the order "
                             "between runs)")
    parser.add_argument("--steps", type=int, default=10, help="steps per repetition (even)")
    parser.add_argument("--reps", type=int, default=7, help="timed repetitions per case")
    parser.add_argument("--threads", type=int, default=2, help="OpenMP threads")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    if args.steps < 2 or args.steps % 2 or args.reps < 1:
        parser.error("--steps must be even and at least 2, --reps at least 1")

    runs = [lambda: lbmpy_rows(args.steps, args.reps, args.threads)]
    if args.lbm_service:
        runs.append(lambda: lbm_service_rows(args.lbm_service, args.steps, args.reps))
        if args.service_first:
            runs.reverse()
    rows = [row for run in runs for row in run()]

    report = {"lbmpy": lbmpy.__version__, "pystencils": ps.__version__,
              "python": platform.python_version(), "target": ps.Target.auto_cpu().name,
              "cxxflags": " ".join(CompilerInfo.get_default().cxxflags()),
              "lattice": [NX, NY], "tau": TAU,
              "rates": {"s_nu": S_NU, "s_e": S_E, "s_eps": S_EPS, "s_q": S_Q},
              "steps": args.steps, "reps": args.reps, "cases": rows}
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print(f"lbmpy {report['lbmpy']}, pystencils {report['pystencils']}, target "
          f"{report['target']}, {report['cxxflags']}")
    print(f"D2Q9 MRT on {NX} × {NY}, periodic, {args.steps} steps × {args.reps} reps, median:")
    print("| code | pattern | precision | threads | MLUPS |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['code']} | {r['pattern']} | {r['precision']} | {r['threads']} "
              f"| {r['mlups']:.1f} |")


if __name__ == "__main__":
    main()
