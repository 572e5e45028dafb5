//! Reading `tracks.csv` (written by a coupled run with `[output] track_particles`) and
//! extracting a settling particle's terminal velocity from it.
//!
//! Terminal-velocity criterion ([`terminal_velocity`]): of one particle's rows, keep those
//! whose gap to the floor, `y − R`, is at least `min_floor_gap_m` (near the floor the
//! wall slows the disk down). Over the last `window_s` of those rows, the terminal
//! velocity is the mean of `v_y`. The *drift* is the change of that mean from the window
//! before, `|mean_last − mean_prev| / |mean_last|`; the velocity is *converged* when the
//! drift is at most `tolerance` (e.g. 1e-3: the mean velocity changes by less than 0.1 %
//! from one window to the next). The *spread* `(max v_y − min v_y) / |mean v_y|` over the
//! last window is reported as well: it measures the fluctuation (a disk crossing lattice
//! cells wobbles by some 0.1–1 % at R/h = 5; a shedding wake oscillates), not the trend.
//! Each window must hold at least three rows, so the admissible track must cover two
//! windows (a run that stops while accelerating is then refused or not converged).

use std::path::Path;

/// One row of `tracks.csv` (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackRow {
    /// Coupling step.
    pub step: u64,
    /// Simulated time (s).
    pub time_s: f64,
    /// Particle id.
    pub id: usize,
    /// Centre (m).
    pub x: f64,
    /// Centre (m).
    pub y: f64,
    /// Velocity (m/s).
    pub vx: f64,
    /// Velocity (m/s).
    pub vy: f64,
    /// Angular velocity (rad/s).
    pub omega: f64,
    /// Hydrodynamic force per unit depth (N/m).
    pub fx: f64,
    /// Hydrodynamic force per unit depth (N/m).
    pub fy: f64,
    /// Hydrodynamic torque per unit depth (N).
    pub torque: f64,
}

/// The header `tracks.csv` starts with.
pub const HEADER: &str = "step,time_s,id,x,y,vx,vy,omega,fx,fy,torque";

/// Reads a `tracks.csv`.
pub fn read(path: &Path) -> Result<Vec<TrackRow>, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    parse(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Parses the text of a `tracks.csv`.
pub fn parse(text: &str) -> Result<Vec<TrackRow>, String> {
    let mut lines = text.lines();
    match lines.next() {
        Some(h) if h.trim() == HEADER => {}
        other => return Err(format!("expected header `{HEADER}`, found {other:?}")),
    }
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let c: Vec<&str> = line.split(',').collect();
        if c.len() != 11 {
            return Err(format!("line {}: {} cells, expected 11", k + 2, c.len()));
        }
        let f = |i: usize| -> Result<f64, String> {
            c[i].trim()
                .parse()
                .map_err(|e| format!("line {}: cell {}: {e}", k + 2, i + 1))
        };
        let u = |i: usize| -> Result<u64, String> {
            c[i].trim()
                .parse()
                .map_err(|e| format!("line {}: cell {}: {e}", k + 2, i + 1))
        };
        rows.push(TrackRow {
            step: u(0)?,
            time_s: f(1)?,
            id: u(2)? as usize,
            x: f(3)?,
            y: f(4)?,
            vx: f(5)?,
            vy: f(6)?,
            omega: f(7)?,
            fx: f(8)?,
            fy: f(9)?,
            torque: f(10)?,
        });
    }
    Ok(rows)
}

/// Parameters of the terminal-velocity criterion (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Criterion {
    /// Length of the averaging window (s).
    pub window_s: f64,
    /// Largest drift of the window mean from the window before for convergence.
    pub tolerance: f64,
    /// Rows with a floor gap `y − R` below this are ignored (m).
    pub min_floor_gap_m: f64,
    /// The particle radius `R` (m).
    pub radius_m: f64,
}

/// A terminal velocity extracted from a track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Terminal {
    /// Mean `v_y` over the window (m/s; negative when falling).
    pub vy: f64,
    /// Mean hydrodynamic `f_y` over the window (N/m).
    pub fy: f64,
    /// Mean `v_x` over the window (m/s), a measure of lateral drift.
    pub vx: f64,
    /// `(max v_y − min v_y)/|mean v_y|` over the window.
    pub spread: f64,
    /// `|mean v_y − mean v_y of the window before| / |mean v_y|`.
    pub drift: f64,
    /// `drift <= tolerance`.
    pub converged: bool,
    /// Start and end of the window (s).
    pub window: [f64; 2],
    /// Height of the centre at the end of the window (m).
    pub y_end_m: f64,
    /// Rows in the window.
    pub rows: usize,
}

