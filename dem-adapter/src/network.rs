//! `dem-adapter network`: the normal contact-force network of a particle state (paper
//! Fig. 12): a segment between the centres of every two disks in contact, its width
//! proportional to the normal force, coloured by it. The contacts and their forces are the
//! DEM's own (the contact law of the scene, [`Dem::contacts`]) for the positions and
//! velocities of a `particles_final.csv` that a coupled run wrote
//! (`id,x_m,y_m,vx_m_s,vy_m_s,omega_rad_s,radius_m,…`).

use std::path::{Path, PathBuf};

use scene::Scene;

use dem::model::Disk;
use dem::setup;
use dem::Dem;

/// Arguments of `dem-adapter network`.
#[derive(clap::Args)]
pub struct NetworkArgs {
    /// The coupled scene the states belong to (for the contact law and the container).
    scene: PathBuf,
    /// Particle states: a run's `particles_final.csv`.
    #[arg(long)]
    states: PathBuf,
    /// The picture to write.
    #[arg(long)]
    out: PathBuf,
    /// Figure title [default: the scene's title].
    #[arg(long)]
    title: Option<String>,
}

/// Reads the disks of a `particles_final.csv`.
fn read_states(path: &Path) -> Result<Vec<Disk>, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header = lines.next().unwrap_or_default();
    if !header.starts_with("id,x_m,y_m,vx_m_s,vy_m_s,omega_rad_s,radius_m") {
        return Err(format!(
            "{}: not a particle-state file (expected the header of particles_final.csv, \
             `id,x_m,y_m,vx_m_s,vy_m_s,omega_rad_s,radius_m,…`)",
            path.display()
        ));
    }
    lines
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(k, l)| {
            let v: Result<Vec<f64>, _> = l.split(',').take(7).map(str::parse::<f64>).collect();
            match v {
                Ok(v) if v.len() == 7 => Ok(Disk {
                    position: [v[1], v[2]],
                    radius: v[6],
                    velocity: [v[3], v[4]],
                    omega: v[5],
                }),
                _ => Err(format!(
                    "{}, line {}: expected 7 numbers",
                    path.display(),
                    k + 2
                )),
            }
        })
        .collect()
}

/// `dem-adapter network`.
pub fn run(args: &NetworkArgs) -> Result<(), String> {
    let scene = Scene::load(&args.scene).map_err(|e| e.to_string())?;
    let base = args.scene.parent().unwrap_or(Path::new("."));
    let setup = setup::load(&scene, base, None).map_err(|e| e.to_string())?;
    let disks = read_states(&args.states)?;
    if disks.len() != setup.disks.len() {
        return Err(format!(
            "{} holds {} particles, the scene's packing {}: the states are of another run",
            args.states.display(),
            disks.len(),
            setup.disks.len()
        ));
    }
    let mut dem = Dem::new(&disks, setup.params).map_err(|e| e.to_string())?;
    dem.rebuild();
    let mm = |p: [f64; 2]| [p[0] * 1e3, p[1] * 1e3];
    let segments: Vec<([f64; 2], [f64; 2], f64)> = dem
        .contacts()
        .iter()
        .filter(|c| !c.wall && c.force.normal > 0.0)
        .map(|c| {
            let (a, b) = (disks[c.i].position, disks[c.j].position);
            (mm(a), mm(b), c.force.normal)
        })
        .collect();
    let max = segments.iter().map(|s| s.2).fold(0.0, f64::max);
    let outlines: Vec<figures::Disk> = disks
        .iter()
        .map(|d| figures::Disk {
            x_mm: d.position[0] * 1e3,
            y_mm: d.position[1] * 1e3,
            r_mm: d.radius * 1e3,
            value: None,
        })
        .collect();
    let dem_scene = scene.dem.as_ref().ok_or("the scene has no [dem] table")?;
    let top = disks
        .iter()
        .map(|d| d.position[1] + d.radius)
        .fold(0.0, f64::max);
    let height = dem_scene.container.height_m.min(1.1 * top);
    let title = args
        .title
        .clone()
        .unwrap_or_else(|| format!("{}: normal contact forces", scene.title));
    figures::force_network(
        &args.out,
        &figures::ForceNetwork {
            title: &title,
            time_s: None,
            width_mm: dem_scene.container.width_m * 1e3,
            height_mm: height * 1e3,
            segments: &segments,
            disks: &outlines,
            bar: figures::ColourBar {
                label: "normal contact force (N/m)",
                min: 0.0,
                max,
            },
            max_width_px: 6,
            width_px: 1600,
        },
    )
    .map_err(|e| dem::output::picture::failure(&e, "--out a path"))?;
    eprintln!(
        "{} contacts, largest normal force {max:.3e} N/m → {}",
        segments.len(),
        args.out.display()
    );
    Ok(())
}
