//! Localized fluidization runs (Ngoma et al. 2018, Sec. III–IV B): the course of a run
//! (settling, injection, stop) and the analysis of the fluidized zone above the aperture
//! from the void fraction of the region of interest (ROI).
//!
//! - [`roi`]: the ROI and its void-fraction profile from the coupling's solid fractions;
//! - [`detect`]: bed height, fluidized height `H_f(t)`, `t_0`, `V_0` and the regime;
//! - [`paper`]: the paper's scenes (samples S1–S10, parameter sets A–K);
//! - [`figure`]: the picture `space_time.png`;
//! - [`record`]: `space_time.csv` and `fluidized_height.csv`;
//! - [`control`]: the run's phases and stop, used by the coupled run loop.

pub mod control;
pub mod detect;
pub mod figure;
pub mod paper;
pub mod record;
pub mod roi;
