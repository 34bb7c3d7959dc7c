//! Print order: nearest neighbour over islands and over paths within an island, travels
//! between extrusions, retraction where a travel crosses a contour.
//!
//! Within an island the walls print from the innermost loop outwards (as PrusaSlicer does:
//! the outer wall is laid against already printed walls, which keeps the visible surface
//! clean), then gap fill, then skins and infill. Open paths may be printed in either
//! direction; closed loops start at their seam ([`super::seam`]).

use super::grid::Grid;
use super::seam::{seam_point, seam_pos, start_at};
use super::{Path, Role};
use crate::config::{Seam, Settings};
use crate::geom2d::{BBox, Contour, Point, Segment, segment_meets};

/// One extrusion waiting to be ordered.
pub(crate) struct Item {
    pub role: Role,
    pub width: f64,
    pub segments: Vec<Segment>,
    pub closed: bool,
}

/// An island's extrusions in groups printed one after the other.
pub(crate) struct Island {
    pub groups: Vec<Vec<Item>>,
}

/// Speeds, seam and travel settings for one layer.
pub(crate) struct OrderCtx<'a> {
    pub settings: &'a Settings,
    pub first_layer: bool,
    /// All contours of the layer (for the crossing test).
    pub contours: &'a [Contour],
}

fn speed(role: Role, s: &Settings, first: bool) -> f64 {
    if first && role != Role::Travel {
        return s.first_layer_speed;
    }
    match role {
        Role::OuterWall => s.external_perimeter_speed,
        Role::InnerWall => s.perimeter_speed,
        Role::GapFill => s.gap_fill_speed,
        Role::SolidSkin => s.solid_infill_speed,
        Role::SparseInfill => s.infill_speed,
        Role::Travel => s.travel_speed,
    }
}

/// Where item `it` would start if printed next from `pos`: (start point, reversed, seam).
fn entry(it: &Item, pos: Point, seam: Seam) -> (Point, bool, (usize, f64)) {
    if it.closed {
        let at = seam_point(&it.segments, seam, pos);
        (seam_pos(&it.segments, at), false, at)
    } else {
        let a = it.segments[0].start();
        let b = it.segments[it.segments.len() - 1].end();
        if (b - pos).hypot() < (a - pos).hypot() {
            (b, true, (0, 0.0))
        } else {
            (a, false, (0, 0.0))
        }
    }
}

/// Order the islands' extrusions into one path list with travels.
pub(crate) fn order(mut islands: Vec<Island>, ctx: &OrderCtx) -> Vec<Path> {
    let s = ctx.settings;
    let boxes: Vec<BBox> = ctx
        .contours
        .iter()
        .flat_map(|c| c.segments.iter().map(|g| g.bbox()))
        .collect();
    let flat: Vec<&Segment> = ctx
        .contours
        .iter()
        .flat_map(|c| c.segments.iter())
        .collect();
    let grid = Grid::new(&boxes, 1e-6, 1.0);
    let mut out: Vec<Path> = Vec::new();
    let mut pos = Point::ORIGIN;
    let mut started = false;
    islands.retain(|i| i.groups.iter().any(|g| !g.is_empty()));
    let mut cand = Vec::new();
    while !islands.is_empty() {
        // Nearest island by the entry of its first non-empty group.
        let (bi, _) = islands
            .iter()
            .enumerate()
            .map(|(k, isl)| {
                let g = isl.groups.iter().find(|g| !g.is_empty()).unwrap();
                let d = g
                    .iter()
                    .map(|it| (entry(it, pos, s.seam).0 - pos).hypot())
                    .fold(f64::INFINITY, f64::min);
                (k, d)
            })
            .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        let isl = islands.swap_remove(bi);
        for mut group in isl.groups {
            while !group.is_empty() {
                let (k, _) = group
                    .iter()
                    .enumerate()
                    .map(|(k, it)| (k, (entry(it, pos, s.seam).0 - pos).hypot()))
                    .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
                let it = group.swap_remove(k);
                let (start, rev, at) = entry(&it, pos, s.seam);
                let segs = if it.closed {
                    start_at(&it.segments, at)
                } else if rev {
                    it.segments.iter().rev().map(|g| g.reversed()).collect()
                } else {
                    it.segments
                };
                if started && (start - pos).hypot() > 1e-9 {
                    let len = (start - pos).hypot();
                    let crosses = len > s.retract_before_travel && {
                        cand.clear();
                        let mut b = BBox::EMPTY;
                        b.add(pos);
                        b.add(start);
                        grid.query(&b, &mut cand);
                        cand.iter()
                            .any(|&i| segment_meets(pos, start, flat[i as usize]))
                    };
                    out.push(Path {
                        role: Role::Travel,
                        width: 0.0,
                        speed: speed(Role::Travel, s, ctx.first_layer),
                        segments: vec![Segment::line(pos, start)],
                        closed: false,
                        retract: crosses,
                    });
                }
                pos = segs.last().map(|g| g.end()).unwrap_or(start);
                started = true;
                out.push(Path {
                    role: it.role,
                    width: it.width,
                    speed: speed(it.role, s, ctx.first_layer),
                    segments: segs,
                    closed: it.closed,
                    retract: false,
                });
            }
        }
    }
    out
}
