//! Scenes mutated at random never make `check` panic, hang or abort (the reliability
//! issue's fuzz test). The project's scenes are the seeds: a fluid-only cavity, two coupled
//! scenes (the fluidization demo, a sedimentation disk) and a DEM-only deposition. Each
//! mutant is the seed with one to three mutations: a key line dropped or duplicated, a table
//! header dropped or duplicated, a value retyped (string, bool, date, array, table, an
//! array's length changed), a number made extreme (0, -0, negative, 1e-300, 1e300, 1e308,
//! inf, nan, 2^63, huge integers), two values swapped, or the file cut at a random byte.
//!
//! Both `lbm-service check` and `dem-adapter check` must end within a time limit with exit
//! code 0 or 1, print no panic, and on a refusal print an error line that says something.
//! A few accepted mutants of the cavity then run five steps, and a few of the deposition
//! (DEM-only, its duration cut short so that it ends quickly) run with `dem-adapter run`,
//! under the same rules.
//!
//! The generator is a fixed-seed SplitMix64, so a failure reproduces; the message gives the
//! seed, the mutant's number, its mutations and its text. `CHIMNEY_FUZZ_SEED` and
//! `CHIMNEY_FUZZ_MUTANTS` (mutants per seed scene) and `CHIMNEY_FUZZ_RUNS` explore further than the default run.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use chimney_tests::{binary, workspace, Scratch};

/// The default seed of the generator.
const SEED: u64 = 0x5CE4_E0F2_2024_0001;
/// Mutants per seed scene in the default run; each is checked by both binaries.
const MUTANTS_PER_SEED: usize = 150;
/// Accepted cavity mutants that are also run, and as many deposition mutants.
const RUNS: usize = 5;
/// Longest a `check` may take; far beyond the few milliseconds one needs.
const CHECK_LIMIT: Duration = Duration::from_secs(20);
/// Longest a five-step run of a (mutated) 129² cavity may take.
const RUN_LIMIT: Duration = Duration::from_secs(60);

/// SplitMix64 (Steele, Lea & Flood 2014): small, seedable, good enough to pick mutations.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n > 0`).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn pick<'a>(&mut self, items: &[&'a str]) -> &'a str {
        items[self.below(items.len())]
    }
}

/// Numbers at and beyond the edges of what a scene means, in place of a float.
const EXTREMES: &[&str] = &[
    "0.0", "-0.0", "-1.5e3", "1e-300", "5e-324", "1e300", "1e308", "-1e308", "inf", "-inf", "nan",
    "1e19", "1.8e19", "9.3e18", "4.3e9",
];

/// Integers at and beyond the edges, in place of an integer (in place of a float too, which
/// TOML's integers may stand for).
const INT_EXTREMES: &[&str] = &[
    "0",
    "-0",
    "-1",
    "1",
    "2",
    "65536",
    "4294967296",
    "123456789012",
    "9223372036854775807",
    "-9223372036854775808",
    "9223372036854775808",
    "18446744073709551616",
];

/// Values of other types than the one a key expects.
const RETYPED: &[&str] = &[
    "\"text\"",
    "\"\"",
    "true",
    "false",
    "1979-05-27T07:32:00Z",
    "[]",
    "[1.0]",
    "[1.0, 2.0, 3.0]",
    "[\"a\", \"b\"]",
    "[[1.0, 2.0]]",
    "{}",
    "{ kind = \"wall\" }",
    "1",
    "0.5",
];

/// The lines of `text` that set a key (`key = value`), as indices.
fn key_lines(lines: &[String]) -> Vec<usize> {
    lines
        .iter()
        .enumerate()
        .filter(|(_, l)| {
            let t = l.trim_start();
            !t.starts_with('#') && !t.starts_with('[') && t.contains('=')
        })
        .map(|(k, _)| k)
        .collect()
}

/// The lines of `text` that open a table (`[a]`, `[[a]]`), as indices.
fn header_lines(lines: &[String]) -> Vec<usize> {
    lines
        .iter()
        .enumerate()
        .filter(|(_, l)| l.trim_start().starts_with('['))
        .map(|(k, _)| k)
        .collect()
}

