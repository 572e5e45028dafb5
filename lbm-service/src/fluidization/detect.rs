//! The fluidized zone from the void-fraction profiles of the region of interest (ROI)
//! above the aperture (Ngoma et al. 2018, Sec. IV B and Fig. 13, where `H_f(t)` was read by
//! hand from the space–time diagram; here it is detected by the criteria below).
//!
//! Each profile holds the mean void fraction `ε(y)` of the ROI's lattice rows, from the
//! bottom up, one row per lattice spacing `h`. The criteria, in lengths of the mean grain
//! diameter `d` (so they do not depend on the resolution):
//!
//! - **Smoothing.** A profile is averaged over a centred window of `w = round(d/h)` rows
//!   (truncated at the ends): a row cut through grain centres and one between them differ
//!   by far more than any dilation, a layer of grains does not.
//! - **Bed height `H_0`** from the profile at `t = 0` (the switch-on of the injection):
//!   `ε_bulk` is the median of the raw void fraction of the rows below the highest row that
//!   holds any solid; `H_0` is the top edge of the highest row whose smoothed void fraction
//!   is at most `(ε_bulk + 1)/2`: the middle of the surface's transition from bed to fluid.
//! - **Fluidized row:** below `H_0`, a row whose smoothed void fraction exceeds its own at
//!   `t = 0` by at least `rise` (`fluidization.void_fraction_rise`, default 0.1). A static
//!   bed dilates by far less; grains lifted by the jet leave much more void behind.
//! - **Fluidized height `H_f(t)`:** the top edge of the fluidized zone connected to the
//!   aperture: going up from the bottom row, the last fluidized row before a gap of more
//!   than `w` unfluidized rows (the zone must start within `w` rows of the bottom).
//! - **`t_0`:** the first sample with `H_f ≥ H_0 − d/2`, i.e. the zone has reached the
//!   surface to within half a grain (paper: `H_f(t_0) = H_0`); `V_0 = H_0 / t_0` (Eq. 36).
//! - **Final fluidized height:** the median of `H_f` over the last `window` of samples,
//!   the window shortened to a tenth of the run when the run is shorter than ten windows
//!   (a run stopped at `t_0` then reports the height it reached, not its transient).
//! - **Regime:** *fluidized chimney* if `t_0` exists; else *fluidized cavity* if the final
//!   fluidized height is at least `2 d`; else *static*. As in the paper, a chimney that
//!   needs longer than the run to reach the surface is reported as a cavity.
//! - **Steady** (`until = "steady"`): over the last `window` (and at least `window` after
//!   `t = 0`), `max H_f − min H_f ≤ d`.

use serde::Serialize;

/// The final state of a fluidization run (paper Sec. IV A).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Regime {
    /// The bed did not fluidize (final fluidized height below two grain diameters).
    Static,
    /// A fluidized zone above the aperture that has not reached the surface.
    FluidizedCavity,
    /// The fluidized zone reached the bed's surface.
    FluidizedChimney,
}

impl Regime {
    /// The name written in summaries.
    pub fn name(self) -> &'static str {
        match self {
            Regime::Static => "static",
            Regime::FluidizedCavity => "fluidized_cavity",
            Regime::FluidizedChimney => "fluidized_chimney",
        }
    }
}

