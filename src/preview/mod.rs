//! SVG previews of layers: exact contours and toolpaths.
