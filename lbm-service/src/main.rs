//! `lbm-service`: runs scenes.

fn main() {
    let pool = |t: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .unwrap()
    };
    for t in [1, 2] {
        let bw = pool(t)
            .install(|| lbm::bench::copy_bandwidth(1 << 25, 5, lbm::bench::Stores::Ordinary));
        let bwn = pool(t)
            .install(|| lbm::bench::copy_bandwidth(1 << 25, 5, lbm::bench::Stores::NonTemporal));
        println!("threads {t} bw {bw:.2} nt {bwn:.2}");
        for mrt in [false, true] {
            for w in [lbm::bench::Walls::Periodic, lbm::bench::Walls::Cavity] {
                let mut f = lbm::bench::bench_fluid(1385, 801, mrt, w);
                let m = pool(t).install(|| lbm::bench::mlups(&mut f, 10, 5));
                println!(
                    "  mrt {mrt} {w:?} {m:.1} MLUPS frac {:.3}",
                    m * 144.0 / 1e3 / bw
                );
            }
        }
    }
}
