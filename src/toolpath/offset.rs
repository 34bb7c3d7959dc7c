//! Exact inward offsets of regions, on cavalier_contours' line+arc polylines.
//!
//! A region is turned into closed bulge polylines: lines stay lines, arcs become bulge arcs
//! (bulge = tan(sweep / 4), split to at most a quarter turn each), cubics become tangent
//! biarcs within `tol / 8` ([`BIARC_FRACTION`]). cavalier_contours offsets the loops together
//! (self-intersections trimmed, collapsed loops dropped, round joins at convex corners).
//!
//! Every output segment is then traced back to the input piece it is an offset of: a line to
//! the parallel line at distance d, an arc to the concentric arc with radius r -+ d, a join to
//! the input vertex it is centred on. Arcs are then rebuilt from the exact input centre and
//! radius (so a circle's wall is a concentric circle to the last bit), split pieces of one
//! input arc or line are merged again, and runs of arcs that came from input cubics (one, or
//! several joined tangent-continuously) are fitted back to cubics within `0.3 tol`
//! ([`refit_run`]): walls along free-form curves are cubics, lines and arcs stay exact.

use super::grid::Grid;
use super::refit::refit_run;
use crate::geom2d::{
    Arc, BBox, Contour, Point, Region, Segment, cross, cubic_to_arcs, cut_material_spikes,
    winding_number,
};
use cavalier_contours::polyline::{PlineCreation, PlineSource, PlineSourceMut, Polyline};
use cavalier_contours::shape_algorithms::{Shape, ShapeOffsetOptions};
use std::f64::consts::{FRAC_PI_2, TAU};

/// Cubics become biarcs within this fraction of the tolerance before offsetting.
pub const BIARC_FRACTION: f64 = 0.125;
/// Offset arc runs from cubics are fitted back to cubics within this fraction of the tolerance.
/// With the biarcs' tol / 8, a wall along a free-form curve is within 0.425 tol of the exact
/// offset; the G-code writer's fitting (0.575 tol less 2.2 quanta) and its rounding (at most
/// 2.2 quanta) bring the sum to at most tol (see `gcode::dialect`).
pub const REFIT_FRACTION: f64 = 0.3;
/// Input pieces shorter than this (mm) are dropped before offsetting.
const MIN_PIECE: f64 = 1e-7;
/// How far (mm) an output segment may be from its input piece's exact offset to be traced.
const TRACE_EPS: f64 = 2e-5;
/// An offset with an untraced segment longer than this (mm, or ten tolerances) is unsound.
const UNTRACED_MAX: f64 = 1e-2;
/// How far (mm) an unsound offset is moved to cut it again ([`Source::offset`]): well under the
/// trace slack, so the result still traces to the input pieces.
const DEGENERATE_NUDGE: f64 = 1e-5;
/// How much a lost input loop's length (mm) counts in an offset's unsoundness, against the
/// length of its untraced segments ([`lost_length`]).
const LOST_WEIGHT: f64 = 1e-3;
/// Position comparison (mm) for cutting an unsound offset again ([`Source::offset`]).
const FINE_POS_EPS: f64 = 1e-8;
/// An offset that stays unsound is cut again with the corners of short line pieces that lie
/// within this many tolerances of the line past them dropped ([`merge_short_lines`]).
const MERGE_DEV: f64 = 0.25;
/// Where an offset stays unsound with that, corners within this many tolerances are dropped.
const MERGE_DEV_COARSE: f64 = 4.0;
/// Line pieces shorter than this many tolerances may lose a corner ([`merge_short_lines`]).
const MERGE_SHORT_TOLS: f64 = 20.0;
/// The biarcs of cubics are fitted within BIARC_FRACTION less this fraction of the tolerance.
const STRAIGHT_SAGITTA: f64 = 1e-3;
/// Where an offset is unsound or empty, the input is cut again with arcs whose sagitta is under
/// this fraction of the tolerance as lines ([`flat`]), and the biarcs of cubics fitted within
/// BIARC_FRACTION less this, so the pieces stay within BIARC_FRACTION of the cubic.
const FALLBACK_SAGITTA: f64 = 1.0 / 16.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Origin {
    /// Piece of input segment `seg` of contour `contour` (a line or an arc).
    Exact { contour: usize, seg: usize },
    /// Biarc piece of input cubic `seg` of contour `contour`.
    Cubic { contour: usize, seg: usize },
}

struct Piece {
    seg: Segment,
    origin: Origin,
}

/// A region prepared for repeated offsetting: its bulge polylines and the pieces they are
/// made of (for tracing results back).
pub(crate) struct Source {
    contours: Vec<Contour>,
    pieces: Vec<Piece>,
    plines: Vec<Polyline<f64>>,
    /// The polylines as one cavalier shape (built once, offset many times).
    shape: Option<Shape<f64>>,
    /// Piece index of vertex 0 of each polyline.
    first_piece: Vec<usize>,
    tol: f64,
    /// Some pieces are nearly straight arcs ([`flat`]) kept as arcs.
    has_flat: bool,
    /// The region's net area (mm2) and the length of its boundary (mm), for judging results.
    area: f64,
    length: f64,
}

/// What went wrong offsetting a region.
#[derive(Debug)]
pub(crate) struct OffsetFailure {
    /// Contour of the region (0 = outer) that makes the offset fail, when one alone does.
    pub contour: Option<usize>,
    pub message: String,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum OutOrigin {
    Exact {
        contour: usize,
        seg: usize,
    },
    Cubic {
        contour: usize,
        seg: usize,
    },
    /// Round join around an input vertex.
    Join,
    Unknown,
}

impl Source {
    /// Prepare `region` (orientation is normalised: outer counter-clockwise, holes clockwise).
    /// `tol` is the geometric tolerance (mm).
    pub fn new(region: &Region, tol: f64) -> Source {
        Source::build(region, tol, 0.0, false)
    }

    /// [`Source::new`], with corners of line pieces that lie within `merge_dev` (mm) of the line
    /// past them dropped where a piece at them is shorter than [`MERGE_SHORT_TOLS`] tolerances
    /// (0: none dropped), and with `straighten`, nearly straight arcs as lines ([`flat`]).
    fn build(region: &Region, tol: f64, merge_dev: f64, straighten: bool) -> Source {
        let mut contours: Vec<Contour> = region.contours().cloned().collect();
        for (i, c) in contours.iter_mut().enumerate() {
            let want_ccw = i == 0;
            if c.is_ccw() != want_ccw {
                c.reverse();
            }
        }
        let mut pieces = Vec::new();
        let mut plines = Vec::new();
        let mut first_piece = Vec::new();
        let mut tmp = Vec::new();
        let mut has_flat = false;
        let sagitta = FALLBACK_SAGITTA * tol;
        let reserve = if straighten {
            FALLBACK_SAGITTA
        } else {
            STRAIGHT_SAGITTA
        };
        let biarc_tol = tol * (BIARC_FRACTION - reserve);
        let mut piece = |g: Segment| match flat(&g, sagitta) {
            Some(l) => {
                has_flat = true;
                if straighten { l } else { g }
            }
            None => g,
        };
        for (ci, c) in contours.iter().enumerate() {
            let p0 = pieces.len();
            for (si, s) in c.segments.iter().enumerate() {
                match s {
                    Segment::Line(l) => {
                        if l.length() > MIN_PIECE {
                            pieces.push(Piece {
                                seg: *s,
                                origin: Origin::Exact {
                                    contour: ci,
                                    seg: si,
                                },
                            });
                        }
                    }
                    Segment::Arc(a) => {
                        if a.length() <= MIN_PIECE {
                            continue;
                        }
                        let n = (a.sweep.abs() / (FRAC_PI_2 + 1e-9)).ceil().max(1.0) as usize;
                        for k in 0..n {
                            let sub = a.subsegment(k as f64 / n as f64, (k + 1) as f64 / n as f64);
                            pieces.push(Piece {
                                seg: piece(Segment::Arc(sub)),
                                origin: Origin::Exact {
                                    contour: ci,
                                    seg: si,
                                },
                            });
                        }
                    }
                    Segment::Cubic(q) => {
                        tmp.clear();
                        cubic_to_arcs(q, biarc_tol, &mut tmp);
                        for g in tmp.drain(..) {
                            if g.length() > MIN_PIECE {
                                pieces.push(Piece {
                                    seg: piece(g),
                                    origin: Origin::Cubic {
                                        contour: ci,
                                        seg: si,
                                    },
                                });
                            }
                        }
                    }
                }
            }
            if pieces.len() - p0 < 1 {
                pieces.truncate(p0);
                continue;
            }
            if merge_dev > 0.0 {
                let merged =
                    merge_short_lines(pieces.split_off(p0), MERGE_SHORT_TOLS * tol, merge_dev);
                pieces.extend(merged);
            }
            let mut pl = Polyline::with_capacity(pieces.len() - p0, true);
            for pc in &pieces[p0..] {
                let p = pc.seg.start();
                let bulge = match pc.seg {
                    Segment::Arc(a) => (a.sweep / 4.0).tan(),
                    _ => 0.0,
                };
                pl.add(p.x, p.y, bulge);
            }
            if pl.vertex_count() < 2 && !matches!(pieces[p0].seg, Segment::Arc(_)) {
                pieces.truncate(p0);
                continue;
            }
            plines.push(pl);
            first_piece.push(p0);
        }
        let shape = if plines.is_empty() {
            None
        } else {
            let pl = plines.clone();
            std::panic::catch_unwind(move || Shape::from_plines(pl)).ok()
        };
        let area = contours.iter().map(|c| c.signed_area()).sum();
        let length = contours.iter().map(|c| c.length()).sum();
        Source {
            contours,
            pieces,
            plines,
            shape,
            first_piece,
            tol,
            has_flat: has_flat && !straighten,
            area,
            length,
        }
    }

    /// The normalised input contours (outer first).
    pub fn contours(&self) -> &[Contour] {
        &self.contours
    }

    /// Closed loops of the inward offset by `d` (mm): counter-clockwise outers, clockwise holes.
    /// With `refit`, arc runs from cubics are fitted back to cubics.
    ///
    /// Where the region has a neck exactly 2 d wide (a gull-wing pin 0.45 mm wide under a
    /// 0.45 mm wall), the offset collapses there to a line of zero width, and cavalier_contours
    /// can join its pieces across the region with chords that are the offset of nothing (an
    /// SOIC-8 body: walls cut diagonally across it). Such a result is cut again DEGENERATE_NUDGE
    /// nearer the boundary (the neck then keeps a sliver of width 2 nudges), else as far further
    /// in, then ten times that.
    ///
    /// cavalier_contours compares positions to 1e-5 mm by default; a trace that runs into a
    /// degenerate corner in steps of nanometres (an Onshape trackball shell at z = 5.875) can make
    /// it stitch pieces of the offset across the part (a 114 mm chord through a 1.85 mm wall).
    /// An unsound result that the nudges do not mend, and whose area no inward offset can have,
    /// is therefore cut again with positions compared to [`FINE_POS_EPS`].
    ///
    /// Holes left without an outer loop around them are dropped: they are the offset of nothing.
    pub fn offset(&self, d: f64, refit: bool) -> Result<Vec<Contour>, OffsetFailure> {
        let mut out = self.offset_checked(d, refit)?.0;
        drop_orphan_holes(&mut out, self.tol);
        Ok(out)
    }

