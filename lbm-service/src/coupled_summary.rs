//! What a coupled run reports: `summary.json` ([`CoupledSummary`]), where a coupling step
//! spends its time ([`StepBreakdown`]), and the per-step samples it is made from.

use serde::Serialize;

use crate::fluidization::control::FluidizationSummary;
use crate::output::atomic::WriteError;
use crate::run::{rewrite_summary, Failure, Status, Summary};

/// Median time per coupling step of each part, in seconds.
#[derive(Debug, Clone, Serialize)]
pub struct StepBreakdown {
    /// Fused stream–collide over the whole lattice, the partially saturated collision of
    /// the covered cells included.
    pub fluid_kernel_s: f64,
    /// Mapping the disks onto the lattice (solid fractions).
    pub particle_mapping_s: f64,
    /// Summing the per-cell forces into one force and torque per particle.
    pub force_summation_s: f64,
    /// Waiting for the DEM adapter: its sub-steps plus both message transfers.
    pub dem_and_exchange_s: f64,
    /// Whole coupling step.
    pub total_s: f64,
    /// Throughput of the fluid kernel without particles on the same lattice, measured in
    /// the same run (median of 20 steps on a copy of the final state).
    pub fluid_only_mlups: f64,
    /// Throughput of the whole coupled step, `nodes / total_s`.
    pub coupled_mlups: f64,
    /// `coupled_mlups / fluid_only_mlups`.
    pub coupled_fraction: f64,
    /// Share of the step spent waiting for the DEM and the exchange.
    pub dem_and_exchange_fraction: f64,
    /// Mean share of the particles whose footprint (solid fractions) was recomputed in a
    /// step; the others moved less than `coupling.remap_tolerance_cells`.
    pub footprints_recomputed: f64,
    /// Mean share of the lattice rows merged or listed again in a step (rows whose covered
    /// cells changed); the others were kept, or patched with recomputed fractions.
    pub rows_relisted: f64,
}

/// `summary.json` of a coupled run.
#[derive(Debug, Clone, Serialize)]
pub struct CoupledSummary {
    /// The fluid part.
    #[serde(flatten)]
    pub fluid: Summary,
    /// Particles in the run.
    pub particles: usize,
    /// The adapter's contact-detection backend.
    pub dem_backend: String,
    /// Where a coupling step spends its time.
    pub step_breakdown: StepBreakdown,
    /// Wall time of the fluidization analysis over the run (ROI profiles, detection,
    /// `space_time.csv`), s.
    pub analysis_wall_s: f64,
    /// Wall time of the frames and the animation, s.
    pub pictures_wall_s: f64,
    /// Wall time of writing the checkpoints' fluid half (populations, particle map, record;
    /// the adapter writes its half, the particle states, before it sends them), s.
    pub checkpoints_wall_s: f64,
    /// Scenes with `[fluidization]`: the regime, `H_0`, `t_0`, `V_0`, the final fluidized
    /// height and why the run stopped.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub fluidization: Option<FluidizationSummary>,
    /// The steps of the checkpoints this run was resumed from, oldest first (`mlups` and
    /// `step_breakdown` then describe the last part alone; `wall_time_s`,
    /// `analysis_wall_s` and `pictures_wall_s` add up the parts, each up to the checkpoint
    /// the next part resumed from).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub resumed_from_steps: Vec<u64>,
    /// The newest checkpoint written, relative to the run directory.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub last_checkpoint: Option<String>,
}

impl CoupledSummary {
    /// Records in `out/summary.json` a failure that came after the run had ended well (the
    /// DEM adapter exited with a failure status): the status becomes `failed`, with the
    /// failure's message, side and reason, so that the summary says what the exit code
    /// says.
    pub fn fail_after(
        &mut self,
        out: &std::path::Path,
        failure: &impl Failure,
    ) -> Result<(), WriteError> {
        self.fluid.status = Status::Failed;
        self.fluid = self.fluid.clone().failing(Some(failure));
        rewrite_summary(out, self)
    }
}

/// Per-step samples of the parts of a coupling step, seconds.
#[derive(Debug, Default)]
pub(crate) struct Samples {
    pub(crate) kernel: Vec<f64>,
    pub(crate) map: Vec<f64>,
    pub(crate) sum: Vec<f64>,
    pub(crate) wait: Vec<f64>,
    pub(crate) step: Vec<f64>,
    /// Footprints recomputed, per step.
    pub(crate) remapped: Vec<usize>,
    /// Rows merged or listed again, per step.
    pub(crate) relisted: Vec<usize>,
    /// Total time in the fluidization analysis (ROI profiles, detection, `space_time.csv`).
    pub(crate) analysis: f64,
    /// Total time drawing frames.
    pub(crate) pictures: f64,
    /// Total time writing the fluid half of the checkpoints.
    pub(crate) checkpoints: f64,
}

impl Samples {
    pub(crate) fn breakdown(
        self,
        rows: usize,
        nodes: usize,
        particles: usize,
        fluid_only: f64,
    ) -> StepBreakdown {
        use crate::bench::median;
        let steps = self.remapped.len().max(1);
        let per_step = |n: &[usize]| n.iter().sum::<usize>() as f64 / steps as f64;
        let (remapped, relisted) = (per_step(&self.remapped), per_step(&self.relisted));
        let (k, w, t) = (median(self.kernel), median(self.wait), median(self.step));
        let mlups = |s: f64| nodes as f64 / s / 1e6;
        StepBreakdown {
            fluid_kernel_s: k,
            particle_mapping_s: median(self.map),
            force_summation_s: median(self.sum),
            dem_and_exchange_s: w,
            total_s: t,
            fluid_only_mlups: mlups(fluid_only),
            coupled_mlups: mlups(t),
            coupled_fraction: fluid_only / t,
            dem_and_exchange_fraction: w / t,
            footprints_recomputed: remapped / particles.max(1) as f64,
            rows_relisted: relisted / rows.max(1) as f64,
        }
    }
}
