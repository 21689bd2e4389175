//! p3d-sim
