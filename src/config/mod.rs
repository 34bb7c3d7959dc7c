//! Settings and printer profiles.

mod profile;
mod settings;

pub use profile::{
    Profile, ProfileError, SettingSource, bed_polygon, load_profile, nearest_key, parse_set,
    setting_keys, show,
};
pub use settings::{
    DEFAULT_END_GCODE, DEFAULT_MERGE_GAP, DEFAULT_START_GCODE, Dialect, G5Feed, Seam, Settings,
};
