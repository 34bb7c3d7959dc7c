//! Every setting the pipeline reads, with the built-in generic Marlin printer as default.
//!
//! Key names follow PrusaSlicer's where it has one; `dialect`, `tolerance`, `g5_feed`, `seam` and
//! a few others are ours. Lengths in mm, speeds in mm/s, temperatures in degrees C.

use serde::{Deserialize, Serialize};

/// G-code dialect: which motion commands the output may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dialect {
    /// G1 + G2/G3 + G5 (needs BEZIER_CURVE_SUPPORT).
    Marlin,
    /// G1 + G2/G3 only: cubics become tangent arcs within the tolerance.
    Arcs,
    /// G1 only: chords within the tolerance.
    Lines,
}

/// How F is written on G5 moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum G5Feed {
    /// Scale F per G5 to undo Marlin 2.x's feed-rate defect (speed about F x |B'(t)|).
    Compensate,
    /// Write the requested F unchanged (firmware without the defect).
    Plain,
}

/// Where wall loops start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Seam {
    /// The same point on every layer (nearest to the previous layer's seam).
    Aligned,
    /// Nearest to the current nozzle position.
    Nearest,
    /// The point with the largest y (back of the bed).
    Rear,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    // Layers
    pub layer_height: f64,
    pub first_layer_height: f64,
    // Walls
    pub perimeters: usize,
    /// Line width, mm (profile key extrusion_width).
    pub extrusion_width: f64,
    pub seam: Seam,
    /// Gap fill is printed where the leftover strip is at least this many line widths wide.
    pub gap_fill_min_width: f64,
    // Infill
    /// Sparse infill density, 0..1 (a profile may write "20%").
    pub fill_density: f64,
    /// Base infill angle, degrees; alternates +angle / -angle per layer.
    pub fill_angle: f64,
    /// Overlap of infill with the innermost wall, as a fraction of the line width.
    pub infill_overlap: f64,
    pub top_solid_layers: usize,
    pub bottom_solid_layers: usize,
    // Machine
    pub nozzle_diameter: f64,
    pub filament_diameter: f64,
    /// g/cm^3, for the filament weight in the summary.
    pub filament_density: f64,
    /// Bed outline "x0xy0,x1xy1,..." in PrusaSlicer's form.
    pub bed_shape: String,
    pub max_print_height: f64,
    pub gcode_flavor: String,
    // Temperatures
    pub temperature: f64,
    pub first_layer_temperature: f64,
    pub bed_temperature: f64,
    pub first_layer_bed_temperature: f64,
    /// Part cooling fan, 0..100 %, from the second layer on.
    pub fan_speed: f64,
    // Retraction and travel
    pub retract_length: f64,
    /// mm/s of filament.
    pub retract_speed: f64,
    /// Z hop on retracted travels, mm (0 = off).
    pub retract_lift: f64,
    /// Travels shorter than this do not retract, mm.
    pub retract_before_travel: f64,
    pub travel_speed: f64,
    // Speeds
    pub perimeter_speed: f64,
    pub external_perimeter_speed: f64,
    pub infill_speed: f64,
    pub solid_infill_speed: f64,
    pub gap_fill_speed: f64,
    pub first_layer_speed: f64,
    // Motion model for the time estimate
    /// mm/s^2.
    pub max_acceleration: f64,
    /// Marlin's junction deviation, mm.
    pub junction_deviation: f64,
    // G-code
    pub start_gcode: String,
    pub end_gcode: String,
    /// Relative E (M83) when true, absolute (M82) when false.
    pub use_relative_e_distances: bool,
    pub dialect: Dialect,
    /// Geometric tolerance, mm (see the crate docs for its one meaning).
    pub tolerance: f64,
    /// Merge gap, mm (0 = off): where two different solids' section boundaries face each other
    /// across empty space narrower than this, that space is printed as material, so parts that
    /// touch up to modelling slop print as one region with one set of walls
    /// ([`crate::slice::material`]). Like PrusaSlicer's `slice_closing_radius` (0.049), far below
    /// a line width and far above the tolerance, but only between parts and with the boundaries
    /// kept exact. `nurbslice verify` reads it from the settings dump.
    pub merge_gap: f64,
    pub g5_feed: G5Feed,
}

/// Default [`Settings::merge_gap`], mm.
pub const DEFAULT_MERGE_GAP: f64 = 0.049;

pub const DEFAULT_START_GCODE: &str = "M140 S{first_layer_bed_temperature} ; bed\n\
M104 S{first_layer_temperature} ; nozzle\n\
G28 ; home all axes\n\
M190 S{first_layer_bed_temperature}\n\
M109 S{first_layer_temperature}\n\
G92 E0\n\
G1 Z5 F3000\n";

pub const DEFAULT_END_GCODE: &str = "M104 S0 ; nozzle off\n\
M140 S0 ; bed off\n\
M107 ; fan off\n\
G91\n\
G1 Z10 F600 ; lift\n\
G90\n\
M84 ; motors off\n";

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            layer_height: 0.15,
            first_layer_height: 0.15,
            perimeters: 2,
            extrusion_width: 0.45,
            seam: Seam::Aligned,
            gap_fill_min_width: 0.6,
            fill_density: 0.20,
            fill_angle: 45.0,
            infill_overlap: 0.15,
            top_solid_layers: 4,
            bottom_solid_layers: 4,
            nozzle_diameter: 0.4,
            filament_diameter: 1.75,
            filament_density: 1.24,
            bed_shape: "0x0,200x0,200x200,0x200".into(),
            max_print_height: 200.0,
            gcode_flavor: "marlin2".into(),
            temperature: 210.0,
            first_layer_temperature: 210.0,
            bed_temperature: 60.0,
            first_layer_bed_temperature: 60.0,
            fan_speed: 100.0,
            retract_length: 0.8,
            retract_speed: 35.0,
            retract_lift: 0.0,
            retract_before_travel: 2.0,
            travel_speed: 150.0,
            perimeter_speed: 45.0,
            external_perimeter_speed: 30.0,
            infill_speed: 60.0,
            solid_infill_speed: 40.0,
            gap_fill_speed: 20.0,
            first_layer_speed: 20.0,
            max_acceleration: 1000.0,
            junction_deviation: 0.013,
            start_gcode: DEFAULT_START_GCODE.into(),
            end_gcode: DEFAULT_END_GCODE.into(),
            use_relative_e_distances: true,
            dialect: Dialect::Marlin,
            tolerance: crate::DEFAULT_TOLERANCE,
            merge_gap: DEFAULT_MERGE_GAP,
            g5_feed: G5Feed::Compensate,
        }
    }
}
