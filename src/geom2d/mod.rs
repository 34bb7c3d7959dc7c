//! Exact planar geometry: the project's lingua franca.
//!
//! Every stage after slicing speaks in [`Segment`]s: a [`Line`], a circular [`Arc`] or a cubic
//! Bezier [`Cubic`]. Lines and arcs are exact; a cubic is exact where it came from a polynomial
//! B-spline, and within the caller's tolerance where it was fitted to a free-form curve.
//!
//! A [`Contour`] is a closed chain of segments (end of one = start of the next, within
//! [`JOIN_EPS`]); a [`Region`] is an outer contour (counter-clockwise) with its holes (clockwise).
//!
//! Tolerance, everywhere in this crate, means the largest distance in mm between a curve we
//! emit and the exact curve it stands for (a two-sided Hausdorff bound).

mod arc;
mod biarc;
mod boolean;
mod cancel;
mod contour;
mod cubic;
mod intersect;
mod line;
mod merge;
mod pinch;
mod region;
mod segment;

pub use arc::Arc;
pub use biarc::{arc_from_tangent, biarc, cubic_to_arcs, to_arcs};
pub use boolean::{union_regions, union_regions_checked};
pub use cancel::cancel_reversed;
pub use contour::{Contour, winding_number};
pub use cubic::{Cubic, fit_handles};
pub use intersect::{LineHit, line_hits, segment_meets};
pub use kurbo::{Point, Vec2};
pub use line::Line;
pub use merge::{close_thin_holes, gap_fills};
pub use pinch::{
    cut_hairpins, cut_material_spikes, drop_retraced_lenses, drop_twisted_lobes,
    split_figure_eights,
};
pub use region::{Region, nest_contours};
pub use segment::Segment;

/// Two segment endpoints closer than this (mm) are the same point of a contour.
pub const JOIN_EPS: f64 = 1e-6;

/// Axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BBox {
    pub min: Point,
    pub max: Point,
}

impl BBox {
    pub const EMPTY: BBox = BBox {
        min: Point::new(f64::INFINITY, f64::INFINITY),
        max: Point::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
    };
    pub fn add(&mut self, p: Point) {
        self.min.x = self.min.x.min(p.x);
        self.min.y = self.min.y.min(p.y);
        self.max.x = self.max.x.max(p.x);
        self.max.y = self.max.y.max(p.y);
    }
    pub fn union(&self, o: &BBox) -> BBox {
        BBox {
            min: Point::new(self.min.x.min(o.min.x), self.min.y.min(o.min.y)),
            max: Point::new(self.max.x.max(o.max.x), self.max.y.max(o.max.y)),
        }
    }
    pub fn is_empty(&self) -> bool {
        !(self.min.x <= self.max.x && self.min.y <= self.max.y)
    }
    pub fn width(&self) -> f64 {
        self.max.x - self.min.x
    }
    pub fn height(&self) -> f64 {
        self.max.y - self.min.y
    }
    pub fn contains(&self, p: Point) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }
    pub fn inflate(&self, d: f64) -> BBox {
        BBox {
            min: Point::new(self.min.x - d, self.min.y - d),
            max: Point::new(self.max.x + d, self.max.y + d),
        }
    }
}

/// 2D cross product (z component of a x b).
#[inline]
pub fn cross(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

#[cfg(test)]
mod tests;
