//! p3d

pub mod mapping;
