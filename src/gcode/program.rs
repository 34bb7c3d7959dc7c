//! A G-code program as the reader rebuilds it: moves with their exact XY geometry.

use crate::geom2d::Segment;
use serde::Serialize;

/// What a move prints, from `;TYPE:` comments (Cura's and PrusaSlicer's names).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize)]
pub enum Feature {
    #[default]
    Unknown,
    WallOuter,
    WallInner,
    Skin,
    Fill,
    Support,
    Skirt,
    Other,
}

impl Feature {
    /// Parse the text after `;TYPE:`.
    pub fn from_comment(s: &str) -> Feature {
        match s.trim() {
            "WALL-OUTER" | "External perimeter" | "Outer wall" => Feature::WallOuter,
            "WALL-INNER" | "Perimeter" | "Inner wall" | "Overhang perimeter" => Feature::WallInner,
            "SKIN"
            | "Solid infill"
            | "Top solid infill"
            | "Bridge infill"
            | "Gap fill"
            | "Internal solid infill"
            | "Top surface"
            | "Bottom surface" => Feature::Skin,
            "FILL" | "Internal infill" | "Sparse infill" => Feature::Fill,
            "SUPPORT" | "SUPPORT-INTERFACE" | "Support material" | "Support material interface" => {
                Feature::Support
            }
            "SKIRT" | "Skirt" | "Skirt/Brim" | "Brim" => Feature::Skirt,
            _ => Feature::Other,
        }
    }
    /// Cura's name, as the writer puts it after `;TYPE:`.
    pub fn cura_name(&self) -> &'static str {
        match self {
            Feature::WallOuter => "WALL-OUTER",
            Feature::WallInner => "WALL-INNER",
            Feature::Skin => "SKIN",
            Feature::Fill => "FILL",
            Feature::Support => "SUPPORT",
            Feature::Skirt => "SKIRT",
            Feature::Unknown | Feature::Other => "CUSTOM",
        }
    }
}

/// The motion command.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum MoveKind {
    /// G0
    Rapid,
    /// G1
    Linear,
    /// G2
    ArcCw,
    /// G3
    ArcCcw,
    /// G5
    Bezier,
}

/// One motion command, in machine coordinates (mm).
#[derive(Clone, Debug, PartialEq)]
pub struct Move {
    /// 1-based line number in the file.
    pub line: usize,
    pub kind: MoveKind,
    /// Position before and after (x, y, z).
    pub from: [f64; 3],
    pub to: [f64; 3],
    /// The XY path; None when X and Y do not change (Z or E only).
    pub path: Option<Segment>,
    /// Filament fed, mm (negative: retraction).
    pub e: f64,
    /// Feed rate in effect, mm/min, as written. For a G5 with a compensated feed this is the
    /// rate in units of t that Marlin 2.x reads it as.
    pub feed: f64,
    pub feature: Feature,
    /// Line width from the latest `;WIDTH:` comment.
    pub width: Option<f64>,
    /// Index into [`Program::layers`].
    pub layer: Option<usize>,
    /// As written: I J for G2/G3, I J P Q for G5 (zero otherwise).
    pub offsets: [f64; 4],
}

impl Move {
    pub fn is_extrusion(&self) -> bool {
        self.e > 0.0 && self.path.is_some()
    }
    /// XY length of the rebuilt path.
    pub fn xy_length(&self) -> f64 {
        self.path.map_or(0.0, |p| p.length())
    }
}

/// A layer as the comments mark it (`;LAYER_CHANGE`, `;Z:`, `;HEIGHT:`, `;LAYER:n`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Layer {
    /// From `;LAYER:n`, else the count of layers before it.
    pub index: i64,
    /// Nozzle height from `;Z:` (machine coordinates), if given.
    pub z: Option<f64>,
    /// From `;HEIGHT:`, if given.
    pub height: Option<f64>,
    /// Line of the comment that opened it.
    pub line: usize,
    /// First move of the layer (index into [`Program::moves`]).
    pub first_move: usize,
}

/// Commands by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Counts {
    pub g0: usize,
    pub g1: usize,
    pub g2: usize,
    pub g3: usize,
    pub g5: usize,
    /// Every other command (M..., T..., G28, G90, G92, ...).
    pub other: usize,
}

impl Counts {
    pub fn motion(&self) -> usize {
        self.g0 + self.g1 + self.g2 + self.g3 + self.g5
    }
    pub fn total(&self) -> usize {
        self.motion() + self.other
    }
}

/// A parsed program.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Program {
    pub moves: Vec<Move>,
    pub layers: Vec<Layer>,
    /// From `;PLACEMENT:X Y Z` (model -> machine translation).
    pub placement: Option<[f64; 3]>,
    /// `;KEY:VALUE` comments (FLAVOR, TIME, DIALECT, TOLERANCE, REQUIRES, Layer height, ...).
    pub header: Vec<(String, String)>,
    /// `; key = value` comments (a settings dump).
    pub settings: Vec<(String, String)>,
    pub counts: Counts,
    /// Lines in the file.
    pub lines: usize,
    /// Position (x, y, z) after the last command (G28 homes to 0).
    pub end: [f64; 3],
    /// Longest command as a host sends it (`N<7 digits> `, command, `*<cs>`), and its line.
    pub max_sent_line: (usize, usize),
}

impl Program {
    /// First header value for `key` (`;KEY:value`).
    pub fn header_value(&self, key: &str) -> Option<&str> {
        self.header
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
    /// A value from the settings dump.
    pub fn setting(&self, key: &str) -> Option<&str> {
        self.settings
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
    /// Moves of layer `i`.
    pub fn layer_moves(&self, i: usize) -> &[Move] {
        let a = self.layers[i].first_move;
        let b = self
            .layers
            .get(i + 1)
            .map_or(self.moves.len(), |l| l.first_move);
        &self.moves[a..b]
    }
}