/// Splits a key line at its first `=` into the key part and the value (comment dropped).
fn split_value(line: &str) -> (String, String) {
    let (k, v) = line.split_once('=').unwrap_or((line, ""));
    let v = match v.find(" #") {
        Some(c) => &v[..c],
        None => v,
    };
    (k.to_string(), v.trim().to_string())
}

/// Byte ranges of the number literals in `value` outside strings.
fn numbers(value: &str) -> Vec<(usize, usize)> {
    let b = value.as_bytes();
    let mut out = Vec::new();
    let mut in_str = false;
    let mut k = 0;
    while k < b.len() {
        let c = b[k];
        if c == b'"' {
            in_str = !in_str;
            k += 1;
            continue;
        }
        let prev_ok = k == 0 || !(b[k - 1].is_ascii_alphanumeric() || b[k - 1] == b'_');
        let starts = c.is_ascii_digit()
            || ((c == b'-' || c == b'+') && b.get(k + 1).is_some_and(u8::is_ascii_digit));
        if !in_str && prev_ok && starts {
            let s = k;
            k += 1;
            while k < b.len()
                && (b[k].is_ascii_digit()
                    || matches!(b[k], b'.' | b'e' | b'E' | b'_' | b'-' | b'+'))
            {
                k += 1;
            }
            out.push((s, k));
        } else {
            k += 1;
        }
    }
    out
}

/// One mutation of `text`, described in the returned string; `None` where the chosen kind
/// finds nothing to change.
fn mutate(text: &str, rng: &mut Rng) -> Option<(String, String)> {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let keys = key_lines(&lines);
    let headers = header_lines(&lines);
    // Mostly numbers made extreme or scaled, which parse and reach the validation.
    let kind = rng.below(16);
    if (keys.is_empty() && kind != 2 && kind != 15) || (headers.is_empty() && kind == 2) {
        return None;
    }
    let what = match kind {
        0 | 14 => {
            let k = keys[rng.below(keys.len())];
            let l = lines.remove(k);
            format!("dropped line {}: {l}", k + 1)
        }
        1 => {
            let k = keys[rng.below(keys.len())];
            let l = lines[k].clone();
            // Either right after itself or elsewhere in the file (another table).
            let at = if rng.below(2) == 0 {
                k + 1
            } else {
                rng.below(lines.len() + 1)
            };
            lines.insert(at, l.clone());
            format!("duplicated line {} at {}: {l}", k + 1, at + 1)
        }
        2 => {
            let k = headers[rng.below(headers.len())];
            let l = if rng.below(2) == 0 {
                lines.remove(k)
            } else {
                let l = lines[k].clone();
                lines.insert(rng.below(lines.len() + 1), l.clone());
                l
            };
            format!("dropped or duplicated header {}: {l}", k + 1)
        }
        3 => {
            let k = keys[rng.below(keys.len())];
            let (key, _) = split_value(&lines[k]);
            let v = rng.pick(RETYPED);
            lines[k] = format!("{key}= {v}");
            format!("retyped line {}: {}", k + 1, lines[k])
        }
        4..=11 => {
            // An extreme or scaled number, in place of one number literal of a line (inside
            // arrays and inline tables too).
            let with_numbers: Vec<usize> = keys
                .iter()
                .copied()
                .filter(|&k| !numbers(&split_value(&lines[k]).1).is_empty())
                .collect();
            if with_numbers.is_empty() {
                return None;
            }
            let k = with_numbers[rng.below(with_numbers.len())];
            let (key, value) = split_value(&lines[k]);
            let nums = numbers(&value);
            let (s, e) = nums[rng.below(nums.len())];
            let literal = &value[s..e];
            let integer = !literal.contains(['.', 'e', 'E']);
            let x = match (kind, integer) {
                (4..=8, true) => rng.pick(INT_EXTREMES).to_string(),
                (4..=8, false) => {
                    let pool = if rng.below(4) == 0 {
                        INT_EXTREMES
                    } else {
                        EXTREMES
                    };
                    rng.pick(pool).to_string()
                }
                // Scaled by a power of ten (or negated): plausible values just off range.
                (_, true) => {
                    let n: i128 = literal.replace('_', "").parse().unwrap_or(1);
                    let f = [-1i128, 2, 10, 1000, 1_000_000][rng.below(5)];
                    (n * f).to_string()
                }
                (_, false) => {
                    let v: f64 = literal.replace('_', "").parse().unwrap_or(1.0);
                    let f = [-1.0, 0.5, 2.0, 10.0, 1e3, 1e-3, 1e6, 1e-6][rng.below(8)];
                    format!("{:e}", v * f)
                }
            };
            lines[k] = format!("{key}= {}{x}{}", &value[..s], &value[e..]);
            format!("number changed on line {}: {}", k + 1, lines[k])
        }
        12 => {
            // An array's length changed: an element dropped or one added.
            let arrays: Vec<usize> = keys
                .iter()
                .copied()
                .filter(|&k| split_value(&lines[k]).1.contains('['))
                .collect();
            if arrays.is_empty() {
                return None;
            }
            let k = arrays[rng.below(arrays.len())];
            let (key, value) = split_value(&lines[k]);
            let v = if rng.below(2) == 0 {
                match value.rfind(',') {
                    Some(c) => {
                        let close = value[c..].find(']').map_or(value.len(), |e| c + e);
                        format!("{}{}", &value[..c], &value[close..])
                    }
                    None => value.replacen(|c: char| c.is_ascii_digit(), "", 64),
                }
            } else {
                value.replacen(']', ", 0.5]", 1)
            };
            lines[k] = format!("{key}= {v}");
            format!("array length changed on line {}: {}", k + 1, lines[k])
        }
        13 => {
            let a = keys[rng.below(keys.len())];
            let b = keys[rng.below(keys.len())];
            let (ka, va) = split_value(&lines[a]);
            let (kb, vb) = split_value(&lines[b]);
            lines[a] = format!("{ka}= {vb}");
            lines[b] = format!("{kb}= {va}");
            format!("swapped the values of lines {} and {}", a + 1, b + 1)
        }
        _ => {
            let mut cut = rng.below(text.len() + 1);
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            return Some((text[..cut].to_string(), format!("truncated at byte {cut}")));
        }
    };
    Some((lines.join("\n") + "\n", what))
}

