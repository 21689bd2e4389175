//! p3d-protocol
