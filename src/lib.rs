//! nurbslice: a slicer that never tessellates.
//!
//! Data flows one way: [`step`] (parse, units, assemblies, loader fixes) -> [`slice`] (plane x
//! face, trimming, stitching into oriented contours) -> [`geom2d`] (Line / Arc / Cubic segments,
//! contours, regions) -> [`toolpath`] (walls, infill, skins, ordering) -> [`gcode`] (dialects,
//! extrusion, writer, parser, verifier) -> [`serial`] (host protocol). [`cli`] sits on top;
//! [`config`] holds the settings every stage reads; [`preview`] draws layers as SVG.
//!
//! **Tolerance** has one meaning throughout: the largest distance, in mm, between a curve the
//! program emits and the exact curve it stands for, measured both ways (Hausdorff). The default
//! is [`DEFAULT_TOLERANCE`] = 0.001 mm. Lines and arcs are exact and do not use it.

pub mod brep;
pub mod cli;
pub mod config;
pub mod gcode;
pub mod geom2d;
pub mod preview;
pub mod serial;
pub mod slice;
pub mod step;
pub mod toolpath;

/// Default geometric tolerance, mm.
pub const DEFAULT_TOLERANCE: f64 = 0.001;
