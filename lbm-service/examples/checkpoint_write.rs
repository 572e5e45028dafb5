//! Size and write time of the fluid half of a checkpoint on the paper's 1385 × 801 lattice
//! (`fluid.bin`: the populations, 5000 footprint disks, the service record), written with
//! fsync as a run writes it, then read back and checked:
//!
//! ```sh
//! cargo run --release -p lbm-service --example checkpoint_write [DIR]
//! ```
//!
//! `DIR` (default: the system's temporary directory) should lie on the disk the runs write
//! to. The DEM half (`dem.bin`) of 5000 disks adds about 0.6 MB.

use std::time::Instant;

use lbm::checkpoint::{write_fluid, ServiceState};
use lbm::kernel::lattice::Q;
use lbm::kernel::psm::Disk;
use protocol::checkpoint::file::{self, Kind};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (nx, ny, particles) = (1385, 801, 5000);
    let dir = std::env::args()
        .nth(1)
        .map(std::path::PathBuf::from)
        .unwrap_or_else(std::env::temp_dir)
        .join(format!("chimney-checkpoint-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let populations: Vec<f64> = (0..nx * ny * Q)
        .map(|k| 1.0 / 9.0 + 1e-6 * (k % 97) as f64)
        .collect();
    let disks: Vec<Disk> = (0..particles)
        .map(|k| Disk {
            x: 10.0 + (k % 100) as f64 * 13.5,
            y: 10.0 + (k / 100) as f64 * 13.5,
            radius: 5.0,
            ..Disk::default()
        })
        .collect();
    let state = ServiceState {
        version: lbm::checkpoint::RECORD_VERSION,
        step: 625_000,
        nodes: [nx, ny],
        particles,
        injection: None,
        outputs: vec![("series.csv".into(), 1 << 20)],
        resumed_from: Vec::new(),
        finished: false,
        wall: lbm::checkpoint::WallTimes::default(),
    };
    let path = dir.join("fluid.bin");
    let mut writes = Vec::new();
    let mut info = None;
    for _ in 0..3 {
        let t = Instant::now();
        info = Some(write_fluid(&path, &state, &populations, &disks)?);
        writes.push(t.elapsed().as_secs_f64());
    }
    let t = Instant::now();
    let (_, arrays, _): (ServiceState, _, _) = file::read(&path, Kind::Fluid)?;
    let read = t.elapsed().as_secs_f64();
    assert!(arrays[0] == populations, "read back differs");
    let size = info.map_or(0, |i| i.size);
    writes.sort_by(f64::total_cmp);
    println!(
        "fluid.bin {nx}x{ny}, {particles} footprints: {size} bytes ({:.1} MB); write + fsync {:.3} s (median of 3), read + check {read:.3} s",
        size as f64 / 1e6,
        writes[1]
    );
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