/// The terminal velocity of particle `id` in `rows` under `c`; an error when there are
/// too few admissible rows (see the module documentation).
pub fn terminal_velocity(rows: &[TrackRow], id: usize, c: &Criterion) -> Result<Terminal, String> {
    let mine: Vec<&TrackRow> = rows.iter().filter(|r| r.id == id).collect();
    if mine.is_empty() {
        return Err(format!("no rows of particle {id}"));
    }
    // Admissible: from the start up to the first row closer to the floor than allowed.
    let end = mine
        .iter()
        .position(|r| r.y - c.radius_m < c.min_floor_gap_m)
        .unwrap_or(mine.len());
    let ok = &mine[..end];
    let Some(last) = ok.last() else {
        return Err(format!(
            "particle {id} starts closer than {} m to the floor",
            c.min_floor_gap_m
        ));
    };
    let t1 = last.time_s;
    let t0 = t1 - c.window_s;
    if ok[0].time_s > t0 - c.window_s {
        return Err(format!(
            "particle {id}: only {:.4} s of track above the floor gap, need two windows of {} s",
            t1 - ok[0].time_s,
            c.window_s
        ));
    }
    let w: Vec<&&TrackRow> = ok.iter().filter(|r| r.time_s >= t0).collect();
    let prev: Vec<&&TrackRow> = ok
        .iter()
        .filter(|r| r.time_s >= t0 - c.window_s && r.time_s < t0)
        .collect();
    if w.len() < 3 || prev.len() < 3 {
        return Err(format!(
            "particle {id}: {} and {} rows in the last two windows, need 3 (write tracks more often)",
            prev.len(),
            w.len()
        ));
    }
    let vy_prev = prev.iter().map(|r| r.vy).sum::<f64>() / prev.len() as f64;
    let n = w.len() as f64;
    let vy = w.iter().map(|r| r.vy).sum::<f64>() / n;
    let vx = w.iter().map(|r| r.vx).sum::<f64>() / n;
    let fy = w.iter().map(|r| r.fy).sum::<f64>() / n;
    let (lo, hi) = w
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
            (lo.min(r.vy), hi.max(r.vy))
        });
    let spread = (hi - lo) / vy.abs();
    let drift = (vy - vy_prev).abs() / vy.abs();
    Ok(Terminal {
        vy,
        fy,
        vx,
        spread,
        drift,
        converged: drift <= c.tolerance,
        window: [w[0].time_s, t1],
        y_end_m: last.y,
        rows: w.len(),
    })
}

/// Drag coefficient of a disk settling at speed `u` (paper Eq. 27):
/// `C_D = π (ρ_s − ρ_f) g d / (2 ρ_f U²)`.
pub fn drag_coefficient(rho_s: f64, rho_f: f64, g: f64, d: f64, u: f64) -> f64 {
    std::f64::consts::PI * (rho_s - rho_f) * g * d / (2.0 * rho_f * u * u)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(v: impl Fn(f64) -> f64, n: usize) -> String {
        let mut s = format!("{HEADER}\n");
        let mut y = 0.1;
        for k in 1..=n {
            let t = k as f64 * 0.01;
            y += v(t) * 0.01;
            s.push_str(&format!("{k},{t},0,0.004,{y},0,{},0,0,1e-3,0\n", v(t)));
        }
        s
    }

    fn crit() -> Criterion {
        Criterion {
            window_s: 0.1,
            tolerance: 1e-3,
            min_floor_gap_m: 0.02,
            radius_m: 5e-4,
        }
    }

    #[test]
    fn relaxing_velocity_converges_to_its_limit() {
        // v = −U (1 − e^{−t/τ}), τ = 0.05 s, 1 s of track: the window's spread is e^{−18}.
        let rows = parse(&track(|t| -0.01 * (1.0 - (-t / 0.05).exp()), 100)).unwrap();
        let t = terminal_velocity(&rows, 0, &crit()).unwrap();
        assert!(t.converged, "{t:?}");
        assert!((t.vy + 0.01).abs() < 1e-9, "{t:?}");
        assert_eq!(t.rows, 11);
    }

    #[test]
    fn a_wobble_around_a_steady_mean_converges() {
        // ±0.5 % at a period of 0.03 s (a disk crossing cells); windows of 0.3 s hold ten
        // periods, so the window means agree to round-off while the spread is 1 %.
        let c = Criterion {
            window_s: 0.3,
            ..crit()
        };
        let wobble = |t: f64| -0.01 * (1.0 + 0.005 * (2.0 * std::f64::consts::PI * t / 0.03).sin());
        let rows = parse(&track(wobble, 100)).unwrap();
        let t = terminal_velocity(&rows, 0, &c).unwrap();
        assert!(t.converged && t.drift < 1e-3 && t.spread > 5e-3, "{t:?}");
    }

    #[test]
    fn still_accelerating_is_not_converged() {
        let rows = parse(&track(|t| -0.01 * (1.0 - (-t / 0.5).exp()), 100)).unwrap();
        let t = terminal_velocity(&rows, 0, &crit()).unwrap();
        assert!(!t.converged, "{t:?}");
    }

    #[test]
    fn rows_near_the_floor_are_ignored() {
        // Falls from y = 0.1 at 0.1 m/s: reaches the gap 0.02 m at about t = 0.8 s; the
        // slowdown after that must not enter the window.
        let rows = parse(&track(|t| if t < 0.85 { -0.1 } else { -0.01 }, 100)).unwrap();
        let t = terminal_velocity(&rows, 0, &crit()).unwrap();
        assert!(t.converged && (t.vy + 0.1).abs() < 1e-12, "{t:?}");
        assert!(t.y_end_m - 5e-4 >= 0.02);
    }

    #[test]
    fn short_tracks_and_bad_files_are_refused() {
        let rows = parse(&track(|_| -0.01, 15)).unwrap();
        assert!(terminal_velocity(&rows, 0, &crit()).is_err());
        assert!(terminal_velocity(&rows, 1, &crit()).is_err());
        assert!(parse("a,b\n").is_err());
        assert!(parse(&format!("{HEADER}\n1,2,3\n")).is_err());
    }

    #[test]
    fn eq_27_balances_the_buoyant_weight() {
        // C_D ½ ρ_f U² d = (ρ_s − ρ_f) g π d²/4.
        let (rs, rf, g, d, u) = (1200.0, 1000.0, 9.81, 1e-3, 0.02);
        let cd = drag_coefficient(rs, rf, g, d, u);
        let lhs = cd * 0.5 * rf * u * u * d;
        let rhs = (rs - rf) * g * std::f64::consts::PI * d * d / 4.0;
        assert!((lhs / rhs - 1.0).abs() < 1e-14);
    }
}