    /// [`Source::offset`], and how unsound the result is: the length (mm) of its untraced
    /// segments longer than [`UNTRACED_MAX`] (0: sound). Where no cut is sound, the least
    /// unsound one is returned.
    fn offset_checked(&self, d: f64, refit: bool) -> Result<(Vec<Contour>, f64), OffsetFailure> {
        let (first, bad) = self.offset_at(d, refit, None)?;
        // Nearly straight arcs are kept while the offset is sound: as lines they cut the walls
        // along free-form curves into line and arc runs, and planning took 2-4 times as long.
        // Where cavalier_contours loses their offsets it may say nothing (an empty result is
        // sound), so an empty result is checked against the straightened input; an unsound
        // one is cut from it before any nudge, which can make the offset sound by losing it.
        let straight = || Source::build(&self.region(), self.tol, 0.0, true);
        if bad == 0.0 {
            if !first.is_empty() || !self.has_flat || d <= 0.0 {
                return Ok((first, 0.0));
            }
            return Ok(match straight().offset_checked(d, refit) {
                Ok((c, 0.0)) => (c, 0.0),
                _ => (first, 0.0),
            });
        }
        let mut best = (first, bad);
        // The candidate is kept if it is less unsound; is the best now sound?
        fn keep(best: &mut (Vec<Contour>, f64), c: (Vec<Contour>, f64)) -> bool {
            if c.1 < best.1 {
                *best = c;
            }
            best.1 == 0.0
        }
        if self.has_flat
            && let Ok(c) = straight().offset_checked(d, refit)
            && keep(&mut best, c)
        {
            return Ok(best);
        }
        let s = d.signum();
        for k in [-1.0, 1.0, -10.0, 10.0] {
            if let Ok(c) = self.offset_at(d + s * k * DEGENERATE_NUDGE, refit, None)
                && keep(&mut best, c)
            {
                return Ok(best);
            }
        }
        // Finer comparisons are no better in general (on 139 models they lose whole walls and
        // add crumbs more often than the default): they are tried only for a result whose area
        // an inward offset cannot have.
        let whole = self.area;
        let plausible = |c: &[Contour]| {
            let area: f64 = c.iter().map(|c| c.signed_area()).sum();
            d <= 0.0 || (area > 0.0 && area < whole && !self.too_little(area, d))
        };
        if !plausible(&best.0)
            && let Ok((c, b)) = self.offset_at(d, refit, Some(FINE_POS_EPS))
            && b == 0.0
            && plausible(&c)
        {
            return Ok((c, 0.0));
        }
        // Short line pieces at a slight turn (a traced curve's last steps into a corner, 4 um
        // long) can make cavalier_contours drop a stretch of the offset: an Onshape trackball
        // base's wall cut a corner 1.5 mm deep, every nudge alike. Without the corners that lie
        // within MERGE_DEV tolerances of the line past them, the input is the same within that.
        let region = self.region();
        let merged = Source::build(&region, self.tol, MERGE_DEV * self.tol, true);
        if merged.pieces.len() < self.pieces.len()
            && let Ok(c) = merged.offset_at(d, refit, None)
            && keep(&mut best, c)
        {
            return Ok(best);
        }
        // Last, finer comparisons for a plausible result that stays unsound: a faceted fillet of
        // steps 30 um long at the foot of a T-slot lip, a nut's slits 0.1 mm wide beside it (a CT
        // CoreTechnologie frame at z = -221.625), was stitched to the other lip's corner by a
        // 6.2 mm chord at every nudge, and is cut soundly with positions compared to 1e-8.
        // It is sound only if no stretch of the input lies inside it: on a SolidWorks link at
        // z = -47.97545 (a groove 2.54 mm deep beside a 54 um corner piece left untraced), the
        // fine cut was sound by its traces and lost the groove's wall.
        if plausible(&best.0)
            && let Ok((c, 0.0)) = self.offset_at(d, refit, Some(FINE_POS_EPS))
            && plausible(&c)
            && (d <= 4.0 * self.tol || lost_length(&self.contours, &c, self.tol, true) == 0.0)
        {
            return Ok((c, 0.0));
        }
        // Last of all, the corners of short line pieces up to MERGE_DEV_COARSE tolerances off
        // the line past them are dropped: an Onshape trackball's boss has a spike 20 um long
        // beside a step 2.6 um back at its rim (two faces that miss each other by 21 um), and
        // every cut of it was empty. The wall may then be that far off the exact offset there
        // (which verify reports), but it is not lost.
        let coarse = Source::build(&region, self.tol, MERGE_DEV_COARSE * self.tol, true);
        if coarse.pieces.len() < merged.pieces.len()
            && let Ok(c) = coarse.offset_at(d, refit, None)
            && keep(&mut best, c)
        {
            return Ok(best);
        }
        // Then spikes of material up to MERGE_DEV_COARSE tolerances wide are cut
        // ([`cut_material_spikes`]: hairpins whose short side lies in the material), and where
        // that is not enough, up to d / 2 wide: the material of a fold that narrow lies in the
        // band an inward offset takes away, and cutting it moves the wall by at most its width
        // (verify reports how far). A Shapr3D mouse (HOOPS Exchange) has a pocket whose corner
        // fillet runs past the floor it meets and a face whose section runs back under it to
        // the floor, tangent to it (OCCT's section has the zigzag too): at z = 56.425 the fold
        // is 1.5 um wide and 47 um long, at z = 56.575 83 um wide and 0.42 mm long. Its cusps
        // made cavalier_contours' raw offset of that 153 mm hole run backwards at every cut
        // (it drops such a loop whole): two layers lost its wall.
        // (Every stage above returned once the best was sound: it is not, here.)
        for eps in [MERGE_DEV_COARSE * self.tol, 0.5 * d.abs()] {
            if eps < MERGE_DEV_COARSE * self.tol {
                continue;
            }
            let cut = |c: &Contour| cut_material_spikes(c, eps, MERGE_SHORT_TOLS * self.tol);
            let pinned = Region {
                outer: cut(&region.outer),
                holes: region.holes.iter().map(cut).collect(),
            };
            if pinned != region {
                let s = Source::build(&pinned, self.tol, 0.0, false);
                if let Ok(c) = s.offset_at(d, refit, None)
                    && keep(&mut best, c)
                {
                    return Ok(best);
                }
            }
        }
        Ok(best)
    }

    /// The normalised input as a region again.
    fn region(&self) -> Region {
        Region {
            outer: self.contours[0].clone(),
            holes: self.contours[1..].to_vec(),
        }
    }

    /// The offset at `d` (positions compared to `pos_eps`, cavalier's default if None), and the
    /// length of its segments that are the offset of no input piece nor a join, counting those
    /// longer than [`UNTRACED_MAX`] (0: sound).
    fn offset_at(
        &self,
        d: f64,
        refit: bool,
        pos_eps: Option<f64>,
    ) -> Result<(Vec<Contour>, f64), OffsetFailure> {
        if self.plines.is_empty() {
            return Ok((Vec::new(), 0.0));
        }
        let mut opts = ShapeOffsetOptions::default();
        if let Some(e) = pos_eps {
            opts.pos_equal_eps = e;
        }
        let shape = match run_offset(self.shape.as_ref(), &self.plines, d, &opts) {
            Ok(s) => s,
            Err(message) => {
                // Find a contour that fails alone, to name it.
                let contour = (0..self.plines.len()).find(|&i| {
                    run_offset(None, std::slice::from_ref(&self.plines[i]), d, &opts).is_err()
                });
                let contour = contour.map(|i| self.contour_of_pline(i));
                return Err(OffsetFailure { contour, message });
            }
        };
        let boxes: Vec<BBox> = self.pieces.iter().map(|p| p.seg.bbox()).collect();
        let grid = Grid::new(&boxes, d.abs() + 1e-3, (d.abs() * 2.0).max(0.25));
        let mut out = Vec::new();
        let mut bad = 0.0;
        let untraced = UNTRACED_MAX.max(10.0 * self.tol);
        for pl in shape.ccw_plines.iter().chain(shape.cw_plines.iter()) {
            let segs = drop_retraced(self.trace(&pl.polyline, d, &grid), self.tol);
            if segs.is_empty() {
                continue;
            }
            bad += segs
                .iter()
                .filter(|(_, o)| *o == OutOrigin::Unknown)
                .map(|(s, _)| (s.end() - s.start()).hypot())
                .filter(|&l| l > untraced)
                .sum::<f64>();
            let segs = self.rebuild(segs, d, refit);
            if !segs.is_empty() {
                out.push(Contour::new(segs));
            }
        }
        // The check's polygons are within tol of the loops: it needs the offset well over that.
        // A lost loop weighs LOST_WEIGHT of its length: any candidate without it is preferred, but
        // one that stitches a chord across the part is worse (a SolidWorks shell 1 mm thick at
        // z = -25.68: every cut either lost the 493 mm hole's wall or drew 100 mm of chords).
        if d > 4.0 * self.tol {
            bad += LOST_WEIGHT * lost_length(&self.contours, &out, self.tol, false);
        }
        // Loops whose material an inward offset cannot have (none, or more than the region's)
        // are the offset of nothing: as unsound as a chord all round the region. cavalier_contours
        // cut an Onshape trackball's round boss (48 mm2, a 2 um step at its rim) into one
        // clockwise loop of 0.0015 mm2 that traced to the input; as sound, it lost the walls.
        // So is less material than the region keeps past the band within d of its boundary
        // (see `too_little`): cavalier_contours returned nothing for the next boss (33 mm2, 21 mm
        // round; a 6 um step at its rim), and for a SolidWorks shell 1 mm wide (463 mm2, 1140 mm
        // round) with positions compared finer, one loop of 6e-13 mm2.
        // (Holes alone are the offset of nothing too, and are dropped: judged without them.)
        if d > 0.0 {
            let (whole, length) = (self.area, self.length);
            let mut area: f64 = out.iter().map(|c| c.signed_area()).sum();
            let mut empty = out.is_empty();
            if !empty && area <= 0.0 {
                let mut kept = out.clone();
                drop_orphan_holes(&mut kept, self.tol);
                area = kept.iter().map(|c| c.signed_area()).sum();
                empty = kept.is_empty();
            }
            let little = self.too_little(if empty { 0.0 } else { area }, d);
            if little || (!empty && (area <= 0.0 || area >= whole)) {
                bad += length;
            }
        }
        Ok((out, bad))
    }

    /// Whether an inward offset by `d` with material `area` lost some: the points within d of
    /// the boundary cover at most its length times d, plus a disc of radius d for each hole
    /// (the band widens by that round a hole, and narrows by it inside the outline; where it
    /// overlaps itself it covers less), so the offset keeps at least the rest; the tolerance
    /// along the boundary is the slack. Not judged for offsets within a few tolerances, which
    /// the input's steps can undo.
    fn too_little(&self, area: f64, d: f64) -> bool {
        let holes = self.contours.len().saturating_sub(1) as f64;
        let least = self.area - self.length * (d + self.tol) - holes * std::f64::consts::PI * d * d;
        d > 4.0 * self.tol && area < least
    }

    fn contour_of_pline(&self, i: usize) -> usize {
        match self.pieces[self.first_piece[i]].origin {
            Origin::Exact { contour, .. } | Origin::Cubic { contour, .. } => contour,
        }
    }

    /// Output polyline to segments, each with the input piece it came from.
    fn trace(&self, pl: &Polyline<f64>, d: f64, grid: &Grid) -> Vec<(Segment, OutOrigin)> {
        let n = pl.vertex_count();
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let v = pl.at(i);
            let w = pl.at((i + 1) % n);
            let a = Point::new(v.x, v.y);
            let b = Point::new(w.x, w.y);
            let seg = match Segment::from_bulge(a, b, v.bulge) {
                Some(s) => s,
                None => continue,
            };
            let origin = self.origin_of(&seg, d, grid);
            out.push((seg, origin));
        }
        out
    }

    fn origin_of(&self, seg: &Segment, d: f64, grid: &Grid) -> OutOrigin {
        let m = seg.eval(0.5);
        let ad = d.abs();
        for &pi in grid.at(m) {
            let pc = &self.pieces[pi as usize];
            let hit = match (seg, &pc.seg) {
                (Segment::Line(o), Segment::Line(p)) => {
                    let uo = (o.to - o.from).normalize();
                    let lp = p.length();
                    let up = (p.to - p.from) / lp;
                    let along = (m - p.from).dot(up) / lp;
                    cross(uo, up).abs() < 1e-7
                        && uo.dot(up) > 0.0
                        && (cross(up, m - p.from).abs() - ad).abs() < TRACE_EPS
                        && (-1e-6..=1.0 + 1e-6).contains(&along)
                }
                // Its ends and middle `d` from the piece's circle, and its radius the piece's
                // less or more `d`: within TRACE_EPS, or 1e-5 of the radius for the radius (the
                // output's own centre and radius are ill-conditioned where the sagitta is
                // small: 2.4e-4 mm off for an arc of radius 205 turning 0.15 degrees, its points
                // 2e-10 off).
                (Segment::Arc(o), Segment::Arc(p)) => {
                    let off = |q: Point| (((q - p.center).hypot() - p.radius).abs() - ad).abs();
                    o.sweep.signum() == p.sweep.signum()
                        && ((o.radius - p.radius).abs() - ad).abs() < TRACE_EPS.max(1e-5 * p.radius)
                        && off(m) < TRACE_EPS
                        && off(o.from()) < TRACE_EPS
                        && off(o.to()) < TRACE_EPS
                }
                _ => false,
            };
            if hit {
                return match pc.origin {
                    Origin::Exact { contour, seg } => OutOrigin::Exact { contour, seg },
                    Origin::Cubic { contour, seg } => OutOrigin::Cubic { contour, seg },
                };
            }
        }
        // A round join centred on an input vertex?
        if let Segment::Arc(o) = seg
            && (o.radius - ad).abs() < TRACE_EPS
        {
            for &pi in grid.at(o.center) {
                let pc = &self.pieces[pi as usize];
                if (pc.seg.start() - o.center).hypot() < TRACE_EPS {
                    // Between two biarc pieces of one cubic it is part of that cubic's run.
                    let prev = self.prev_piece(pi as usize);
                    if let (Origin::Cubic { contour, seg }, Some(q)) = (pc.origin, prev)
                        && q.origin == pc.origin
                    {
                        return OutOrigin::Cubic { contour, seg };
                    }
                    return OutOrigin::Join;
                }
            }
        }
        OutOrigin::Unknown
    }