/// A mutant: the text and what was done to the seed.
struct Mutant {
    seed_name: &'static str,
    index: usize,
    text: String,
    log: Vec<String>,
}

fn make_mutant(seed_name: &'static str, seed: &str, index: usize, rng: &mut Rng) -> Mutant {
    let mut text = seed.to_string();
    let mut log = Vec::new();
    // One mutation in half the mutants, two or three in the rest.
    let count = [1, 1, 1, 2, 2, 3][rng.below(6)];
    while log.len() < count {
        if let Some((t, what)) = mutate(&text, rng) {
            text = t;
            log.push(what);
        }
    }
    Mutant {
        seed_name,
        index,
        text,
        log,
    }
}

/// How a process ended.
struct Ended {
    status: ExitStatus,
    output: String,
    took: Duration,
}

/// Runs `cmd` with its output in files in `dir` (no pipe to fill), killing it after
/// `limit`; `Err` with the time it ran if it had to be killed.
fn bounded(cmd: &mut Command, dir: &Path, limit: Duration) -> Result<Ended, Duration> {
    let out_path = dir.join("stdout.txt");
    let err_path = dir.join("stderr.txt");
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(File::create(&out_path).expect("stdout file"))
        .stderr(File::create(&err_path).expect("stderr file"))
        .spawn()
        .expect("start the binary");
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return Err(t.elapsed());
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let read =
        |p: &PathBuf| String::from_utf8_lossy(&std::fs::read(p).unwrap_or_default()).into_owned();
    Ok(Ended {
        status,
        output: read(&out_path) + &read(&err_path),
        took: t.elapsed(),
    })
}

