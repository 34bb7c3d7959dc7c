//! Toolpaths planned on the exact contours: walls, gap fill, infill, skins, ordering.

mod path;

pub use path::{LayerPaths, Path, Role};
