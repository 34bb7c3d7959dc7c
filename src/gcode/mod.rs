//! Marlin G-code: dialects, extrusion, writer, parser, verifier.
//!
//! # Writer
//! [`write_gcode`] turns planned layers ([`crate::toolpath::LayerPaths`], model coordinates) into
//! G-code for one of three [`Dialect`]s:
//! - `marlin`: lines -> `G1`, arcs -> `G2`/`G3` (I J form), cubics -> `G5 I J P Q X Y` (I,J =
//!   b1 - b0, P,Q = b2 - b3, Marlin's signs, all four always written). Every emitted cubic has a
//!   parameter speed |B'(t)| that varies by at most [`g5::SPEED_RATIO_TARGET`] (the cubic is split
//!   exactly otherwise, or refitted as tangent arcs where splitting cannot reach it), so the flow
//!   per mm, which Marlin interpolates linearly in t, stays within 5 %. With `g5_feed =
//!   compensate` the F of every G5 undoes Marlin 2.x's feed-rate defect (see [`g5`]).
//! - `arcs`: `G1` + `G2`/`G3` only; cubics become tangent arcs within the tolerance.
//! - `lines`: `G1` only; chords within the tolerance.
//!
//! Coordinates are rounded to a quantum of at most a tenth of the tolerance (4 decimals for the
//! default 1 um; see [`format`]), arc end points are computed from the centre and radius, and every
//! offset (I J, P Q) is taken from the *rounded* current position, so the path the firmware reads
//! is within a fraction of a micrometre of the exact one. E is computed from the exact length of
//! the path *as written* (after rounding), with the cross-section of [`flow`].
//!
//! # Reader
//! [`parse`] rebuilds the exact path (G0-G3, G5, G90/G91, M82/M83, G92, G20/G21, G28, comments,
//! line numbers and checksums) with Marlin's semantics; [`verify`] compares it with the exact
//! sections of the model, and [`marlin`] re-implements what Marlin 2.1 executes (arc
//! segmentation, G5 flattening) so that path can be checked and timed ([`planner`]).

pub mod cli;
pub mod dialect;
pub mod estimate;
pub mod fixtures;
pub mod flow;
pub mod format;
pub mod g5;
pub mod marlin;
mod parser;
pub mod planner;
mod program;
mod template;
mod verify;
mod writer;

pub use parser::{ParseError, parse, parse_bytes};
pub use program::{Counts, Feature, Layer, Move, MoveKind, Program};
pub use template::{TemplateError, expand_template};
pub use verify::{Firmware, LayerReport, VerifyOptions, VerifyReport, Violation, verify};
pub use writer::{write_gcode, write_gcode_traced};

use crate::config::Dialect;
use serde::Serialize;

/// What the writer needs besides the layers and the settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    /// Shown in the header (`;MODEL:`) and available to templates as `{model_name}`.
    pub model_name: String,
    /// Model -> machine translation (dx, dy, dz), mm. Written as `;PLACEMENT:X.. Y.. Z..`.
    pub placement: [f64; 3],
    /// Decimals for X Y I J P Q; None = from the tolerance (at least 4, quantum <= tol / 10).
    pub xy_decimals: Option<u32>,
    /// Append the full settings as comments at the end (default true).
    pub settings_dump: bool,
}

impl Job {
    pub fn new(model_name: impl Into<String>, placement: [f64; 3]) -> Job {
        Job {
            model_name: model_name.into(),
            placement,
            xy_decimals: None,
            settings_dump: true,
        }
    }
}

/// Summary of one written program.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct GcodeStats {
    pub layers: usize,
    /// Print time from the trapezoidal motion model ([`estimate`]), seconds (motion only).
    pub estimated_seconds: f64,
    /// Filament fed (retractions excluded), mm.
    pub filament_mm: f64,
    pub filament_grams: f64,
    /// Bytes written.
    pub bytes: usize,
    /// Lines written.
    pub lines: usize,
    pub counts: Counts,
    pub has_g5: bool,
    /// Cubics that could not be emitted as speed-uniform G5 and became tangent arcs instead.
    pub g5_refitted_as_arcs: usize,
    /// Cubics replaced by refitted speed-uniform G5 pieces (within the tolerance) because
    /// that took fewer pieces than splitting them exactly.
    pub g5_refitted: usize,
    /// Longest command, comments stripped, plus the 13 characters a host adds (`N<7 digits> `,
    /// `*<checksum>`); at most 95.
    pub max_sent_line: usize,
    /// One warning line for stderr (never stdout): set when the output holds G5.
    pub warning: Option<String>,
}

/// Why the writer gave up. Nothing has been written to `out` when this is returned.
#[derive(Debug, thiserror::Error)]
pub enum GcodeError {
    #[error("writing G-code: {0}")]
    Io(#[from] std::io::Error),
    #[error("{0}")]
    Template(#[from] TemplateError),
    #[error("{which} G-code template: {err}")]
    TemplateLine {
        which: &'static str,
        err: ParseError,
    },
    #[error("layer {layer}: {what} is not a finite number")]
    NonFinite { layer: usize, what: String },
    #[error("G-code line longer than {max} characters with a line number and checksum: `{line}`")]
    LineTooLong { line: String, max: usize },
    #[error("invalid setting {key}: {why}")]
    Setting { key: &'static str, why: String },
}

/// Which dialect a program was written for (re-exported for convenience).
pub type GcodeDialect = Dialect;

/// The warning printed (by the CLI, on stderr) when the output holds G5.
pub const G5_WARNING: &str = "warning: this G-code uses G5 (cubic Bezier) moves, which need Marlin built with \
BEZIER_CURVE_SUPPORT (off by default; stock firmware silently skips them): use `--set dialect=arcs` (or a profile with dialect = \"arcs\") for any other firmware";