/// What is wrong with how a process ended, if anything.
fn fault(ended: &Result<Ended, Duration>, limit: Duration) -> Option<String> {
    let e = match ended {
        Err(ran) => {
            return Some(format!(
                "still running after {ran:?} (limit {limit:?}): killed"
            ))
        }
        Ok(e) => e,
    };
    let code = match e.status.code() {
        Some(c) => c,
        None => {
            use std::os::unix::process::ExitStatusExt;
            return Some(format!(
                "killed by signal {:?}\n{}",
                e.status.signal(),
                e.output
            ));
        }
    };
    if e.output.contains("panicked") {
        return Some(format!("panicked (exit {code}):\n{}", e.output));
    }
    match code {
        0 => None,
        1 => {
            let says = e.output.lines().any(|l| {
                l.split_once("error:").is_some_and(|(_, m)| {
                    m.trim().chars().filter(|c| c.is_alphanumeric()).count() >= 3
                })
            });
            (!says).then(|| format!("refused without an error line:\n{}", e.output))
        }
        c => Some(format!("exit code {c} (0 or 1 expected):\n{}", e.output)),
    }
}

/// A seed scene's text with its relative `packing_file` made absolute (mutants are
/// written elsewhere).
fn seed(rel: &str, edit: impl Fn(String) -> String) -> String {
    let path = workspace().join("scenarios").join(rel);
    let dir = path
        .parent()
        .expect("scene dir")
        .canonicalize()
        .expect("scene dir");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let text = text
        .lines()
        .map(|l| match l.split_once("packing_file = \"") {
            Some((head, file)) => format!("{head}packing_file = \"{}/{file}", dir.display()),
            None => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    edit(text + "\n")
}

/// The number after `label` on a line of `check`'s output.
fn reported(output: &str, label: &str) -> Option<f64> {
    output
        .lines()
        .find_map(|l| l.trim_start().strip_prefix(label))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|n| n.parse().ok())
}

fn report(m: &Mutant, seed_value: u64, what: &str, fault: &str) -> String {
    format!(
        "seed {seed_value:#x}, scene {} mutant {}: {what}: {fault}\nmutations:\n  {}\nmutant text:\n{}\n",
        m.seed_name,
        m.index,
        m.log.join("\n  "),
        m.text
    )
}

#[test]
fn mutated_scenes_never_panic_hang_or_abort_in_check_and_short_runs() {
    let seed_value = std::env::var("CHIMNEY_FUZZ_SEED")
        .ok()
        .and_then(|s| u64::from_str_radix(s.trim_start_matches("0x"), 16).ok())
        .unwrap_or(SEED);
    let per_seed = std::env::var("CHIMNEY_FUZZ_MUTANTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(MUTANTS_PER_SEED);
    let max_runs = std::env::var("CHIMNEY_FUZZ_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(RUNS);
    let seeds: [(&'static str, String); 4] = [
        // Five steps, so that accepted mutants can be run; no steady-state check.
        (
            "cavity/re100.toml (5 steps)",
            seed("cavity/re100.toml", |t| {
                t.replace("steps = 200000", "steps = 5")
            }),
        ),
        (
            "fluidization/demo.toml",
            seed("fluidization/demo.toml", |t| t),
        ),
        (
            "sedimentation/quick_re0_5.toml",
            seed("sedimentation/quick_re0_5.toml", |t| t),
        ),
        (
            "packings/S1.toml (0.5 ms)",
            seed("packings/S1.toml", |t| {
                t.replace("duration_s = 1.5", "duration_s = 0.0005")
            }),
        ),
    ];
    let lbm = binary("lbm-service");
    let dem = binary("dem-adapter");
    let scratch = Scratch::new("scene-fuzz");
    let scene = scratch.join("scene.toml");
    let mut rng = Rng(seed_value);
    let mut faults = Vec::new();
    let (mut checks, mut accepted, mut runs, mut dem_runs) = (0, 0, 0, 0);
    let t0 = Instant::now();
    let mut slowest = Duration::ZERO;
    for (name, text) in &seeds {
        // Every seed is valid for lbm-service, or for dem-adapter where it has no fluid.
        for index in 0..per_seed {
            let m = make_mutant(name, text, index, &mut rng);
            std::fs::write(&scene, &m.text).expect("write the mutant");
            let mut lbm_ok = false;
            let mut lbm_out = String::new();
            let mut dem_out = None;
            for (bin, what) in [(&lbm, "lbm-service check"), (&dem, "dem-adapter check")] {
                let ended = bounded(
                    Command::new(bin).arg("check").arg(&scene),
                    &scratch.0,
                    CHECK_LIMIT,
                );
                checks += 1;
                if let Some(f) = fault(&ended, CHECK_LIMIT) {
                    faults.push(report(&m, seed_value, what, &f));
                } else if let Ok(e) = &ended {
                    slowest = slowest.max(e.took);
                    if e.status.success() {
                        accepted += 1;
                        if what.starts_with("lbm") {
                            lbm_ok = true;
                            lbm_out = e.output.clone();
                        } else {
                            dem_out = Some(e.output.clone());
                        }
                    }
                }
            }
            // A few accepted cavity mutants run, if small: at most 1000 steps of 1e6 nodes.
            let small = reported(&lbm_out, "steps").is_some_and(|s| s <= 1000.0)
                && lbm_out.contains("lattice ")
                && !lbm_out.contains("needs about");
            if lbm_ok && small && name.starts_with("cavity") && runs < max_runs {
                let nodes = lbm_out
                    .lines()
                    .find_map(|l| l.trim_start().strip_prefix("lattice"))
                    .map(|l| {
                        l.split_whitespace()
                            .filter_map(|w| w.parse::<f64>().ok())
                            .take(2)
                            .product::<f64>()
                    })
                    .unwrap_or(f64::INFINITY);
                if nodes <= 1e6 {
                    let out = scratch.join(&format!("run-{index}"));
                    let ended = bounded(
                        Command::new(&lbm)
                            .arg("run")
                            .arg(&scene)
                            .arg("--out")
                            .arg(&out)
                            .args(["--quiet", "--threads", "2"]),
                        &scratch.0,
                        RUN_LIMIT,
                    );
                    runs += 1;
                    if let Some(f) = fault(&ended, RUN_LIMIT) {
                        faults.push(report(&m, seed_value, "lbm-service run", &f));
                    }
                    let _ = std::fs::remove_dir_all(&out);
                }
            }
            // A few accepted deposition mutants run (regression, issue 11: a container of
            // 1e100 m passed `check`, then `dem-adapter run` panicked in the cell list), if
            // small: at most 1e5 DEM steps (the seed runs 80) of at most 10 000 disks.
            let small_dem = dem_out.as_deref().is_some_and(|o| {
                let steps = reported(o, "Δt_D").map(|dt| 0.0005 / dt);
                steps.is_some_and(|s| s <= 1e5)
                    && reported(o, "particles").is_some_and(|n| n <= 1e4)
            });
            if small_dem && name.starts_with("packings") && dem_runs < max_runs {
                let out = scratch.join(&format!("dem-run-{index}"));
                let ended = bounded(
                    Command::new(&dem)
                        .arg("run")
                        .arg(&scene)
                        .arg("--out")
                        .arg(&out),
                    &scratch.0,
                    RUN_LIMIT,
                );
                dem_runs += 1;
                if let Some(f) = fault(&ended, RUN_LIMIT) {
                    faults.push(report(&m, seed_value, "dem-adapter run", &f));
                }
                let _ = std::fs::remove_dir_all(&out);
            }
        }
    }
    eprintln!(
        "{} mutants, {checks} checks ({accepted} accepted), {runs} fluid runs, {dem_runs} DEM runs, {:.1} s, slowest check {slowest:?}",
        seeds.len() * per_seed,
        t0.elapsed().as_secs_f64()
    );
    let heads: Vec<&str> = faults.iter().filter_map(|f| f.lines().next()).collect();
    assert!(
        faults.is_empty(),
        "{} of {checks} checks and {} runs failed:\n{}\n\nthe first ones in full:\n{}",
        faults.len(),
        runs + dem_runs,
        heads.join("\n"),
        faults
            .iter()
            .take(3)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
    assert!(
        runs > 0,
        "no accepted cavity mutant was small enough to run"
    );
    assert!(
        dem_runs > 0,
        "no accepted deposition mutant was small enough to run"
    );
}
