//! SVG previews of layers: exact contours and toolpaths.

pub mod svg;

pub use svg::{layer_svg, path_data};
