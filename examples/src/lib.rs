//! Support code for the example binaries in `src/bin/`: plots and pictures.

pub mod plot;