    fn prev_piece(&self, pi: usize) -> Option<&Piece> {
        // Piece before `pi` in its own polyline (cyclic).
        let k = self
            .first_piece
            .partition_point(|&f| f <= pi)
            .checked_sub(1)?;
        let start = self.first_piece[k];
        let end = self
            .first_piece
            .get(k + 1)
            .copied()
            .unwrap_or(self.pieces.len());
        let prev = if pi == start { end - 1 } else { pi - 1 };
        self.pieces.get(prev)
    }

    /// Exact arcs from their input centres and radii, split pieces merged, cubic runs refitted.
    fn rebuild(&self, segs: Vec<(Segment, OutOrigin)>, d: f64, refit: bool) -> Vec<Segment> {
        let mut v: Vec<(Segment, OutOrigin)> = Vec::with_capacity(segs.len());
        for (s, o) in segs {
            let s = match (s, o) {
                (Segment::Arc(a), OutOrigin::Exact { contour, seg }) => {
                    match self.contours[contour].segments[seg] {
                        Segment::Arc(src) => Segment::Arc(snap_arc(&a, src.center, {
                            let r1 = src.radius - d;
                            let r2 = src.radius + d;
                            if (r1 - a.radius).abs() <= (r2 - a.radius).abs() {
                                r1
                            } else {
                                r2
                            }
                        })),
                        _ => Segment::Arc(a),
                    }
                }
                (Segment::Arc(a), OutOrigin::Join) => Segment::Arc(a),
                (s, _) => s,
            };
            // Merge with the previous piece of the same exact input segment.
            if let (Some((prev, po)), OutOrigin::Exact { .. }) = (v.last_mut(), o)
                && *po == o
                && let Some(m) = merge(prev, &s)
            {
                *prev = m;
                continue;
            }
            v.push((s, o));
        }
        // Wrap-around merge of the last and first pieces.
        if v.len() > 1 {
            let (first, fo) = v[0];
            let (last, lo) = v[v.len() - 1];
            if fo == lo
                && matches!(fo, OutOrigin::Exact { .. })
                && let Some(m) = merge(&last, &first)
            {
                v[0] = (m, fo);
                v.pop();
            }
        }
        if !refit || !v.iter().any(|(_, o)| matches!(o, OutOrigin::Cubic { .. })) {
            return v.into_iter().map(|(s, _)| s).collect();
        }
        // Start the loop at a run boundary (when there is one).
        let n = v.len();
        // One run: offsets of one input cubic, or of consecutive input cubics of one contour,
        // joined tangent-continuously (a smooth free-form curve fitted in several cubics is
        // refitted across its joints; a corner between two cubics ends the run).
        let contours = &self.contours;
        let same_run = |v: &[(Segment, OutOrigin)], i: usize, j: usize| match (v[i].1, v[j].1) {
            (
                OutOrigin::Cubic { contour, seg },
                OutOrigin::Cubic {
                    contour: c2,
                    seg: s2,
                },
            ) => {
                let m = contours[contour].segments.len();
                contour == c2
                    && (s2 == seg || s2 == (seg + 1) % m || seg == (s2 + 1) % m)
                    && (v[i].0.tangent(1.0) - v[j].0.tangent(0.0)).hypot() < 1e-3
            }
            _ => false,
        };
        let start = (0..n)
            .find(|&i| !same_run(&v, (i + n - 1) % n, i))
            .unwrap_or(0);
        v.rotate_left(start);
        let acc = self.tol * REFIT_FRACTION;
        let mut out = Vec::with_capacity(n);
        let mut i = 0;
        let segs_only: Vec<Segment> = v.iter().map(|(s, _)| *s).collect();
        while i < n {
            if !matches!(v[i].1, OutOrigin::Cubic { .. }) {
                out.push(segs_only[i]);
                i += 1;
                continue;
            }
            let mut j = i + 1;
            while j < n && same_run(&v, j - 1, j) {
                j += 1;
            }
            refit_run(&segs_only[i..j], acc, &mut out);
            i = j;
        }
        out
    }
}

/// The pieces of one contour with the corners between two line pieces dropped where one of
/// the two is shorter than `short` and the corner lies within `dev` of the line joining their
/// far ends (one line from the first's start to the second's end, the first's origin).
/// Drop the clockwise loops (holes) of an offset that no counter-clockwise loop encloses: an
/// offset is regions, and a hole alone is the offset of nothing. cavalier_contours can keep one
/// where the region collapses: a 0.44996 mm strip between a hole and an outline whose corners
/// are not concentric (a HOOPS SolidWorks servo case), offset by 0.225 from both sides, left the
/// hole's offset alone, printed as an outer wall 21 um off the outline's offset.
fn drop_orphan_holes(out: &mut Vec<Contour>, tol: f64) {
    if out.iter().all(|c| c.is_ccw()) {
        return;
    }
    let outers: Vec<(BBox, Vec<Point>)> = out
        .iter()
        .filter(|c| c.is_ccw())
        .map(|c| (c.bbox(), c.polygon(tol)))
        .collect();
    out.retain(|c| {
        if c.is_ccw() {
            return true;
        }
        let p = c.sample_point();
        outers.iter().any(|(b, poly)| {
            p.x >= b.min.x - tol
                && p.x <= b.max.x + tol
                && p.y >= b.min.y - tol
                && p.y <= b.max.y + tol
                && winding_number(poly, p) != 0
        })
    });
}

/// The length of the input loops whose offset an inward offset `out` lost: a sound one keeps
/// every point of the input boundary at least the offset distance outside its material, so a
/// loop with a point inside it was dropped. cavalier_contours can lose a hole's whole offset,
/// with no segment of it left to trace: a faceted tapped hole 1 mm long around a bolt, two of its
/// steps 0.3 um long at a turn of 0.5 degrees (a CT CoreTechnologie frame of T-nuts and bolts),
/// printed its wall 225 um off, across the hole. One point per loop; with `every_piece`, the
/// middle of every segment, and the length of those inside (a stretch of the boundary lost).
fn lost_length(input: &[Contour], out: &[Contour], tol: f64, every_piece: bool) -> f64 {
    if out.is_empty() {
        return 0.0;
    }
    let loops: Vec<(BBox, Vec<Point>)> = out.iter().map(|c| (c.bbox(), c.polygon(tol))).collect();
    let inside = |p: Point| {
        let w: i32 = loops
            .iter()
            .filter(|(b, _)| b.contains(p))
            .map(|(_, poly)| winding_number(poly, p))
            .sum();
        w > 0
    };
    let loops_lost: f64 = input
        .iter()
        .filter(|c| !c.segments.is_empty() && inside(c.sample_point()))
        .map(|c| c.length())
        .sum();
    if !every_piece {
        return loops_lost;
    }
    input
        .iter()
        .flat_map(|c| &c.segments)
        .filter(|g| inside(g.eval(0.5)))
        .map(|g| g.length())
        .sum::<f64>()
        .max(loops_lost)
}

fn merge_short_lines(v: Vec<Piece>, short: f64, dev: f64) -> Vec<Piece> {
    // The one line for two consecutive pieces, where they may be merged.
    let merged = |x: Segment, y: Segment| match (x, y) {
        (Segment::Line(a), Segment::Line(b)) if a.length() < short || b.length() < short => {
            let (s, e) = (a.from, b.to);
            let l = (e - s).hypot();
            (l > MIN_PIECE && cross((e - s) / l, a.to - s).abs() <= dev)
                .then(|| Segment::line(s, e))
        }
        _ => None,
    };
    let mut out: Vec<Piece> = Vec::with_capacity(v.len());
    for p in v {
        if let Some(q) = out.last_mut()
            && let Some(m) = merged(q.seg, p.seg)
        {
            q.seg = m;
            continue;
        }
        out.push(p);
    }
    // The last and the first (the contour is closed).
    if out.len() > 2
        && let Some(m) = merged(out[out.len() - 1].seg, out[0].seg)
    {
        out[0].seg = m;
        out[0].origin = out[out.len() - 1].origin;
        out.pop();
    }
    out
}

/// An arc whose sagitta is under `sagitta` (mm), as the line between its ends (None for any
/// other segment). The biarcs of a nearly straight cubic have radii of a kilometre, and
/// cavalier_contours cannot intersect their offsets reliably: a SolidWorks extruder body's wall
/// lost 100 mm2 where two of them (sagitta 0.3 nm) met a 0.09 mm step, and an ElectronBot box's
/// (ST-Developer) hole wall was cut by an arc 29 mm across the part, from biarcs of radius
/// 5e5 mm (sagitta 40 nm) of a 25 mm side bowed 0.16 um.
fn flat(g: &Segment, sagitta: f64) -> Option<Segment> {
    match g {
        Segment::Arc(a) if 2.0 * a.radius * (0.25 * a.sweep).sin().powi(2) < sagitta => {
            Some(Segment::line(a.from(), a.to()))
        }
        _ => None,
    }
}

/// Run cavalier_contours' shape offset, turning a panic into an error.
fn run_offset(
    shape: Option<&Shape<f64>>,
    plines: &[Polyline<f64>],
    d: f64,
    opts: &ShapeOffsetOptions<f64>,
) -> Result<Shape<f64>, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match shape {
        Some(s) => s.parallel_offset(d, opts),
        None => Shape::from_plines(plines.to_vec()).parallel_offset(d, opts),
    }))
    .map_err(|e| {
        e.downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| e.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "offset panicked".into())
    })
}

/// The arc `a` rebuilt around the exact `center` with the exact `radius`, same end angles.
fn snap_arc(a: &Arc, center: Point, radius: f64) -> Arc {
    let a0 = (a.from() - center).atan2();
    Arc::new(center, radius, a0, a.sweep)
}

/// Two consecutive pieces of one input line or arc as one segment.
fn merge(a: &Segment, b: &Segment) -> Option<Segment> {
    match (a, b) {
        (Segment::Line(x), Segment::Line(y)) => Some(Segment::line(x.from, y.to)),
        (Segment::Arc(x), Segment::Arc(y))
            if x.center == y.center
                && x.radius == y.radius
                && x.sweep.signum() == y.sweep.signum() =>
        {
            let sweep = x.sweep + y.sweep;
            if sweep.abs() > TAU + 1e-9 {
                return None;
            }
            Some(Segment::Arc(Arc::new(
                x.center,
                x.radius,
                x.start_angle,
                sweep.clamp(-TAU, TAU),
            )))
        }
        _ => None,
    }
}

