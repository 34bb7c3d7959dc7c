//! Extrusion: how much filament one millimetre of line needs.
//!
//! The extruded bead is modelled as PrusaSlicer does: a rectangle of width `w - h` and height `h`
//! closed by two half discs of diameter `h` (a stadium), area `(w - h) h + pi (h/2)^2`. For
//! `w < h` (not a sensible print) the bead is taken as an ellipse `pi w h / 4`, which meets the
//! stadium at `w = h`. The filament feed per mm of path is that area over the filament's
//! cross-section `pi d^2 / 4`.

use std::f64::consts::PI;

/// Bead cross-section, mm^2.
pub fn bead_area(width: f64, height: f64) -> f64 {
    if width >= height {
        (width - height) * height + PI * (height / 2.0).powi(2)
    } else {
        PI * width * height / 4.0
    }
}

/// Filament cross-section, mm^2.
pub fn filament_area(diameter: f64) -> f64 {
    PI * diameter * diameter / 4.0
}

/// Filament (mm) per mm of path.
pub fn e_per_mm(width: f64, height: f64, filament_diameter: f64) -> f64 {
    bead_area(width, height) / filament_area(filament_diameter)
}

/// Line width that the flow `e_per_mm` gives at `height` (inverse of [`e_per_mm`]).
pub fn width_for(e_per_mm: f64, height: f64, filament_diameter: f64) -> f64 {
    let a = e_per_mm * filament_area(filament_diameter);
    let at_h = PI * height * height / 4.0;
    if a >= at_h {
        (a - at_h) / height + height
    } else {
        4.0 * a / (PI * height)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stadium_area() {
        // 0.45 x 0.15: 0.3 * 0.15 + pi * 0.075^2.
        let a = bead_area(0.45, 0.15);
        assert!((a - (0.045 + PI * 0.005625)).abs() < 1e-15);
        // Continuous at w = h.
        assert!((bead_area(0.2, 0.2) - bead_area(0.2 - 1e-12, 0.2)).abs() < 1e-12);
        let e = e_per_mm(0.45, 0.15, 1.75);
        assert!((e - a / (PI * 1.75 * 1.75 / 4.0)).abs() < 1e-15);
        assert!((width_for(e, 0.15, 1.75) - 0.45).abs() < 1e-12);
        assert!((width_for(e_per_mm(0.1, 0.2, 1.75), 0.2, 1.75) - 0.1).abs() < 1e-12);
    }
}
