//! D2Q9 lattice Boltzmann fluid of the chimney co-simulation: the velocity set, collision
//! operators (BGK, MRT), boundary conditions, the fused stream–collide kernel, guards,
//! analysis and output writers. Kernels do no I/O; the `run` module wires a scene to them.

pub mod bench;
pub mod boundary;
pub mod checkpoint;
pub mod collision;
pub mod coupled;
pub mod coupled_error;
pub mod coupled_output;
pub mod coupled_summary;
pub mod coverage;
pub mod fluid;
pub mod fluidization;
pub mod geometry;
pub mod guard;
pub mod ibb;
pub mod initial_field;
pub mod interrupt;
pub mod lattice;
pub mod memory;
pub mod momentum_balance;
pub mod obstacle_loads;
pub mod output;
pub mod periodic_array;
pub mod populations;
pub mod probe;
pub mod psm;
pub mod run;
pub mod stability;
pub mod storage;
pub mod stream_collide;
pub mod track;
pub mod vortex;