/// The traced output with its retraced runs cut out: a segment followed by itself backwards
/// (ends and middle within `eps`) encloses nothing, and the pair goes, repeatedly (a run out
/// and back). cavalier_contours' offset of a slit narrower than the wall (a Fusion 360 chair
/// mount plate's zig-zag slot) ran a wall 8.8 mm into it and back, 224 um off the offset.
fn drop_retraced(segs: Vec<(Segment, OutOrigin)>, eps: f64) -> Vec<(Segment, OutOrigin)> {
    let back = |s: &Segment, t: &Segment| {
        (t.end() - s.start()).hypot() <= eps
            && (t.start() - s.end()).hypot() <= eps
            && (t.eval(0.5) - s.eval(0.5)).hypot() <= eps
            && s.length() > eps
    };
    let mut out: Vec<(Segment, OutOrigin)> = Vec::with_capacity(segs.len());
    for x in segs {
        if let Some(last) = out.last()
            && back(&last.0, &x.0)
        {
            out.pop();
            continue;
        }
        out.push(x);
    }
    // Around the closing vertex too: the last segment and the first.
    while out.len() >= 2 && back(&out[out.len() - 1].0, &out[0].0) {
        out.pop();
        out.remove(0);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wall run 8.8 mm into a slit and back (the chair mount plate's: out to (-0.030,
    /// -39.366) and back to 0.1 um beside where it left), itself with a step out and back at
    /// its tip, and one around the closing vertex: all cut, the square's sides stay.
    #[test]
    fn runs_out_and_back_are_cut_from_a_traced_wall() {
        let p = Point::new;
        let l = |a: Point, b: Point| (Segment::line(a, b), OutOrigin::Unknown);
        let (a, b, c) = (p(0.0, 0.0), p(10.0, 0.0), p(10.0, 10.0));
        let (tip, step) = (p(10.1, -8.8), p(10.2, -8.8));
        let segs = vec![
            l(a, b),
            l(b, tip),
            l(tip, step),
            l(step, tip),
            l(tip, p(10.0, 1e-7)),
            l(p(10.0, 1e-7), c),
            l(c, p(0.0, 10.0)),
            l(p(0.0, 10.0), a),
            l(a, p(-3.0, 0.0)),
            l(p(-3.0, 0.0), a),
        ];
        let out = drop_retraced(segs, 1e-3);
        let ends: Vec<(Point, Point)> = out.iter().map(|(s, _)| (s.start(), s.end())).collect();
        assert_eq!(
            ends,
            vec![
                (a, b),
                (p(10.0, 1e-7), c),
                (c, p(0.0, 10.0)),
                (p(0.0, 10.0), a)
            ]
        );
        // A run that does not come back within eps stays.
        let kept = drop_retraced(vec![l(a, b), l(b, p(0.0, 0.01)), l(p(0.0, 0.01), a)], 1e-3);
        assert_eq!(kept.len(), 3);
    }
    use crate::geom2d::nest_contours;

    /// A polygon with axis-aligned sides whose corners are rounded by the given radii (0: sharp).
    fn rounded(pts: &[(f64, f64, f64)]) -> Contour {
        let n = pts.len();
        let pt = |i: usize| Point::new(pts[i % n].0, pts[i % n].1);
        let mut ends = Vec::new(); // (arrive, leave, arc) per corner
        for (i, &(_, _, r)) in pts.iter().enumerate() {
            let p = pt(i);
            let a = (p - pt(i + n - 1)).normalize();
            let b = (pt(i + 1) - p).normalize();
            if r == 0.0 {
                ends.push((p, p, None));
                continue;
            }
            let turn = cross(a, b).signum();
            let (t0, t1) = (p - a * r, p + b * r);
            let c = t0 + crate::geom2d::Vec2::new(-a.y, a.x) * (turn * r);
            let start = (t0.y - c.y).atan2(t0.x - c.x);
            ends.push((t0, t1, Some(Arc::new(c, r, start, turn * FRAC_PI_2))));
        }
        let mut segs = Vec::new();
        for i in 0..n {
            if let Some(arc) = ends[i].2 {
                segs.push(Segment::Arc(arc));
            }
            segs.push(Segment::line(ends[i].1, ends[(i + 1) % n].0));
        }
        Contour::new(segs)
    }

    fn bulge_contour(v: &[(f64, f64, f64)]) -> Contour {
        Contour::from_bulge_polyline(v)
    }

    /// The bulge polyline `v` (counter-clockwise) as a contour, and the offset of the region it
    /// bounds by `d`, as walls cut it (tolerance 1 um, refitted).
    fn wall_of(v: &[(f64, f64, f64)], d: f64) -> (Contour, Vec<Contour>) {
        let input = bulge_contour(v);
        assert!(input.is_ccw());
        let region = nest_contours(vec![input.clone()], 1e-3).remove(0);
        let out = Source::new(&region, 1e-3).offset(d, true).unwrap();
        (input, out)
    }

    /// `out` is not empty and every sample of it is `d` (within 0.1 um) from `input`.
    fn assert_offset_of(out: &[Contour], input: &Contour, d: f64) {
        assert_offset_within(out, input, d, 1e-4);
    }

    /// `out` is not empty and every sample of it is `d` (within `eps`) from `input`.
    fn assert_offset_within(out: &[Contour], input: &Contour, d: f64, eps: f64) {
        assert!(!out.is_empty());
        for c in out {
            for s in &c.segments {
                for k in 0..=8 {
                    let p = s.eval(k as f64 / 8.0);
                    let dist = input
                        .segments
                        .iter()
                        .map(|g| g.distance(p))
                        .fold(f64::INFINITY, f64::min);
                    assert!(
                        (dist - d).abs() < eps,
                        "{p:?} is {dist} from the boundary (segment {:?} -> {:?})",
                        s.start(),
                        s.end()
                    );
                }
            }
        }
    }

    /// An SOIC-8 layer: a 5 x 5.36 mm body with four pins 0.45 mm wide on each long side, cut
    /// by a 0.45 mm wall (offset 0.225): every pin collapses to a line of zero width. Offset at
    /// exactly d, cavalier_contours joined the collapsed pins' pieces by chords across the body
    /// (diagonals 6.3 mm long, 370 um off the exact offset in the G-code). Each loop of the
    /// result is an offset of the input: every point 0.225 from the boundary, within 1e-4, and
    /// its area is the body's inner rectangle's with the pins' joins.
    #[test]
    fn pins_exactly_twice_the_offset_wide_collapse_without_chords_across() {
        let (w, d) = (0.45, 0.225);
        // Body corners rounded 0.05, pin tips 0.025 (as the part's sections are).
        let (rb, rt) = (0.05, 0.025);
        let mut pts = vec![(0.0, 0.0, rb)];
        for k in 0..4 {
            let x = 0.37 + 1.27 * k as f64;
            pts.extend([
                (x, 0.0, 0.0),
                (x, -0.71, rt),
                (x + w, -0.71, rt),
                (x + w, 0.0, 0.0),
            ]);
        }
        pts.push((5.0, 0.0, rb));
        pts.push((5.0, 5.36, rb));
        for k in (0..4).rev() {
            let x = 0.37 + 1.27 * k as f64;
            pts.extend([
                (x + w, 5.36, 0.0),
                (x + w, 6.07, rt),
                (x, 6.07, rt),
                (x, 5.36, 0.0),
            ]);
        }
        pts.push((0.0, 5.36, rb));
        let input = rounded(&pts);
        assert!(input.is_ccw());
        let region = nest_contours(vec![input.clone()], 1e-3).remove(0);
        let src = Source::new(&region, 1e-3);
        let out = src.offset(d, true).unwrap();
        assert_offset_of(&out, &input, d);
        let area: f64 = out.iter().map(|c| c.signed_area()).sum();
        // The inner rectangle (the body's corners, rounded less than d, come out sharp) and a
        // round join (radius d) at each of the 16 corners where a pin meets the body.
        let inner = (5.0 - 2.0 * d) * (5.36 - 2.0 * d) + 16.0 * d * d * (1.0 - FRAC_PI_2 / 2.0);
        assert!((area - inner).abs() < 1e-3, "area {area} vs {inner}");
    }

    /// Five vertices (x, y, bulge) left of a SolidWorks extruder body's section at z = 8.925
    /// after dropping every vertex the defect does not need: two arcs of radius 1e6 mm (0.3 nm
    /// and 2 nm sagitta, the biarcs of nearly straight cubics) meet a 0.09 mm step. Their
    /// offsets cut at a grazing angle and cavalier_contours' offset by 0.225 came out empty (in
    /// the part: a wall of 286 mm2 where 389 mm2 is right, one arc 4 mm across the part). Offset
    /// as lines (sagittas under 1e-3 tolerances), it is the offset: 1.425534 mm2 (GEOS's buffer of
    /// the outline in 64 chords per arc: 1.425534).
    #[test]
    fn arcs_of_a_kilometre_radius_are_offset_as_lines() {
        const V: [(f64, f64, f64); 5] = [
            (-220.9938002199, 162.49999999998997, 0.0),
            (
                -222.49380024658967,
                165.95181557966862,
                -3.726706809804566e-7,
            ),
            (-223.9938002199, 165.98936064859123, 0.0),
            (-223.993800219901, 165.90175877915317, -7.029992294451711e-6),
            (-224.49380184487882, 166.00187646102495, 0.0),
        ];
        let d = 0.225;
        let (input, out) = wall_of(&V, d);
        assert_offset_of(&out, &input, d);
        let area: f64 = out.iter().map(|c| c.signed_area()).sum();
        assert!((area - 1.425534).abs() < 2e-6, "{area}");
    }

    /// Ten vertices (x, y, bulge) of an Onshape trackball base's section at z = 17.475 after
    /// dropping every vertex the defect does not need: a convex corner traced in steps that
    /// shrink to 6 um. cavalier_contours' offset by 0.225 drops a stretch of the corner (5.8798
    /// mm2 for GEOS's 5.932554), at every nudge; without the short steps' corners (within 0.25
    /// um of the lines past them) it is the offset: every point 0.225 from the outline within
    /// 0.3 um, the area GEOS's within 1e-5.
    #[test]
    fn a_corner_cut_by_short_steps_is_offset_without_them() {
        const V: [(f64, f64, f64); 10] = [
            (-21.769100059898676, 46.09326577648331, 0.0),
            (-21.718829193239003, 43.29181918856949, 0.044262273982786884),
            (-21.681821032485697, 43.23914578129656, 0.0),
            (-21.552946154499416, 43.145465857794406, 0.0),
            (-21.506812809869373, 43.13129957875759, 0.0),
            (-21.483168156250265, 43.12700671369694, 0.0),
            (-21.471470026019055, 43.12559121351386, 0.0),
            (-21.46574852229734, 43.125067621332185, 0.0),
            (-21.453187455582977, 43.12413898169461, 0.0),
            (-15.592696711810753, 43.476293035621104, 0.0),
        ];
        let d = 0.225;
        let (input, out) = wall_of(&V, d);
        let area: f64 = out.iter().map(|c| c.signed_area()).sum();
        assert!((area - 5.932554).abs() < 1e-5, "{area}");
        assert_offset_within(&out, &input, d, 3e-4);
    }

    #[test]
    fn an_offset_stitched_across_the_part_is_cut_again_with_finer_comparisons() {
        // Thirteen vertices (x, y, bulge) left of the section of an Onshape trackball shell at
        // z = 5.875 (a 1.85 mm wall with traced corners in micrometre steps) after dropping every
        // vertex the defect does not need. With cavalier_contours' default position comparison
        // (1e-5) the 0.225 mm offset has chords across the part and a negative area; nudging
        // the distance does not mend it.
        const V: [(f64, f64, f64); 13] = [
            (-43.3, -32.8445836266641, 0.0),
            (-30.150000000000002, 46.4, 0.0),
            (
                -28.936424810075625,
                46.39999999999999,
                -0.041263570115734914,
            ),
            (-28.95, 46.5642135623731, 0.0),
            (-30.15, 48.25, 0.41421356237309503),
            (-42.98292796843303, -37.53610397358398, 0.0),
            (25.7974173179347, -53.22417856442258, 0.017648523990528183),
            (27.440217642633836, -52.39686753047021, 0.0),
            (27.442943557823934, -52.39560578118702, 0.0),
            (
                27.476535051477484,
                -52.37768812231489,
                -0.0006940024797240671,
            ),
            (43.47011083712907, -36.87129168247277, 0.005379329420176272),
            (45.15, 33.25, 0.41421356237309503),
            (43.3, -32.8445836266641, -0.07522730475649397),
        ];
        let d = 0.225;
        let (input, out) = wall_of(&V, d);
        assert_offset_of(&out, &input, d);
        let area: f64 = out.iter().map(|c| c.signed_area()).sum();
        assert!(area > 0.0 && area < input.signed_area(), "{area}");
    }

    /// The hole of an ElectronBot box's section at z = 67.62 (ST-Developer), in a 40 x 45 mm
    /// square: 75 pieces, its right side a cubic 25 mm long bowed 0.16 um (biarcs of radius
    /// 5e5 mm, sagitta 40 nm), its corners traced in steps that halve down to 0.1 um. The offset
    /// by 0.225 had an arc 29 mm long across the hole (the part's wall 6.2 mm off); cut from the
    /// input with arcs of sagitta under tol / 16 as lines, it is the offset: every point 0.225
    /// from the boundary, the hole's loop 429.3726 mm2 as GEOS's buffer (2000 chords per cubic)
    /// within the walls' fitting budget (250.3 before).
    #[test]
    fn a_hole_with_a_side_bowed_a_fraction_of_a_micrometre_is_offset_round() {
        // (cubic?, [x0, y0, x1, y1, ...]): a line's two points, a cubic's four.
        const HOLE: [(bool, [f64; 8]); 75] = [
            (
                false,
                [
                    14.332713381213384,
                    -28.0,
                    -14.33268092578508,
                    -28.0,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -14.33268092578508,
                    -28.0,
                    -14.335904367049423,
                    -27.951106141221434,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                true,
                [
                    -14.335904367049423,
                    -27.95110614122143,
                    -13.824842211032022,
                    -27.91741318092942,
                    -13.315114054326044,
                    -27.85271961826228,
                    -12.81131385648107,
                    -27.768322349565075,
                ],
            ),
            (
                true,
                [
                    -12.81131385648107,
                    -27.768322349565075,
                    -12.050396329342954,
                    -27.640852449257395,
                    -11.295338975630651,
                    -27.467725503865015,
                    -10.55032986404139,
                    -27.267816609285937,
                ],
            ),
            (
                true,
                [
                    -10.55032986404139,
                    -27.267816609285937,
                    -9.803548109132304,
                    -27.06743205989803,
                    -9.061762254347494,
                    -26.837495705728042,
                    -8.336135856899947,
                    -26.570198234509842,
                ],
            ),
            (
                true,
                [
                    -8.336135856899947,
                    -26.570198234509842,
                    -7.9731459129691045,
                    -26.43648439164022,
                    -7.610365024021105,
                    -26.293314528388624,
                    -7.262040288382963,
                    -26.124694834085858,
                ],
            ),
            (
                true,
                [
                    -7.262040288382963,
                    -26.124694834085858,
                    -7.090007750580789,
                    -26.04141601129084,
                    -6.917869783789078,
                    -25.950874265908126,
                    -6.760077372440598,
                    -25.842679142297435,
                ],
            ),
            (
                true,
                [
                    -6.760077372440598,
                    -25.842679142297435,
                    -6.623936113587615,
                    -25.749329784085376,
                    -6.414277451755314,
                    -25.586531291000906,
                    -6.416410615521586,
                    -25.40446491282584,
                ],
            ),
            (
                false,
                [
                    -6.416410615521586,
                    -25.40446491282584,
                    -6.4121939143002225,
                    -25.404197521582383,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.4121939143002225,
                    -25.404197521582383,
                    -6.4121939143002225,
                    -25.40410217791886,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.4121939143002225,
                    -25.40410217791886,
                    -6.412193914300223,
                    -25.40400532086385,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.412193914300223,
                    -25.40400532086385,
                    -6.412193914300223,
                    -25.40381160675383,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.412193914300223,
                    -25.40381160675383,
                    -6.4121939143002225,
                    -25.403424178533797,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.4121939143002225,
                    -25.403424178533797,
                    -6.4121939143002225,
                    -25.402649322093723,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.4121939143002225,
                    -25.402649322093723,
                    -6.4121939143002225,
                    -25.401099609213574,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.4121939143002225,
                    -25.401099609213574,
                    -6.412193914300223,
                    -25.398000183453288,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.412193914300223,
                    -25.398000183453288,
                    -6.412193914300223,
                    -25.391801331932697,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.412193914300223,
                    -25.391801331932697,
                    -6.4121939143002225,
                    -25.37940362889153,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.4121939143002225,
                    -25.37940362889153,
                    -6.412193914300223,
                    -25.354608222809194,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.412193914300223,
                    -25.354608222809194,
                    -6.4121939143002225,
                    -25.30501741064452,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.4121939143002225,
                    -25.30501741064452,
                    -6.412193914300223,
                    -25.20583578631518,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.412193914300223,
                    -25.20583578631518,
                    -6.4121939143002225,
                    -25.00747253765649,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.4121939143002225,
                    -25.00747253765649,
                    -6.412193914300224,
                    -24.610592128992014,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.412193914300224,
                    -24.610592128992014,
                    -6.412193914300224,
                    -23.816702059686687,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.412193914300224,
                    -23.816702059686687,
                    -6.412193914300223,
                    -22.228921921076036,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.412193914300223,
                    -22.228921921076036,
                    -6.4121939143002225,
                    -19.053361643854732,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.4121939143002225,
                    -19.053361643854732,
                    -6.4121939143002225,
                    -12.702241089412142,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                true,
                [
                    -6.4121939143002225,
                    -12.702241089412142,
                    -6.4121939143002225,
                    -8.46816073627,
                    -6.412032896991083,
                    -4.234080300144278,
                    -6.412032896991083,
                    -5.1510802664056276e-14,
                ],
            ),
            (
                false,
                [
                    -6.412032896991083,
                    -5.1510802664056276e-14,
                    -6.417522462457241,
                    4.980732520838636e-05,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.417522462457241,
                    4.980732520838636e-05,
                    -6.417494072935692,
                    0.00010005386654197442,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.417494072935692,
                    0.00010005386654197442,
                    -6.417465459403189,
                    0.00015069578540030358,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.417465459403189,
                    0.00015069578540030358,
                    -6.417408230917685,
                    0.00025197882582694934,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.417408230917685,
                    0.00025197882582694934,
                    -6.417293768266272,
                    0.0004545417181900537,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.417293768266272,
                    0.0004545417181900537,
                    -6.4170648201598235,
                    0.0008596546815457218,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.4170648201598235,
                    0.0008596546815457218,
                    -6.416606832989581,
                    0.0016698294835873482,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.416606832989581,
                    0.0016698294835873482,
                    -6.415690494742332,
                    0.003289974240260678,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    -6.415690494742332,
                    0.003289974240260678,
                    -6.41385636331207,
                    0.006529442577411669,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                true,
                [
                    -6.41385636331207,
                    0.006529442577411669,
                    -6.4126329632908226,
                    0.008688721359156461,
                    -6.411408270892593,
                    0.010847267908780066,
                    -6.410182286268325,
                    0.01300508026644109,
                ],
            ),
            (
                true,
                [
                    -6.410182286268325,
                    0.01300508026644109,
                    -6.407730332720624,
                    0.017320677347277793,
                    -6.405273210328592,
                    0.021633337698240492,
                    -6.402810920370053,
                    0.02594304563977054,
                ],
            ),
            (
                true,
                [
                    -6.402810920370053,
                    0.02594304563977054,
                    -6.397886514635717,
                    0.03456215665347612,
                    -6.392941439998899,
                    0.04316945886873123,
                    -6.387975707832197,
                    0.05176482687076028,
                ],
            ),
            (
                true,
                [
                    -6.387975707832197,
                    0.05176482687076028,
                    -6.378045842193239,
                    0.06895279563594564,
                    -6.368033371471189,
                    0.0860930428551106,
                    -6.357938405125613,
                    0.10318456628768093,
                ],
            ),
            (
                true,
                [
                    -6.357938405125613,
                    0.10318456628768093,
                    -6.337762248360985,
                    0.13734428949200497,
                    -6.317256535177708,
                    0.17130937847644082,
                    -6.296422439001657,
                    0.20507185679914727,
                ],
            ),
            (
                true,
                [
                    -6.296422439001657,
                    0.20507185679914727,
                    -6.254870726322513,
                    0.27240805351948183,
                    -6.2120124766869305,
                    0.33893811842171,
                    -6.167861821776671,
                    0.4045996933387511,
                ],
            ),
            (
                true,
                [
                    -6.167861821776671,
                    0.4045996933387511,
                    -6.0798142878825905,
                    0.535545423471136,
                    -5.9866236967028295,
                    0.6630290960941224,
                    -5.888477920834245,
                    0.7865883357871594,
                ],
            ),
            (
                true,
                [
                    -5.888477920834245,
                    0.7865883357871594,
                    -5.6924609212595145,
                    1.0333611716022617,
                    -5.4767435831995845,
                    1.2642216177064702,
                    -5.243832190883883,
                    1.4765220877178826,
                ],
            ),
            (
                true,
                [
                    -5.243832190883883,
                    1.4765220877178826,
                    -4.777101878875024,
                    1.9019502457091657,
                    -4.245058472760127,
                    2.2486231747864758,
                    -3.673738060186717,
                    2.5166116727001926,
                ],
            ),
            (
                true,
                [
                    -3.673738060186717,
                    2.5166116727001926,
                    -2.532743954110904,
                    3.0518162442266332,
                    -1.254428474383273,
                    3.2716237117257028,
                    -3.3580957332845094e-15,
                    3.2716237117254003,
                ],
            ),
            (
                true,
                [
                    -3.3580957332845094e-15,
                    3.2716237117254003,
                    1.2544969450922043,
                    3.271623711725708,
                    2.5328854725603396,
                    3.051792005184194,
                    3.6739267116126553,
                    2.51652317874533,
                ],
            ),
            (
                true,
                [
                    3.6739267116126553,
                    2.51652317874533,
                    4.245375784925129,
                    2.2484532226624196,
                    4.77752339943886,
                    1.9016609070713664,
                    5.244318359299335,
                    1.4760788921512684,
                ],
            ),
            (
                true,
                [
                    5.244318359299335,
                    1.4760788921512684,
                    5.477114423520813,
                    1.2638362018993028,
                    5.6927279620695925,
                    1.0330494476679142,
                    5.888655766039755,
                    0.7863644289679695,
                ],
            ),
            (
                true,
                [
                    5.888655766039755,
                    0.7863644289679695,
                    5.9866379370861535,
                    0.6629989177589386,
                    6.0796807118844285,
                    0.5357218457043336,
                    6.167597101583313,
                    0.404993356108309,
                ],
            ),
            (
                true,
                [
                    6.167597101583313,
                    0.404993356108309,
                    6.211648640766292,
                    0.3394903116646639,
                    6.2544139102544,
                    0.27312275054870533,
                    6.2958788563238,
                    0.20595258739126954,
                ],
            ),
            (
                true,
                [
                    6.2958788563238,
                    0.20595258739126954,
                    6.316560237236797,
                    0.1724502712922205,
                    6.336918221403246,
                    0.1387483450327737,
                    6.356951656882241,
                    0.10485460422855321,
                ],
            ),
            (
                true,
                [
                    6.356951656882241,
                    0.10485460422855321,
                    6.36692894475921,
                    0.08797444357983834,
                    6.376825738807024,
                    0.07104670726095218,
                    6.386641932582705,
                    0.05407236129963744,
                ],
            ),
            (
                true,
                [
                    6.386641932582705,
                    0.05407236129963744,
                    6.391555341175178,
                    0.045576003219935914,
                    6.3964485564351135,
                    0.03706796750938189,
                    6.401321567228282,
                    0.028548375387884798,
                ],
            ),
            (
                true,
                [
                    6.401321567228282,
                    0.028548375387884798,
                    6.403759283722942,
                    0.02428646193769053,
                    6.40619194410203,
                    0.020021656511129457,
                    6.408619547109125,
                    0.015753974284304473,
                ],
            ),
            (
                true,
                [
                    6.408619547109125,
                    0.015753974284304473,
                    6.409833636903244,
                    0.013619626361276175,
                    6.411046461755181,
                    0.011484558896382353,
                    6.412258021516464,
                    0.009348773788032894,
                ],
            ),
            (
                false,
                [
                    6.412258021516464,
                    0.009348773788032894,
                    6.414074622912129,
                    0.00614418638156411,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    6.414074622912129,
                    0.00614418638156411,
                    6.414982263798561,
                    0.004541397496377943,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    6.414982263798561,
                    0.004541397496377943,
                    6.415435919181898,
                    0.003739879459509821,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    6.415435919181898,
                    0.003739879459509821,
                    6.415662705595096,
                    0.0033390895675617935,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    6.415662705595096,
                    0.0033390895675617935,
                    6.415776088480765,
                    0.003138686906635434,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    6.415776088480765,
                    0.003138686906635434,
                    6.415832777342811,
                    0.0030384836475487722,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    6.415832777342811,
                    0.0030384836475487722,
                    6.41587529286039,
                    0.002963330359708527,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    6.41587529286039,
                    0.002963330359708527,
                    6.415889243053723,
                    0.0029386705295932894,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                false,
                [
                    6.415889243053723,
                    0.0029386705295932894,
                    6.412032896991019,
                    -5.151087889565531e-14,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                true,
                [
                    6.412032896991019,
                    -5.151080266405621e-14,
                    6.412032896991019,
                    -8.468066313494392,
                    6.412193914299775,
                    -16.93613269498025,
                    6.412193914299775,
                    -25.404199034973836,
                ],
            ),
            (
                false,
                [
                    6.412193914299775,
                    -25.404199034973836,
                    6.41641061552159,
                    -25.40446491282584,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
            (
                true,
                [
                    6.41641061552159,
                    -25.40446491282584,
                    6.414271375456791,
                    -25.587049905502006,
                    6.625156845629212,
                    -25.750350125103996,
                    6.761720625470652,
                    -25.843804777367577,
                ],
            ),
            (
                true,
                [
                    6.761720625470652,
                    -25.843804777367577,
                    6.920294567122023,
                    -25.95232163734539,
                    7.09325048581,
                    -26.043126118956607,
                    7.266078198844601,
                    -26.126647875690217,
                ],
            ),
            (
                true,
                [
                    7.266078198844601,
                    -26.126647875690217,
                    7.6132486245524085,
                    -26.29442353696548,
                    7.974681606490825,
                    -26.437055055510356,
                    8.33635738283537,
                    -26.570279836032505,
                ],
            ),
            (
                true,
                [
                    8.33635738283537,
                    -26.570279836032505,
                    9.06129303702621,
                    -26.83731290747119,
                    9.802349215663027,
                    -27.067053952898505,
                    10.548402564363634,
                    -27.26729938264846,
                ],
            ),
            (
                true,
                [
                    10.548402564363634,
                    -27.26729938264846,
                    11.295643429999348,
                    -27.46786354944238,
                    12.053009108412763,
                    -27.64150381320517,
                    12.816257096712057,
                    -27.769149753631233,
                ],
            ),
            (
                true,
                [
                    12.816257096712057,
                    -27.769149753631233,
                    13.318451885629088,
                    -27.853137038355325,
                    13.826529996343577,
                    -27.91752157725407,
                    14.33593689273295,
                    -27.951106145852346,
                ],
            ),
            (
                false,
                [
                    14.335936892732947,
                    -27.95110614585235,
                    14.332713381213384,
                    -28.0,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
            ),
        ];
        let p = Point::new;
        let hole = Contour::new(
            HOLE.iter()
                .map(|&(cubic, v)| {
                    if cubic {
                        Segment::Cubic(crate::geom2d::Cubic {
                            p: [p(v[0], v[1]), p(v[2], v[3]), p(v[4], v[5]), p(v[6], v[7])],
                        })
                    } else {
                        Segment::line(p(v[0], v[1]), p(v[2], v[3]))
                    }
                })
                .collect(),
        );
        let square = bulge_contour(&[
            (-20.0, -35.0, 0.0),
            (20.0, -35.0, 0.0),
            (20.0, 10.0, 0.0),
            (-20.0, 10.0, 0.0),
        ]);
        let region = nest_contours(vec![square.clone(), hole.clone()], 1e-3).remove(0);
        let d = 0.225;
        let out = Source::new(&region, 1e-3).offset(d, true).unwrap();
        assert_eq!(out.len(), 2);
        let boundary = Contour::new(
            square
                .segments
                .iter()
                .chain(&hole.segments)
                .copied()
                .collect(),
        );
        for c in &out {
            assert_offset_within(std::slice::from_ref(c), &boundary, d, 3e-4);
        }
        let hole_area = out.iter().map(|c| c.signed_area()).fold(0.0, f64::min);
        assert!((hole_area + 429.3726).abs() < 5e-3, "{hole_area}");
    }

    /// A hole 1.05 x 0.12 mm of a faceted tapped hole around a bolt (CT CoreTechnologie frame at
    /// z = -521.475, between a 24-gon bolt and its 75-gon hole), with two steps 0.3 um long at
    /// turns of half a degree. cavalier_contours lost its whole offset by 0.225 (no segment left
    /// to trace): the wall ran across the hole. Its wall is a loop 0.225 from it.
    #[test]
    fn a_small_hole_with_submicrometre_steps_keeps_its_offset() {
        let hole = bulge_contour(&[
            (481.47626463197133, 592.4804718621184, 0.0),
            (481.7041370934574, 592.5306303634732, 0.0),
            (481.7044206472311, 592.530679047629, 0.0),
            (481.7242749555928, 592.5350493908215, 0.0),
            (481.72458907268833, 592.535067724411, 0.0),
            (481.99999927041483, 592.550000190481, 0.0),
            (482.27540946814133, 592.535067724411, 0.0),
            (482.2757250444071, 592.5350493908212, 0.0),
            (482.29557935276904, 592.5306790476295, 0.0),
            (482.2958629065426, 592.5306303634732, 0.0),
            (482.52373536802264, 592.4804718621195, 0.0),
            (482.51733959497216, 592.4318910625473, 0.0),
            (482.0, 592.4999999999998, 0.0),
            (481.4826604050218, 592.4318910625461, 0.0),
        ]);
        assert!(!hole.is_ccw());
        let outer = bulge_contour(&[
            (470.0, 580.0, 0.0),
            (495.0, 580.0, 0.0),
            (495.0, 600.0, 0.0),
            (470.0, 600.0, 0.0),
        ]);
        let region = nest_contours(vec![outer, hole.clone()], 1e-3).remove(0);
        let out = Source::new(&region, 1e-3).offset(0.225, true).unwrap();
        assert_eq!(out.len(), 2, "{out:?}");
        let ring: Vec<Contour> = out.iter().filter(|c| !c.is_ccw()).cloned().collect();
        assert_eq!(ring.len(), 1);
        assert_offset_of(&ring, &hole, 0.225);
        // The grown hole is the hole's area, its perimeter times d and a disc of radius d, less
        // what its concave corners overlap: between those bounds.
        let a = -ring[0].signed_area();
        let (h, l) = (-hole.signed_area(), hole.length());
        let full = h + l * 0.225 + std::f64::consts::PI * 0.225 * 0.225;
        assert!(
            a > h + 0.8 * l * 0.225 && a <= full + 1e-9,
            "{a} {h} {l} {full}"
        );
    }

    /// A T-slot of an aluminium extrusion with a nut in it, united (a CT CoreTechnologie frame at
    /// z = -221.625): the slot's lips end in faceted fillets of steps 30 um long and the nut leaves
    /// slits 0.1 mm wide beside them. Grown by 0.225 (0.223 to 0.23 alike, so every nudge), the
    /// hole's offset came back from cavalier_contours with a 6.2 mm chord from one lip's fillet to
    /// the other lip's corner, across the slot. Its wall is the hole's offset, everywhere.
    #[test]
    fn a_t_slot_with_faceted_fillets_is_offset_without_chords() {
        let pts: [(f64, f64); 78] = [
            (513.0, 20.0),
            (513.0, 18.0),
            (512.899999856949, 18.0),
            (512.899999856949, 18.600000023842),
            (512.873205184937, 18.700000047684),
            (512.7999999523159, 18.773205041885),
            (512.7978684663768, 18.774405613541735),
            (512.7910791691095, 18.777877249373002),
            (512.7666864958655, 18.786733632900862),
            (512.7312638917098, 18.791622825323422),
            (512.700000047684, 18.799999952316),
            (511.8500140073769, 18.799999952316),
            (511.80499162422717, 18.767121155204855),
            (511.38316198558596, 18.528999924659402),
            (511.3968565079106, 16.16830412163483),
            (511.38490778463904, 14.70000028610201),
            (512.358648538589, 14.700000286102),
            (512.4056717599876, 14.705482741312837),
            (512.4464306649498, 14.714603944649584),
            (512.486517190933, 14.728615283966),
            (512.5229075903064, 14.756885975858498),
            (512.5559231105531, 14.777092649473161),
            (512.5669969320298, 14.785971438885076),
            (512.589992523193, 14.809002399445),
            (514.954229354858, 17.672668457031),
            (514.99436378479, 17.752854824066),
            (514.995428562164, 17.842518091202),
            (514.957208633423, 17.923634529114),
            (514.9097895295356, 17.96184611547224),
            (514.9405349535107, 18.0),
            (516.0, 18.0),
            (516.0, 17.060659885406),
            (512.9393396377562, 13.999999999999753),
            (507.060660362244, 14.0),
            (504.0000000000002, 17.060659885406253),
            (504.0, 18.0),
            (505.05946504648927, 18.0),
            (505.09021047046434, 17.961846115472216),
            (505.042791366577, 17.923634529114),
            (505.004571437836, 17.842518091202),
            (505.00563621521, 17.752854824066),
            (505.045770645142, 17.672668457031),
            (507.410007476807, 14.809002399445),
            (507.433000051251, 14.785974597527373),
            (507.4449886074611, 14.776420374576146),
            (507.47709240969346, 14.75688597585842),
            (507.513482809067, 14.728615283966),
            (507.5763764616016, 14.710329878177355),
            (507.6046853068914, 14.708205596113656),
            (507.641351461411, 14.700000286102),
            (508.6130214103336, 14.700000286102),
            (508.5919451705684, 17.9652497472631),
            (508.59612168026234, 18.52899979431302),
            (508.55921393368925, 18.546389627487113),
            (508.16976541312334, 18.79999995231655),
            (507.299999952316, 18.799999952316),
            (507.2687361082904, 18.791622825322786),
            (507.22832095649443, 18.785326909769093),
            (507.20892569893834, 18.77787954217149),
            (507.2021316655047, 18.774405687824753),
            (507.200000047684, 18.773205041885),
            (507.126794815063, 18.700000047684),
            (507.100000143051, 18.600000023842),
            (507.100000143051, 18.0),
            (507.0, 18.0),
            (507.0, 20.000000000000007),
            (507.5, 20.000000000000007),
            (507.5, 19.699999988079),
            (508.31538477783624, 19.699999988079),
            (508.31538477783624, 29.0),
            (508.6962779833519, 29.0),
            (508.69627798335324, 15.0),
            (511.30372201664676, 15.0),
            (511.3037220166481, 29.0),
            (511.62173020458386, 29.0),
            (511.62173020459323, 19.699999988079),
            (512.5, 19.699999988079),
            (512.5, 20.000000000000007),
        ];
        let v: Vec<(f64, f64, f64)> = pts.iter().map(|&(x, y)| (x, y, 0.0)).collect();
        let hole = bulge_contour(&v);
        assert!(!hole.is_ccw());
        let outer = bulge_contour(&[
            (400.0, -100.0, 0.0),
            (600.0, -100.0, 0.0),
            (600.0, 100.0, 0.0),
            (400.0, 100.0, 0.0),
        ]);
        let region = nest_contours(vec![outer, hole.clone()], 1e-3).remove(0);
        let out = Source::new(&region, 1e-3).offset(0.225, true).unwrap();
        let ring: Vec<Contour> = out.iter().filter(|c| !c.is_ccw()).cloned().collect();
        assert_eq!(ring.len(), 1, "{out:?}");
        assert_offset_of(&ring, &hole, 0.225);
    }

    /// The section of a SolidWorks link (its own frame applied) at z = -47.97545: a groove 2.54 mm
    /// deep in a flat side, its flanks nearly straight cubics (a cone cut 6 um off its axis).
    /// The offset by 0.225 leaves the 54 um corner piece where the side meets the flank untraced
    /// (cavalier_contours turns its arc of radius 3.9e6 into a line). With positions compared to
    /// 1e-8, the last resort was sound by its traces and lost the groove's wall: printed 2.09 mm
    /// off. No stretch of the boundary may lie inside the wall, and the wall stays d from it.
    #[test]
    fn a_groove_beside_an_untraced_corner_piece_keeps_its_wall() {
        use crate::geom2d::Cubic;
        let p = |q: [f64; 2]| Point::new(q[0], q[1]);
        #[allow(non_snake_case)]
        let L = |a: [f64; 2], b: [f64; 2]| Segment::line(p(a), p(b));
        #[allow(non_snake_case)]
        let C = |q: [[f64; 2]; 4]| Segment::Cubic(Cubic::new(p(q[0]), p(q[1]), p(q[2]), p(q[3])));
        let outline = Contour::new(vec![
            C([
                [76.2, -155.72210845389597],
                [75.72605182070781, -155.2965822032451],
                [75.25574967801852, -154.86349377644856],
                [74.81080652863216, -154.40753590531534],
            ]),
            C([
                [74.81080652863216, -154.40753590531534],
                [74.58830861864192, -154.17952998251226],
                [74.37097686058598, -153.94459033368767],
                [74.17133045565402, -153.69617228614808],
            ]),
            C([
                [74.17133045565402, -153.69617228614808],
                [73.97361630219925, -153.45015852001535],
                [73.78421337317124, -153.1822129352402],
                [73.66000000000001, -152.89072891482152],
            ]),
            L(
                [73.66000000000001, -152.89072891482152],
                [73.66000000000001, -151.68076748078107],
            ),
            C([
                [73.66000000000001, -151.68076748078107],
                [73.784191936811, -151.38933376377426],
                [73.97354745769553, -151.12143733497373],
                [74.17122020365545, -150.8754612987725],
            ]),
            C([
                [74.17122020365545, -150.8754612987725],
                [74.37088302318666, -150.6270088948432],
                [74.58823925213677, -150.39203933431426],
                [74.81076210683229, -150.16400601194755],
            ]),
            C([
                [74.81076210683229, -150.16400601194755],
                [75.2557181168951, -149.70803128782092],
                [75.72603619311802, -149.27492822332118],
                [76.2, -148.84938794170662],
            ]),
            L([76.2, -148.84938794170662], [76.2, 100.17316681548735]),
            C([
                [76.2, 100.17316681548735],
                [75.72605182070787, 100.59869306613817],
                [75.25574967801846, 101.0317814929348],
                [74.81080652863216, 101.48773936406796],
            ]),
            C([
                [74.81080652863216, 101.48773936406796],
                [74.58830861864193, 101.71574528687103],
                [74.37097686058597, 101.95068493569565],
                [74.17133045565402, 102.19910298323522],
            ]),
            C([
                [74.17133045565402, 102.19910298323522],
                [73.97361630219928, 102.44511674936793],
                [73.78421337317124, 102.71306233414312],
                [73.66000000000001, 103.00454635456177],
            ]),
            L(
                [73.66000000000001, 103.00454635456177],
                [73.66000000000001, 104.21450778860228],
            ),
            C([
                [73.66000000000001, 104.21450778860228],
                [73.78419193681096, 104.50594150560899],
                [73.97354745769557, 104.77383793440966],
                [74.17122020365545, 105.01981397061084],
            ]),
            C([
                [74.17122020365545, 105.01981397061084],
                [74.37088302318666, 105.26826637454015],
                [74.58823925213674, 105.50323593506903],
                [74.8107621068323, 105.73126925743578],
            ]),
            C([
                [74.8107621068323, 105.73126925743578],
                [75.25571811689507, 106.18724398156237],
                [75.72603619311809, 106.6203470460622],
                [76.2, 107.0458873276767],
            ]),
            L([76.2, 107.0458873276767], [76.2, 116.78141575839496]),
            L(
                [76.2, 116.78141575839496],
                [-6.038709888435334e-16, 116.78141575839496],
            ),
            L(
                [-6.038709888435334e-16, 116.78141575839496],
                [-6.038709888435334e-16, 57.57898111754928],
            ),
            L(
                [-6.038709888435334e-16, 57.57898111754928],
                [-6.038709888435334e-16, -57.5789811175493],
            ),
            L(
                [-6.038709888435334e-16, -57.5789811175493],
                [-6.038709888435334e-16, -132.31684972309188],
            ),
            C([
                [-6.038709888435334e-16, -132.31684972309188],
                [0.8466671825055722, -133.00246818790706],
                [1.6933344543873616, -133.68808654237665],
                [2.54, -134.37370702857888],
            ]),
            L([2.54, -134.37370702857888], [2.54, -137.87998242616064]),
            C([
                [2.54, -137.87998242616064],
                [1.6933344543873772, -138.56560291236283],
                [0.8466671825056024, -139.25122126683246],
                [-6.038709888435334e-16, -139.93683973164764],
            ]),
            L(
                [-6.038709888435334e-16, -139.93683973164764],
                [-6.038709888435334e-16, -261.0866576332545],
            ),
            L(
                [-6.038709888435334e-16, -261.0866576332545],
                [76.2, -261.08665763325337],
            ),
            L([76.2, -261.08665763325337], [76.2, -155.72210845389597]),
        ]);
        assert!(outline.is_ccw());
        let region = nest_contours(vec![outline.clone()], 1e-3).remove(0);
        let out = Source::new(&region, 1e-3).offset(0.225, true).unwrap();
        assert_eq!(
            lost_length(std::slice::from_ref(&outline), &out, 1e-3, true),
            0.0
        );
        // The groove's bottom (x = 2.54, y -137.88..-134.37) has its wall at x = 2.765 (the least
        // unsound cut is nudged by 1e-4).
        let at_bottom = out.iter().flat_map(|c| &c.segments).any(|g| {
            (g.eval(0.5).x - 2.765).abs() < 2e-4 && (-137.8..-134.4).contains(&g.eval(0.5).y)
        });
        assert!(at_bottom, "{out:?}");
        assert_offset_within(&out, &outline, 0.225, 1e-3);
    }

    /// A strip 0.44996 mm wide between a rounded outline (corner radius 1.25) and a hole whose
    /// corners (radius 0.75) are not concentric with it, as in a HOOPS SolidWorks servo case.
    /// Offset by 0.225 from both sides nothing is left (the corners are 0.43 mm wide): the hole's
    /// offset alone was kept, and printed as the outer wall 21 um off the outline's offset.
    #[test]
    fn a_strip_narrower_than_two_offsets_leaves_no_lone_hole() {
        use crate::toolpath::fixtures::rounded_rect;
        let (a, b) = (9.94996, 19.94996);
        let outer = rounded_rect(-a, -b, 2.0 * a, 2.0 * b, 1.25);
        let hole = rounded_rect(-9.5, -19.5, 19.0, 39.0, 0.75).reversed();
        let region = nest_contours(vec![outer, hole], 1e-3).remove(0);
        let out = Source::new(&region, 1e-3).offset(0.225, true).unwrap();
        let area: f64 = out.iter().map(|c| c.signed_area()).sum();
        assert!(out.iter().all(|c| c.is_ccw()), "{out:?}");
        assert!(area.abs() < 1e-3, "{area}");
        // The same strip 0.5 mm wide keeps its two wall loops.
        let (a, b) = (10.0, 20.0);
        let outer = rounded_rect(-a, -b, 2.0 * a, 2.0 * b, 1.25);
        let hole = rounded_rect(-9.5, -19.5, 19.0, 39.0, 0.75).reversed();
        let region = nest_contours(vec![outer, hole], 1e-3).remove(0);
        let out = Source::new(&region, 1e-3).offset(0.225, true).unwrap();
        assert!(
            out.iter().any(|c| c.is_ccw()) && out.iter().any(|c| !c.is_ccw()),
            "{out:?}"
        );
    }

    /// An Onshape trackball base's round boss at z = 0.375 (48 mm2): at its rim a 17 um step and
    /// a 2 um one back (two faces that miss each other). cavalier_contours cut it into chords,
    /// and, from the straightened input, into one clockwise loop of 0.0015 mm2 that traced to
    /// the input: taken as sound, the boss lost its walls. Only its finer comparisons cut it.
    #[test]
    fn a_boss_cut_into_a_loop_of_nothing_keeps_its_wall() {
        let v = [
            (-33.44935461501643, -30.91607505181061, 0.00102556949892369),
            (-33.46295660337008, -30.905264345628893, 0.00102472466115877),
            (-33.47660280752946, -30.894509506278514, 0.00254178007811786),
            (-33.51065885447309, -30.868060885568546, 0.00254120406192646),
            (-33.54498201247591, -30.841959837364, 0.00510672726738501),
            (-33.61488627397977, -30.7904694245085, 0.0050009932318876),
            (-33.68581722579078, -30.740402462432996, 0.01013570126363871),
            (-33.83472836495869, -30.641907399999198, 0.00990979685571193),
            (-33.98746881525149, -30.54945883633807, 0.01023511921330774),
            (-34.149394612725544, -30.46015680069434, 0.01037513165703539),
            (-34.31486182012906, -30.377603629760145, 0.00478806906562626),
            (-34.39143749587391, -30.34225715399235, 0.0048779322167952),
            (
                -34.468681999200506,
                -30.308397599118834,
                0.00242200258666131,
            ),
            (-34.50695862184697, -30.29228134232256, 0.00245070176669794),
            (-34.54539047285599, -30.276538869913736, 0.00110750566645918),
            (-34.56272919352904, -30.269580251525785, 0.00111398008133522),
            (-34.58009865939844, -30.26269873717375, 0.00053342809748188),
            (
                -34.588408416650154,
                -30.259438174998362,
                0.00053497568520783,
            ),
            (-34.59672512209138, -30.25619537661443, 0.00026214353016367),
            (-34.60079846985363, -30.254614598560096, 0.0002625223282467),
            (-34.60487347413189, -30.2530380956688, 0.0),
            (-34.608908295224005, -30.25148198436277, 0.0),
            (-34.61091608600669, -30.25070943529339, 0.0),
            (-34.61191760300606, -30.25032452216342, 0.0),
            (-34.61241777017677, -30.250132404072964, 0.0),
            (-34.61266770633545, -30.25003642941353, 0.0),
            (-34.612792637608635, -30.24998846315128, 0.0),
            (-34.61285509404998, -30.249964485283392, 0.0),
            (-34.61291748337993, -30.249940534333707, 0.0),
            (-34.63006734053101, -30.24568702623771, 0.0),
            (-34.62933322440251, -30.24375342271709, 1.1814856271479661),
            (-36.3267601707991, -38.75516989160091, 0.0),
            (-32.450219006540365, -32.04080363747248, 0.08300295691262985),
            (-33.40696453749463, -30.95010559305624, 0.0),
            (-33.40777343839467, -30.951095514348715, 0.0),
            (-33.42372563052564, -30.93669415244752, 0.0),
            (-33.42374989496219, -30.936674475391808, 0.0),
            (-33.423822838744385, -30.936615323990182, 0.0),
            (-33.423920115849405, -30.93653644444716, 0.0),
            (-33.4241147343146, -30.93637864759721, 0.0),
            (-33.424504228581604, -30.93606290266315, 0.0),
            (-33.42528424899873, -30.93543080642601, 0.0),
            (-33.42684843779253, -30.934164176941497, 0.0),
            (-33.42999357281411, -30.931621076446113, 0.00024140634085159),
            (-33.433171665726945, -30.92905637417039, 0.00024133279629627),
            (-33.43635223332267, -30.92649474146895, 0.00049221296554239),
            (-33.44284829686378, -30.921278498450192, 0.00049194356383112),
        ];
        let (input, out) = wall_of(&v, 0.225);
        assert_eq!(out.len(), 1);
        // Its area lies within a perimeter's band of the exact one: A - L d + pi d^2.
        let exact = input.area() - input.length() * 0.225 + std::f64::consts::PI * 0.225 * 0.225;
        assert!(
            (out[0].area() - exact).abs() < 0.05,
            "{} vs {exact}",
            out[0].area()
        );
        assert_offset_within(&out, &input, 0.225, 1e-3);
    }

    /// The next boss at z = 1.275 (33 mm2): a spike 20 um long beside a step 2.6 um back at its
    /// rim. Every cut of it, at any nudge or comparison, was empty. With corners up to 4 tol off
    /// the line past them dropped it has its wall, within those 4 um of the exact offset.
    #[test]
    fn a_boss_whose_every_cut_is_empty_keeps_its_wall() {
        let v = [
            (24.903240551077175, -47.90305377876435, 0.00304537019357497),
            (24.909085337758903, -47.88722763189254, 0.0029151084858598),
            (24.914741060137132, -47.87133291124347, 0.00561685001777953),
            (24.92545500136579, -47.83951378681476, 0.00516762209907043),
            (24.935480302688386, -47.80747068468249, 0.00974045527027783),
            (24.953643602945256, -47.74270082078797, 0.00834978560565902),
            (24.96945298380795, -47.67731305740268, 0.01491044656958921),
            (24.994859576842437, -47.545709896905336, 0.01136988321107906),
            (25.013320977756756, -47.41292905841142, 0.00992223341023742),
            (25.026198977660503, -47.27858785321212, 0.00804641001428014),
            (25.034242519984424, -47.14386161414845, 0.00712560384467633),
            (25.03819508210136, -47.008948153203846, 0.00532244487734602),
            (25.038788020382917, -46.87397204867397, 0.0),
            (25.27150795316414, -46.72051572408429, -0.00244887861927277),
            (25.263378872371973, -46.67569811697018, 0.0),
            (24.441451190836197, -42.01431459963596, 0.6347600633125252),
            (20.57306096116176, -48.974816499269295, 0.03724614481224975),
            (20.78154001092726, -49.221721605241385, 0.03479905527049538),
            (21.023384113417332, -49.43622275474871, 0.03419705724912946),
            (21.292416009476753, -49.6154267488307, 0.03452732911107458),
            (21.58344367581351, -49.75608819873757, 0.01746681796303158),
            (21.735617761048957, -49.81099248935341, 0.01821349712817065),
            (21.891310601026433, -49.85490585932689, 0.01870960815464325),
            (22.04981419522044, -49.88721307360282, 0.01988124857179097),
            (22.210322263421116, -49.9072024054478, 0.02014646219893283),
            (22.371774798728705, -49.91428748272144, 0.02396306594506023),
            (22.533169463872554, -49.907125057484365, 0.02658900968509516),
            (22.69294114627898, -49.8837239792974, 0.03309013010747028),
            (22.848670270823348, -49.84150305734259, 0.21650273900925698),
            (24.88378319339243, -47.924139832819684, 0.0),
            (24.88136855203578, -47.923150790465364, 0.0),
            (24.887769604580928, -47.94227703154645, 0.0),
        ];
        let (input, out) = wall_of(&v, 0.225);
        assert_eq!(out.len(), 1);
        assert!(out[0].area() > 0.8 * input.area());
        assert_offset_within(&out, &input, 0.225, 4e-3);
    }

    /// An inward offset keeps at least the region's area less its boundary's length times d
    /// (and a disc of d per hole): the true offsets of a strip, a ring 0.5 mm wide and a plate
    /// with nine holes 0.4 mm apart are above the bound (the ring's by 14 %), and the loop of
    /// 6e-13 mm2 that cavalier_contours cut a SolidWorks shell 1 mm wide into (463 mm2, 1140 mm
    /// round), taken as sound, lost that layer's whole outer wall: it is below it.
    #[test]
    fn an_offset_that_keeps_less_material_than_the_band_leaves_lost_some() {
        use crate::toolpath::fixtures::rounded_rect;
        let d = 0.225;
        let strip = vec![rounded_rect(0.0, 0.0, 20.0, 1.0, 0.2)];
        let ring = vec![
            rounded_rect(0.0, 0.0, 10.0, 10.0, 1.0),
            rounded_rect(0.5, 0.5, 9.0, 9.0, 0.5).reversed(),
        ];
        let mut plate = vec![rounded_rect(0.0, 0.0, 10.0, 10.0, 0.5)];
        for i in 0..3 {
            for j in 0..3 {
                let (x, y) = (3.0 + 1.6 * i as f64, 3.0 + 1.6 * j as f64);
                plate.push(rounded_rect(x, y, 1.2, 1.2, 0.6).reversed());
            }
        }
        for (name, cs) in [("strip", strip), ("ring", ring), ("plate", plate)] {
            let region = nest_contours(cs, 1e-3).remove(0);
            let src = Source::new(&region, 1e-3);
            let out = src.offset(d, false).unwrap();
            let area: f64 = out.iter().map(|c| c.signed_area()).sum();
            assert!(area > 0.0, "{name}: {area}");
            assert!(
                !src.too_little(area, d),
                "{name}: the true offset ({area} mm2) judged lost"
            );
            assert!(src.too_little(6e-13, d), "{name}");
            // Within a few tolerances the input's own steps may undo it: not judged.
            assert!(!src.too_little(0.0, 4e-3));
        }
        // Offset past half the strip's width, nothing is left and nothing is owed.
        let region = nest_contours(vec![rounded_rect(0.0, 0.0, 20.0, 1.0, 0.2)], 1e-3).remove(0);
        assert!(!Source::new(&region, 1e-3).too_little(0.0, 0.55));
    }

    /// The pocket hole of a Shapr3D mouse (HOOPS Exchange 2024, adb_mouse) at z = 56.425 and
    /// z = 56.575, its exact section pieces as the slicer stitched them (OCCT's section has the
    /// same pieces): at each bottom corner the fillet's arc runs past the floor line and a face
    /// between them runs back under it to the floor (at z = 56.425 a fold 1.5 um wide and 47 um
    /// long, at z = 56.575 one 83 um wide and 0.42 mm long, tangent to the floor at its end).
    fn mouse_pocket(z_56_575: bool) -> Contour {
        let p = Point::new;
        let l = |x0, y0, x1, y1| Segment::line(p(x0, y0), p(x1, y1));
        let a = |cx, cy, r, a0, sweep| Segment::Arc(Arc::new(p(cx, cy), r, a0, sweep));
        let c = |q: [f64; 8]| {
            Segment::Cubic(crate::geom2d::Cubic {
                p: [p(q[0], q[1]), p(q[2], q[3]), p(q[4], q[5]), p(q[6], q[7])],
            })
        };
        let segs = if z_56_575 {
            vec![
                c([
                    22.99280821894462,
                    4.147289934560523,
                    23.08320082217173,
                    4.062724012162662,
                    23.223186801607486,
                    4.014942419558394,
                    23.380547483025744,
                    4.014942423146029,
                ]),
                l(
                    23.380547483025744,
                    4.014942423146029,
                    -23.380547484826025,
                    4.014942423146029,
                ),
                c([
                    -23.380547484826025,
                    4.014942423146029,
                    -23.22318680187378,
                    4.014942419536081,
                    -23.08320082083175,
                    4.062724011900614,
                    -22.992808217700908,
                    4.147289935724068,
                ]),
                a(
                    -23.212266685,
                    4.381869297,
                    0.32123121829282303,
                    -0.8186890183574546,
                    -2.2626066337818296,
                ),
                c([
                    -23.53291412546737,
                    4.362511752537605,
                    -23.642985176784524,
                    6.185780230727468,
                    -23.74780505277988,
                    8.407205576994892,
                    -23.835295567827448,
                    10.77081745166006,
                ]),
                c([
                    -23.835295567827448,
                    10.77081745166006,
                    -23.845744509199,
                    10.770818377218193,
                    -23.85619345057157,
                    10.770819293575139,
                    -23.866642391945135,
                    10.770820200653812,
                ]),
                l(
                    -23.866642391945135,
                    10.770820200653812,
                    -23.86664239194514,
                    14.270821111694612,
                ),
                l(
                    -23.86664239194514,
                    14.270821111694612,
                    -8.541732078000003,
                    14.27082111169461,
                ),
                l(
                    -8.541732078000003,
                    14.27082111169461,
                    -8.541732078,
                    4.913380034000001,
                ),
                l(-8.541732078, 4.913380034, -7.041732078, 4.913380034),
                l(-7.041732078, 4.913380034, -7.041732078, 14.270821111694612),
                l(
                    -7.041732078,
                    14.270821111694612,
                    6.708267922,
                    14.27082111169461,
                ),
                l(
                    6.708267922000001,
                    14.27082111169461,
                    6.708267922,
                    4.913380034000001,
                ),
                l(6.708267922, 4.913380034, 8.208267922, 4.913380034),
                l(8.208267922, 4.913380034, 8.208267922, 14.270821111694612),
                l(
                    8.208267922,
                    14.270821111694612,
                    23.533178234945137,
                    14.27082111169461,
                ),
                l(
                    23.533178234945137,
                    14.27082111169461,
                    23.533178234945133,
                    10.34929899795364,
                ),
                l(
                    23.533178234945133,
                    10.34929899795364,
                    23.819452061488263,
                    10.34929899795364,
                ),
                c([
                    23.819452061488263,
                    10.34929899795364,
                    23.735277699580113,
                    8.143529718276111,
                    23.63641751889072,
                    6.076990464184235,
                    23.532914125467588,
                    4.362511752541157,
                ]),
                a(
                    23.212266685,
                    4.381869297,
                    0.32123121829282303,
                    -0.06029700143943067,
                    -2.2626066284910205,
                ),
            ]
        } else {
            vec![
                c([
                    23.187620498559852,
                    3.980304382888449,
                    23.202992969581,
                    3.979360892536604,
                    23.21851476110291,
                    3.9788885657456454,
                    23.23414771626421,
                    3.9788885661020585,
                ]),
                l(
                    23.23414771626421,
                    3.9788885661020585,
                    -23.23414771806449,
                    3.9788885661020585,
                ),
                c([
                    -23.23414771806449,
                    3.9788885661020585,
                    -23.218514762290077,
                    3.978888565743429,
                    -23.202992970095583,
                    3.979360892469645,
                    -23.187620498483486,
                    3.980304382893136,
                ]),
                a(
                    -23.212266685,
                    4.381869297,
                    0.40232053732249323,
                    -1.5094978702781703,
                    -1.589791944975796,
                ),
                c([
                    -23.61422729364058,
                    4.364855071988179,
                    -23.660000195435465,
                    5.446238640827899,
                    -23.702178562113737,
                    6.566299272564995,
                    -23.73964107762291,
                    7.695259331576988,
                ]),
                l(
                    -23.73964107762291,
                    7.695259331576988,
                    -23.842574038809236,
                    10.797218800652821,
                ),
                c([
                    -23.842574038809236,
                    10.797218800652821,
                    -23.852856681799583,
                    10.797219747150367,
                    -23.86313932479099,
                    10.797220684470181,
                    -23.873421967783425,
                    10.797221612539811,
                ]),
                l(
                    -23.873421967783425,
                    10.797221612539811,
                    -23.87342196781514,
                    14.297223748876831,
                ),
                l(
                    -23.87342196781514,
                    14.297223748876831,
                    -8.541732078000003,
                    14.29722374887683,
                ),
                l(
                    -8.541732078000003,
                    14.29722374887683,
                    -8.541732078,
                    4.913380034000001,
                ),
                l(-8.541732078, 4.913380034, -7.041732078, 4.913380034),
                l(-7.041732078, 4.913380034, -7.041732078, 14.297223748876831),
                l(
                    -7.041732078,
                    14.297223748876831,
                    6.708267922,
                    14.29722374887683,
                ),
                l(
                    6.708267922000001,
                    14.29722374887683,
                    6.708267922,
                    4.913380034000001,
                ),
                l(6.708267922, 4.913380034, 8.208267922, 4.913380034),
                l(8.208267922, 4.913380034, 8.208267922, 14.297223748876831),
                l(
                    8.208267922,
                    14.297223748876831,
                    23.539957801424926,
                    14.29722374887683,
                ),
                l(
                    23.539957801424926,
                    14.29722374887683,
                    23.539957801424922,
                    10.375701635135863,
                ),
                l(
                    23.539957801424922,
                    10.375701635135863,
                    23.828586747721115,
                    10.375701635135863,
                ),
                l(
                    23.828586747721115,
                    10.375701635135863,
                    23.739641076974525,
                    7.695259312037363,
                ),
                c([
                    23.739641076974525,
                    7.695259312037363,
                    23.702178561580524,
                    6.566299260039724,
                    23.66000019519311,
                    5.4462386337115065,
                    23.61422729364084,
                    4.364855071994328,
                ]),
                a(
                    23.212266685,
                    4.381869297,
                    0.40232053732249323,
                    -0.042302838320529224,
                    -1.5897919448009212,
                ),
            ]
        };
        Contour::new(segs)
    }

    /// cavalier_contours' raw offset of such a fold's hole runs backwards at its cusps, and it
    /// drops the loop whole: at every cut (nudged, straightened, positions compared finer,
    /// corners merged) the offset by 0.225 lost the 153 mm hole's wall, two layers running. The
    /// folds are cut (up to 4 tol wide, then up to d / 2), and the hole's wall is kept: as long
    /// as GEOS's buffer of the section's polygon (shapely 2.2, 0.01 rad arc steps) says (153.702
    /// and 153.421 mm), and never nearer the exact hole than d less the tolerance nor farther
    /// than d plus the fold's width.
    #[test]
    fn a_hole_whose_corner_folds_back_under_its_fillet_keeps_its_wall() {
        use crate::toolpath::fixtures::rounded_rect;
        let d = 0.225;
        for (later, want, width) in [(false, 153.702, 1.5e-3), (true, 153.421, 0.083)] {
            let z = if later { 56.575 } else { 56.425 };
            let hole = mouse_pocket(later);
            let region = Region {
                outer: rounded_rect(-27.0, 1.0, 54.0, 17.0, 1.0),
                holes: vec![hole.clone()],
            };
            let out = Source::new(&region, 1e-3).offset(d, false).unwrap();
            assert_eq!(out.len(), 2, "z {z}: {} loops", out.len());
            let wall = out.iter().find(|c| !c.is_ccw()).expect("the hole's wall");
            assert!(
                (wall.length() - want).abs() < 0.01,
                "z {z}: {} mm",
                wall.length()
            );
            for s in &wall.segments {
                for k in 0..8 {
                    let q = hole.distance(s.eval(k as f64 / 8.0));
                    assert!(
                        q > d - 1e-3 && q < d + width,
                        "z {z}: {q} at {:?}",
                        s.eval(k as f64 / 8.0)
                    );
                }
            }
        }
    }
}
