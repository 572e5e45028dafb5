//! D2Q9 lattice Boltzmann fluid: kernels, boundaries, output.
