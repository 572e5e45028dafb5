//! `lbm-service bench`: the bandwidth and MLUPS table, and its JSON form.

use clap::Args;
use lbm::bench::{self, Stores, Walls, PATTERN};
use lbm::kernel::storage::Precision;
use serde::Serialize;

/// Options of `lbm-service bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Timed repetitions per case (the median is reported).
    #[arg(long, default_value_t = 7)]
    reps: usize,
    /// Steps per repetition.
    #[arg(long, default_value_t = 10)]
    steps: usize,
    /// Lattice nodes along x and y.
    #[arg(long, num_args = 2, default_values_t = [1385, 801])]
    size: Vec<usize>,
}

#[derive(Serialize)]
struct Case {
    collision: &'static str,
    boundaries: &'static str,
    precision: &'static str,
    pattern: &'static str,
    threads: usize,
    mlups: f64,
    bytes_per_node: f64,
    roofline_fraction: f64,
}

#[derive(Serialize)]
struct Report {
    bandwidth_gbs: f64,
    bandwidth_gbs_1_thread: f64,
    bandwidth_nt_gbs: f64,
    bandwidth_nt_gbs_1_thread: f64,
    /// Memory traffic limit of 2 threads (`bench::traffic_limit`), GB/s.
    traffic_limit_gbs: f64,
    lattice: [usize; 2],
    paper_mlups: f64,
    cases: Vec<Case>,
}

/// Ratio reference: the paper's code ran at about 1.7 MLUPS on one thread (Sec. III A).
const PAPER_MLUPS: f64 = 1.7;

pub fn bench(args: &BenchArgs) -> Result<(), String> {
    let (nx, ny) = (args.size[0], args.size[1]);
    if nx < 3 || ny < 3 || args.reps == 0 || args.steps == 0 {
        return Err("--size needs at least 3 × 3 nodes, --reps and --steps at least 1".into());
    }
    let pool = |t: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .map_err(|e| format!("cannot start {t} threads: {e}"))
    };
    let len = 1 << 25; // two arrays of 256 MiB, far beyond the caches
    let mut bw = [0.0; 2];
    let mut bw_nt = [0.0; 2];
    for t in [1, 2] {
        let p = pool(t)?;
        bw[t - 1] = p.install(|| bench::copy_bandwidth(len, args.reps, Stores::Ordinary));
        bw_nt[t - 1] = p.install(|| bench::copy_bandwidth(len, args.reps, Stores::NonTemporal));
    }
    let limit = bench::traffic_limit(bw[1], bw_nt[1]);
    let mut cases = Vec::new();
    for precision in [Precision::F64, Precision::F32] {
        for (collision, mrt) in [("bgk", false), ("mrt", true)] {
            for (boundaries, walls) in [("periodic", Walls::Periodic), ("walls", Walls::Cavity)] {
                for t in [1, 2] {
                    let mut fluid = bench::bench_fluid(nx, ny, mrt, walls, precision);
                    let mlups =
                        pool(t)?.install(|| bench::mlups(&mut fluid, args.steps, args.reps));
                    let bytes = bench::bytes_per_node(precision);
                    cases.push(Case {
                        collision,
                        boundaries,
                        precision: precision.name(),
                        pattern: PATTERN,
                        threads: t,
                        mlups,
                        bytes_per_node: bytes,
                        roofline_fraction: mlups * bytes / 1e3 / limit,
                    });
                }
            }
        }
    }
    let report = Report {
        bandwidth_gbs: bw[1],
        bandwidth_gbs_1_thread: bw[0],
        bandwidth_nt_gbs: bw_nt[1],
        bandwidth_nt_gbs_1_thread: bw_nt[0],
        traffic_limit_gbs: limit,
        lattice: [nx, ny],
        paper_mlups: PAPER_MLUPS,
        cases,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?
        );
        return Ok(());
    }
    println!(
        "copy bandwidth (read + write, 2 × 256 MiB arrays), median of {}:",
        args.reps
    );
    println!(
        "  ordinary stores: 1 thread {:.2} GB/s, 2 threads {:.2} GB/s",
        bw[0], bw[1]
    );
    println!(
        "  non-temporal:    1 thread {:.2} GB/s, 2 threads {:.2} GB/s",
        bw_nt[0], bw_nt[1]
    );
    println!(
        "  memory traffic limit (2 threads): {limit:.2} GB/s (the larger of 3/2 × ordinary and non-temporal)"
    );
    println!(
        "fluid kernel ({PATTERN}) on {nx} × {ny}, {} steps × {} reps, median; roofline = traffic limit / bytes per node:",
        args.steps, args.reps
    );
    println!(
        "| precision | collision | boundaries | threads | MLUPS | bytes/node | roofline fraction | × paper (1.7 MLUPS) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for c in &report.cases {
        println!(
            "| {} | {} | {} | {} | {:.1} | {:.0} | {:.3} | {:.0} |",
            c.precision,
            c.collision,
            c.boundaries,
            c.threads,
            c.mlups,
            c.bytes_per_node,
            c.roofline_fraction,
            c.mlups / PAPER_MLUPS
        );
    }
    Ok(())
}
