//! The toolpath model: what one layer prints, in order.

use crate::geom2d::{Point, Segment};

/// What a path is for. Decides speed, G-code `;TYPE:` comments and ordering.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Role {
    OuterWall,
    InnerWall,
    GapFill,
    SolidSkin,
    SparseInfill,
    Travel,
}

impl Role {
    pub fn name(&self) -> &'static str {
        match self {
            Role::OuterWall => "outer wall",
            Role::InnerWall => "inner wall",
            Role::GapFill => "gap fill",
            Role::SolidSkin => "solid skin",
            Role::SparseInfill => "sparse infill",
            Role::Travel => "travel",
        }
    }
    pub fn is_extrusion(&self) -> bool {
        *self != Role::Travel
    }
}

/// One continuous move of the nozzle: segments end to end.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    pub role: Role,
    /// Extrusion width, mm (0 for travel).
    pub width: f64,
    /// Feed speed, mm/s.
    pub speed: f64,
    pub segments: Vec<Segment>,
    /// The path ends where it starts (a wall loop).
    pub closed: bool,
    /// Travel only: retract before it and unretract after (it crosses a wall).
    pub retract: bool,
}

impl Path {
    pub fn start(&self) -> Option<Point> {
        self.segments.first().map(|s| s.start())
    }
    pub fn end(&self) -> Option<Point> {
        self.segments.last().map(|s| s.end())
    }
    pub fn length(&self) -> f64 {
        self.segments.iter().map(|s| s.length()).sum()
    }
}

/// Everything one layer prints, in print order.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerPaths {
    /// 0-based layer index.
    pub index: usize,
    /// Nozzle height for this layer (top of the layer), model coordinates, mm.
    pub z: f64,
    /// Layer thickness, mm.
    pub height: f64,
    pub paths: Vec<Path>,
}
