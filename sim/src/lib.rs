//! p3d-sim

pub mod world;
