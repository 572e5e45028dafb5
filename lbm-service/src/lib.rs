//! D2Q9 lattice Boltzmann fluid of the chimney co-simulation, in two layers:
//!
//! - [`kernel`]: the numerics (velocity set, populations, collision, boundaries, the
//!   stream–collide step, the partially saturated cells and the interpolated bounce-back of
//!   moving disks), with no I/O and no scene type;
//! - the application, the other modules: a scene mapped into kernel parameters
//!   ([`fluid_setup`]), fluid-only and coupled runs, guards, probes, the fluidization
//!   analysis, checkpoints, output writers and benchmarks.
//!
//! The `lbm-service` binary's command line sits on top of both.

pub mod bench;
pub mod checkpoint;
pub mod coupled;
pub mod coupled_error;
pub mod coupled_output;
pub mod coupled_summary;
pub mod fluid_setup;
pub mod fluidization;
pub mod guard;
pub mod initial_field;
pub mod interrupt;
pub mod kernel;
pub mod memory;
pub mod obstacle_loads;
pub mod output;
pub mod periodic_array;
pub mod probe;
pub mod run;
pub mod stability;
pub mod track;
pub mod vortex;
