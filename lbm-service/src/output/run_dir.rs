//! The output directory of a new run: an earlier run's results in it are removed first, so
//! that nothing stale (frames, fields, checkpoints of another scene) stays beside the new
//! ones; a directory holding files that this program does not write, or an unfinished run
//! that `lbm-service resume` could continue, is refused unless the user asks to overwrite.

use std::path::{Path, PathBuf};

/// Files a run writes, by exact name.
const NAMES: &[&str] = &[
    "summary.json",
    "series.csv",
    "scene.toml",
    "packing.txt",
    "velocity.png",
    "force_network.png",
    "space_time.csv",
    "space_time.png",
    "fluidized_height.csv",
    "animation.gif",
    "dem_adapter.log",
];
/// Directories a run writes.
const DIRS: &[&str] = &["frames", "probes", "checkpoints"];
/// Endings of the other files a run writes (fields, collections, files being written).
const ENDINGS: &[&str] = &[".vti", ".vtp", ".pvd", ".partial"];

/// Whether `name` is one of the files or directories a run writes.
fn is_ours(name: &str, is_dir: bool) -> bool {
    if is_dir {
        return DIRS.contains(&name);
    }
    NAMES.contains(&name)
        || ENDINGS.iter().any(|e| name.ends_with(e))
        || (name.starts_with("particles_") && name.ends_with(".csv"))
}

/// Whether the run in `dir` could still be resumed: it kept checkpoints and its summary is
/// missing or says it was stopped before its end.
fn unfinished(dir: &Path) -> bool {
    let has_checkpoints = std::fs::read_dir(dir.join("checkpoints"))
        .map(|mut d| d.next().is_some())
        .unwrap_or(false);
    if !has_checkpoints {
        return false;
    }
    match std::fs::read_to_string(dir.join("summary.json")) {
        Ok(text) => ["interrupted", "failed"]
            .iter()
            .any(|s| text.contains(&format!("\"status\": \"{s}\""))),
        Err(_) => true,
    }
}

/// Prepares `dir`, if it exists, for a new run: removes an earlier run's files
/// except the paths in `keep` (the scene being run and its packing, when they live there).
/// Refuses, unless `overwrite`, a directory with files this program does not write (they
/// are never removed) or an unfinished run with checkpoints.
pub fn prepare(dir: &Path, keep: &[PathBuf], overwrite: bool) -> Result<(), String> {
    if !dir.exists() {
        return Ok(());
    }
    let entries: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| format!("cannot read the output directory {}: {e}", dir.display()))?
        .filter_map(Result::ok)
        .collect();
    let keep: Vec<PathBuf> = keep.iter().filter_map(|p| p.canonicalize().ok()).collect();
    let mut ours = Vec::new();
    let mut foreign = Vec::new();
    for e in entries {
        let path = e.path();
        if path.canonicalize().is_ok_and(|c| keep.contains(&c)) {
            continue;
        }
        let name = e.file_name().to_string_lossy().into_owned();
        let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
        if is_ours(&name, is_dir) {
            ours.push(path);
        } else {
            foreign.push(name);
        }
    }
    if !overwrite {
        if let Some(first) = foreign.first() {
            return Err(format!(
                "the output directory {} holds files this program does not write ({first}{}): \
                 choose a new or empty --out, or pass --overwrite to replace the results of \
                 a run there and leave those files alone",
                dir.display(),
                if foreign.len() > 1 {
                    format!(" and {} more", foreign.len() - 1)
                } else {
                    String::new()
                }
            ));
        }
        if !ours.is_empty() && unfinished(dir) {
            return Err(format!(
                "the output directory {} holds an unfinished run with checkpoints: continue it \
                 with `lbm-service resume {}`, or pass --overwrite to replace it",
                dir.display(),
                dir.display()
            ));
        }
    }
    for path in ours {
        let removed = if path.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        removed.map_err(|e| format!("cannot remove the earlier run's {}: {e}", path.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("run-dir-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn touch(dir: &Path, name: &str) {
        let p = dir.join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, "x").unwrap();
    }

    #[test]
    fn an_earlier_runs_files_are_removed_and_the_input_scene_kept() {
        let d = scratch("earlier");
        for f in [
            "summary.json",
            "series.csv",
            "scene.toml",
            "fluid_000100.vti",
            "fluid.pvd",
            "particles_final.csv",
            "frames/frame_000001.png",
            "probes/a.csv",
        ] {
            touch(&d, f);
        }
        prepare(&d, &[d.join("scene.toml")], false).unwrap();
        let left: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(left, vec!["scene.toml".to_string()]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn foreign_files_are_refused_and_never_removed() {
        let d = scratch("foreign");
        touch(&d, "notes.txt");
        touch(&d, "series.csv");
        let e = prepare(&d, &[], false).unwrap_err();
        assert!(e.contains("notes.txt") && e.contains("--overwrite"), "{e}");
        assert!(
            d.join("series.csv").exists(),
            "nothing is removed on a refusal"
        );
        prepare(&d, &[], true).unwrap();
        assert!(d.join("notes.txt").exists() && !d.join("series.csv").exists());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn an_unfinished_run_is_refused_with_the_resume_command() {
        let d = scratch("unfinished");
        touch(&d, "checkpoints/step_100/manifest.json");
        std::fs::write(
            d.join("summary.json"),
            "{\n  \"status\": \"interrupted\"\n}",
        )
        .unwrap();
        let e = prepare(&d, &[], false).unwrap_err();
        assert!(e.contains("lbm-service resume"), "{e}");
        // A finished run with checkpoints is replaced.
        std::fs::write(d.join("summary.json"), "{\n  \"status\": \"completed\"\n}").unwrap();
        prepare(&d, &[], false).unwrap();
        assert!(!d.join("checkpoints").exists());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