/// Moving average of `profile` over a centred window of `w` rows, truncated at the ends.
pub fn smooth(profile: &[f64], w: usize) -> Vec<f64> {
    let n = profile.len();
    let half_lo = w.saturating_sub(1) / 2;
    let half_hi = w / 2;
    let mut prefix = Vec::with_capacity(n + 1);
    prefix.push(0.0);
    for &v in profile {
        prefix.push(prefix.last().copied().unwrap_or(0.0) + v);
    }
    (0..n)
        .map(|r| {
            let lo = r.saturating_sub(half_lo);
            let hi = (r + half_hi + 1).min(n);
            (prefix[hi] - prefix[lo]) / (hi - lo) as f64
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// Detects the fluidized zone in profiles measured against the profile at `t = 0`.
#[derive(Debug, Clone)]
pub struct Detector {
    /// Row height (lattice spacing), m.
    pub row_m: f64,
    /// Mean grain diameter, m.
    pub d_m: f64,
    /// Smoothing window, rows.
    pub w: usize,
    /// Void-fraction rise that marks a fluidized row.
    pub rise: f64,
    /// Smoothed profile at `t = 0`.
    pub initial: Vec<f64>,
    /// Median void fraction of the bed at `t = 0`.
    pub bulk_void_fraction: f64,
    /// Bed height above the aperture, rows.
    pub h0_rows: usize,
}

impl Detector {
    /// The detector of the profile at `t = 0`. A profile without any solid has no bed
    /// (`H_0 = 0`): nothing in it can fluidize.
    pub fn new(initial: &[f64], row_m: f64, d_m: f64, rise: f64) -> Self {
        let w = ((d_m / row_m).round() as usize).max(1);
        let s0 = smooth(initial, w);
        let (bulk, h0_rows) = match initial.iter().rposition(|&v| v < 1.0 - 1e-9) {
            Some(top_solid) => {
                let bulk = median(initial[..=top_solid].to_vec());
                let mid = 0.5 * (bulk + 1.0);
                (
                    bulk,
                    s0.iter().rposition(|&v| v <= mid).map_or(0, |r| r + 1),
                )
            }
            None => (1.0, 0),
        };
        Detector {
            row_m,
            d_m,
            w,
            rise,
            initial: s0,
            bulk_void_fraction: bulk,
            h0_rows,
        }
    }

    /// Bed height `H_0`, m.
    pub fn h0_m(&self) -> f64 {
        self.h0_rows as f64 * self.row_m
    }

    /// Rows of an ROI `factor · H_0` tall.
    pub fn roi_rows(&self, factor: f64) -> usize {
        ((factor * self.h0_rows as f64).ceil() as usize).min(self.initial.len())
    }

    /// Fluidized height `H_f` (m) of one raw profile (at least `H_0` rows long).
    pub fn height(&self, profile: &[f64]) -> f64 {
        let n = self.h0_rows.min(profile.len());
        let s = smooth(&profile[..profile.len().min(self.initial.len())], self.w);
        let mut top = 0;
        let mut gap = 0;
        for (r, (v, v0)) in s.iter().zip(&self.initial).take(n).enumerate() {
            if v - v0 >= self.rise {
                top = r + 1;
                gap = 0;
            } else {
                gap += 1;
                if gap > self.w {
                    break;
                }
            }
        }
        top as f64 * self.row_m
    }

    /// Whether a fluidized height has reached the surface (`H_f ≥ H_0 − d/2`).
    pub fn reached_surface(&self, hf_m: f64) -> bool {
        self.h0_rows > 0 && hf_m >= self.h0_m() - 0.5 * self.d_m
    }
}

/// What the profiles of a run say.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Analysis {
    /// Bed height above the aperture at `t = 0`, m.
    pub h0_m: f64,
    /// Median void fraction of the bed at `t = 0`.
    pub bulk_void_fraction: f64,
    /// `H_f` of each profile, m.
    #[serde(skip)]
    pub fluidized_height_m: Vec<f64>,
    /// First time the zone reached the surface, s.
    pub t0_s: Option<f64>,
    /// Mean growth rate `H_0 / t_0`, m/s (paper Eq. 36).
    pub v0_m_s: Option<f64>,
    /// Median `H_f` over the final window, m.
    #[serde(rename = "fluidized_height_m")]
    pub final_fluidized_height_m: f64,
    /// The final state.
    pub regime: Regime,
}

/// Indices of the samples in the last `window` seconds.
fn final_window(times: &[f64], window: f64) -> std::ops::Range<usize> {
    let last = times.last().copied().unwrap_or(0.0);
    let start = times.partition_point(|&t| t < last - window - 1e-12);
    start..times.len()
}

/// Analyses profiles `profiles[k]` taken at `times[k]` (the first at `t = 0`).
pub fn analyze(detector: &Detector, times: &[f64], profiles: &[Vec<f64>], window: f64) -> Analysis {
    let hf: Vec<f64> = profiles.iter().map(|p| detector.height(p)).collect();
    let t0 = hf
        .iter()
        .zip(times)
        .find(|(&h, _)| detector.reached_surface(h))
        .map(|(_, &t)| t);
    let span = times.last().copied().unwrap_or(0.0);
    let range = final_window(times, window.min(0.1 * span));
    let final_hf = median(hf[range].to_vec());
    let final_hf = if final_hf.is_nan() { 0.0 } else { final_hf };
    let regime = if t0.is_some() {
        Regime::FluidizedChimney
    } else if final_hf >= 2.0 * detector.d_m {
        Regime::FluidizedCavity
    } else {
        Regime::Static
    };
    let h0 = detector.h0_m();
    Analysis {
        h0_m: h0,
        bulk_void_fraction: detector.bulk_void_fraction,
        fluidized_height_m: hf,
        t0_s: t0,
        v0_m_s: t0.filter(|&t| t > 0.0).map(|t| h0 / t),
        final_fluidized_height_m: final_hf,
        regime,
    }
}

/// Whether `H_f` has stayed within one grain diameter over the last `window` seconds.
pub fn is_steady(times: &[f64], hf: &[f64], window: f64, d: f64) -> bool {
    let Some(&last) = times.last() else {
        return false;
    };
    if last < window {
        return false;
    }
    let range = final_window(times, window);
    let (lo, hi) = hf[range]
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &h| (a.min(h), b.max(h)));
    hi - lo <= d
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f64 = 1.6e-4; // row height, m
    const D: f64 = 2e-3; // grain diameter, m (12.5 rows)
    const ROWS: usize = 600;
    const H0_ROWS: usize = 500; // bed surface at 80 mm

    /// A deterministic noise in [−a, a] per (row, sample), like the row-to-row scatter of
    /// a real bed's void fraction.
    fn noise(r: usize, k: usize, a: f64) -> f64 {
        let mut x = (r as u64 * 0x9E37_79B9_7F4A_7C15) ^ (k as u64 * 0xBF58_476D_1CE4_E5B9);
        x ^= x >> 31;
        x = x.wrapping_mul(0x94D0_49BB_1331_11EB);
        x ^= x >> 29;
        a * (2.0 * (x % 10_000) as f64 / 10_000.0 - 1.0)
    }

    /// A bed of void fraction 0.47 ± 0.15 below `H0_ROWS` (the scatter of the rows' cuts
    /// through the grains, fixed in time as the grains are, with a jitter of ± 0.03 from
    /// sample to sample), fluid above, and a fluidized zone of void fraction 0.8 ± 0.1
    /// (changing every sample) over the rows below `zone_rows` at sample `k`.
    fn profile(zone_rows: usize, k: usize) -> Vec<f64> {
        (0..ROWS)
            .map(|r| {
                if r >= H0_ROWS {
                    1.0
                } else if r < zone_rows {
                    0.8 + noise(r, k + 1, 0.1)
                } else {
                    0.47 + noise(r, 0, 0.15) + noise(r, k + 1, 0.03)
                }
            })
            .collect()
    }

    fn run(zone: impl Fn(f64) -> usize, samples: usize) -> (Detector, Vec<f64>, Vec<Vec<f64>>) {
        let times: Vec<f64> = (0..samples).map(|k| k as f64 * 0.01).collect();
        let profiles: Vec<Vec<f64>> = times
            .iter()
            .enumerate()
            .map(|(k, &t)| profile(zone(t), k))
            .collect();
        let det = Detector::new(&profiles[0], H, D, 0.1);
        (det, times, profiles)
    }

    #[test]
    fn bed_height_is_the_surface_of_a_noisy_bed() {
        let (det, _, _) = run(|_| 0, 1);
        assert!(
            (det.h0_m() - H0_ROWS as f64 * H).abs() <= 0.5 * D,
            "{}",
            det.h0_m()
        );
        assert!((det.bulk_void_fraction - 0.47).abs() < 0.03);
        assert_eq!(det.roi_rows(1.1), 550);
    }

    #[test]
    fn growing_zone_is_followed_and_t0_found() {
        // The zone grows at 0.1 m/s (625 rows/s) from t = 0.05 s: it reaches the surface
        // (500 rows) at t = 0.85 s.
        let zone = |t: f64| ((t - 0.05).max(0.0) * 0.1 / H) as usize;
        let (det, times, profiles) = run(zone, 120);
        let a = analyze(&det, &times, &profiles, 0.2);
        for (k, (&hf, &t)) in a.fluidized_height_m.iter().zip(&times).enumerate() {
            let truth = (zone(t).min(H0_ROWS)) as f64 * H;
            assert!((hf - truth).abs() <= D, "sample {k}: {hf} vs {truth}");
        }
        let t0 = a.t0_s.expect("t0");
        // The zone is within d/2 of the surface from t = 0.85 − 0.01 s on.
        assert!((t0 - 0.84).abs() <= 0.02, "t0 = {t0}");
        assert_eq!(a.regime, Regime::FluidizedChimney);
        let v0 = a.v0_m_s.expect("v0");
        assert!((v0 - a.h0_m / t0).abs() < 1e-12);
    }

    #[test]
    fn noisy_static_bed_is_static() {
        let (det, times, profiles) = run(|_| 0, 50);
        let a = analyze(&det, &times, &profiles, 0.2);
        assert!(
            a.fluidized_height_m.iter().all(|&h| h <= D),
            "{:?}",
            a.fluidized_height_m
        );
        assert_eq!(a.regime, Regime::Static);
        assert_eq!(a.t0_s, None);
    }

    #[test]
    fn saturated_zone_is_a_cavity_and_steady() {
        // Grows to 200 rows (32 mm, 0.4 H_0) within 0.3 s, then stays.
        let zone = |t: f64| ((t / 0.3).min(1.0) * 200.0) as usize;
        let (det, times, profiles) = run(zone, 150);
        let a = analyze(&det, &times, &profiles, 0.5);
        assert_eq!(a.regime, Regime::FluidizedCavity);
        assert!((a.final_fluidized_height_m - 200.0 * H).abs() <= D);
        assert!(is_steady(&times, &a.fluidized_height_m, 0.5, D));
        assert!(!is_steady(
            &times[..40],
            &a.fluidized_height_m[..40],
            0.3,
            D
        ));
    }

    #[test]
    fn a_dilated_layer_away_from_the_aperture_is_not_fluidized() {
        // A loosened band between 300 and 350 rows, not connected to the bottom.
        let (det, _, _) = run(|_| 0, 1);
        let mut p = profile(0, 3);
        for v in &mut p[300..350] {
            *v = 0.85;
        }
        assert_eq!(det.height(&p), 0.0);
    }

    #[test]
    fn smoothing_keeps_a_constant_and_averages_a_step() {
        assert_eq!(smooth(&[2.0; 7], 3), vec![2.0; 7]);
        let s = smooth(&[0.0, 0.0, 1.0, 1.0], 2);
        assert_eq!(s, vec![0.0, 0.5, 1.0, 1.0]);
    }

    #[test]
    fn profile_without_solid_has_no_bed_and_never_a_chimney() {
        let det = Detector::new(&[1.0; 40], H, D, 0.1);
        assert_eq!(det.h0_rows, 0);
        assert_eq!(det.height(&[1.0; 40]), 0.0);
        assert!(!det.reached_surface(0.0));
    }
}
