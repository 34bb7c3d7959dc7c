//! Settings and printer profiles.

mod settings;

pub use settings::{DEFAULT_END_GCODE, DEFAULT_START_GCODE, Dialect, G5Feed, Seam, Settings};
