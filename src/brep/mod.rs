//! The exact boundary-representation model: what `step` builds and `slice` cuts.
//!
//! Geometry is kept in the form the file gave it (analytic surfaces and curves exactly, B-splines
//! as truck-geometry NURBS), in millimetres, already placed in model coordinates.

pub mod curve;
pub mod frame;
pub mod model;
pub mod nurbs;
pub mod surface;
pub mod topology;
