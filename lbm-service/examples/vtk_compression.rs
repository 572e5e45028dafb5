//! Size and write time of a `.vti` field at each zlib level, to choose
//! `output::zlib::LEVEL`: reads a field file (compressed or not), writes its arrays again
//! uncompressed (the layout written before compression: a UInt64 byte count, then the
//! bytes) and at levels 0–9, checks that each reads back bit for bit, and prints the size
//! per frame and the median write time over `RUNS` writes.
//!
//!   cargo run --release -p lbm-service --example vtk_compression -- DIR/fluid_final.vti [RUNS]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use lbm::output::vti::{self, Field};
use lbm::output::zlib::VtkFile;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let input = PathBuf::from(
        args.next()
            .ok_or("usage: vtk_compression FILE.vti [RUNS]")?,
    );
    let runs: usize = args.next().map(|r| r.parse()).transpose()?.unwrap_or(5);
    let file = VtkFile::read(&input)?;
    let extent: Vec<usize> = file
        .header
        .split("WholeExtent=\"")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .ok_or("no WholeExtent")?
        .split_whitespace()
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    let (nx, ny) = (extent[1] + 1, extent[3] + 1);
    let arrays = file.arrays();
    let data: Vec<Vec<f64>> = arrays
        .iter()
        .map(|(name, _, _)| file.f64s(name))
        .collect::<Result<_, _>>()?;
    let fields: Vec<Field> = arrays
        .iter()
        .zip(&data)
        .map(|((name, _, comps), d)| Field {
            name,
            components: *comps,
            data: d,
        })
        .collect();
    let raw: usize = data.iter().map(|d| 8 * d.len()).sum();
    println!(
        "# {}: {nx} x {ny}, arrays {}, {:.1} MB of f64; {} threads, median of {runs} writes",
        input.display(),
        arrays
            .iter()
            .map(|a| a.0.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        raw as f64 / 1e6,
        rayon::current_num_threads()
    );
    println!("level   size (MB)   of raw   write (ms)   per array (MB)");
    let out = std::env::temp_dir().join(format!("vtk-compression-{}.vti", std::process::id()));
    for level in std::iter::once(None).chain((0..=9).map(Some)) {
        let mut times = Vec::with_capacity(runs);
        for _ in 0..runs {
            let t = Instant::now();
            match level {
                None => write_raw(&out, &file.header, &fields)?,
                Some(l) => vti::write_at_level(&out, nx, ny, 1.6e-4, &fields, l)?,
            }
            times.push(t.elapsed().as_secs_f64());
        }
        times.sort_by(f64::total_cmp);
        let level = level.map_or("raw".into(), |l| l.to_string());
        let size = std::fs::metadata(&out)?.len() as f64;
        let back = VtkFile::read(&out)?;
        let mut per = Vec::new();
        for ((name, _, _), d) in arrays.iter().zip(&data) {
            let b = back.f64s(name)?;
            if b.len() != d.len() || b.iter().zip(d).any(|(x, y)| x.to_bits() != y.to_bits()) {
                return Err(format!("level {level}: {name} does not read back").into());
            }
            let compressed = back.appended_len(name)?;
            per.push(format!("{name} {:.2}", compressed as f64 / 1e6));
        }
        println!(
            "{level:>5}   {:>9.2}   {:>5.1} %   {:>10.1}   {}",
            size / 1e6,
            100.0 * size / raw as f64,
            1e3 * times[runs / 2],
            per.join(", ")
        );
    }
    let _ = std::fs::remove_file(&out);
    Ok(())
}

/// The uncompressed layout: the same XML without `compressor`, each array as its byte count
/// and its bytes.
fn write_raw(path: &Path, header: &str, fields: &[Field]) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut header = header.replace(r#" compressor="vtkZLibDataCompressor""#, "");
    let mut offset = 0;
    for f in fields {
        let tag = format!(
            r#"Name="{}" NumberOfComponents="{}" format="appended" offset=""#,
            f.name, f.components
        );
        let at = header
            .find(&tag)
            .map(|a| a + tag.len())
            .ok_or(std::io::ErrorKind::InvalidData)?;
        let end = at
            + header[at..]
                .find('"')
                .ok_or(std::io::ErrorKind::InvalidData)?;
        header.replace_range(at..end, &offset.to_string());
        offset += 8 + 8 * f.data.len();
    }
    w.write_all(header.as_bytes())?;
    write!(w, "<AppendedData encoding=\"raw\">\n_")?;
    for f in fields {
        w.write_all(&((8 * f.data.len()) as u64).to_le_bytes())?;
        for v in f.data {
            w.write_all(&v.to_le_bytes())?;
        }
    }
    writeln!(w, "\n</AppendedData>\n</VTKFile>")?;
    w.flush()
}
