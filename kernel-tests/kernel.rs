//! The slicing kernel against OCCT (kernel-tests/reference/*.json, see kernel-tests/README.md).
//!
//! `reference_sections`: every model of models/fixtures and models/real is sliced at every
//! reference layer with tolerance 0.001 mm and compared with OCCT's sections:
//! - grid layers where OCCT's section of a solid is a clean set of closed loops (`consistent`,
//!   `max_node_degree <= 2`, every loop closed): the same number of closed contours per solid, each
//!   matched to one loop; two-sided Hausdorff distance <= 0.001 + 1e-5 mm; loop area within
//!   `max(1e-6 * area, area_tolerance)`; outer loops counter-clockwise and holes clockwise;
//!   OCCT circles come back as our arcs (centre and radius within [`ARC_BOUND`]), OCCT lines as our
//!   lines; net area per solid.
//! - any other section (degenerate plane, inconsistent or non-manifold OCCT answer): our net
//!   area against OCCT's region area or its areas just below / above the plane.
//!
//! `real_files_every_layer`: every file of models/real sliced at 0.15 mm layers over its whole
//! height, every contour closed, no error.
//!
//! Both print a table and fail, listing every mismatch, when anything is wrong.

mod measure;
mod reference;

use measure::{Index, one_sided, points_to};
use nurbslice::geom2d::{Contour, Point, Segment};
use nurbslice::slice::{PreparedSolid, SliceOptions, Slicer};
use rayon::prelude::*;
use reference::{RefEdge, RefLayer, RefLoop, RefSection, Reference};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Slicing tolerance (mm).
const TOL: f64 = 0.001;
/// Spacing bound of OCCT's sampled edges: chords within 1e-5 of the curve.
const SAMPLE_DEV: f64 = 1e-5;
/// Two-sided Hausdorff bound.
const HAUSDORFF: f64 = TOL + SAMPLE_DEV;
/// Arc centre / radius bound. The reference stores every number rounded to 1e-9, so a centre is
/// known to 0.5e-9 per coordinate (0.71e-9 in distance) and a radius to 0.5e-9; both OCCT and
/// we compute them in doubles from the same STEP numbers (placements composed: relative error
/// ~1e-15 of coordinates below 1e3 mm, i.e. ~1e-12 mm). 1e-8 is ten times the rounding bound:
/// any real difference in how the circle is computed (a wrong axis point, a radius taken from a
/// point on the section) shows far above it.
const ARC_BOUND: f64 = 1e-8;
/// The reference JSON stores lengths and areas rounded to 1e-9 (scripts/reference_sections.py
/// `r`): a tiny loop's area (5e-5 mm2) is known to 5e-10 only, above its 1e-6 relative bound.
const REF_ROUNDING: f64 = 1e-9;
/// Sample spacing along segments for the Hausdorff distance (local maxima are then refined).
const SPACING: f64 = 0.05;

/// `x > bound`, and true for NaN: a measurement that failed is a mismatch.
fn exceeds(x: f64, bound: f64) -> bool {
    x.is_nan() || x > bound
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn references() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join("kernel-tests/reference"))
        .expect("kernel-tests/reference")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    v.sort();
    v
}

#[derive(Default)]
struct Stats {
    layers: usize,
    loops: usize,
    region_checks: usize,
    worst_h: f64,
    worst_area_rel: f64,
    failures: Vec<String>,
}

impl Stats {
    fn merge(&mut self, o: Stats) {
        self.layers += o.layers;
        self.loops += o.loops;
        self.region_checks += o.region_checks;
        self.worst_h = self.worst_h.max(o.worst_h);
        self.worst_area_rel = self.worst_area_rel.max(o.worst_area_rel);
        self.failures.extend(o.failures);
    }
}

/// x/y/z box of a prepared solid: x, y from points along its edges, z from its prepared range.
fn solid_bbox(ps: &PreparedSolid) -> [f64; 6] {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        ps.zmin,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
        ps.zmax,
    ];
    for e in &ps.solid.edges {
        for i in 0..=32 {
            let p = e.at(i as f64 / 32.0);
            b[0] = b[0].min(p.x);
            b[1] = b[1].min(p.y);
            b[3] = b[3].max(p.x);
            b[4] = b[4].max(p.y);
        }
    }
    b
}

/// Match our solids to the reference solids (kind "solid") by placed bounding box, greedily,
/// closest first, ties in order. Returns for each reference solid index our solid index.
fn match_solids(
    r: &Reference,
    ours: &[[f64; 6]],
    faces: &[usize],
    fails: &mut Vec<String>,
) -> Vec<Option<usize>> {
    let refs: Vec<usize> = r
        .solids
        .iter()
        .filter(|s| s.kind == "solid")
        .map(|s| s.index)
        .collect();
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for &i in &refs {
        for (j, b) in ours.iter().enumerate() {
            let rb = &r.solids[i].bbox;
            // z is exact on both sides; x, y of ours come from edge points only (a revolved or
            // spherical face bulges past its edges; a sphere may have no edge at all): they count
            // where they are known, as a box that must lie inside the reference box.
            let dz = (rb[2] - b[2]).abs().max((rb[5] - b[5]).abs());
            let outside = [rb[0] - b[0], rb[1] - b[1], b[3] - rb[3], b[4] - rb[4]]
                .iter()
                .filter(|d| d.is_finite())
                .fold(0.0f64, |a, d| a.max(*d));
            let inside = [b[0] - rb[0], b[1] - rb[1], rb[3] - b[3], rb[4] - b[4]]
                .iter()
                .filter(|d| d.is_finite())
                .fold(0.0f64, |a, d| a.max(*d));
            // Alternatives placed on top of each other (a Fusion 360 assembly's 2- and 3-hole
            // chain anchors: the same box to the nanometre) are told apart by their faces.
            let df = r.solids[i].n_faces.abs_diff(faces[j]) as f64;
            let cost = dz.max(outside) + 1e-3 * inside + 1e-6 * df;
            pairs.push((cost, i, j));
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut of_ref = vec![None; r.solids.len()];
    let mut used = vec![false; ours.len()];
    for (cost, i, j) in pairs {
        if of_ref[i].is_some() || used[j] {
            continue;
        }
        let rb = &r.solids[i].bbox;
        let size = (rb[3] - rb[0]).max(rb[4] - rb[1]).max(rb[5] - rb[2]);
        if cost > 1e-3 * size + 0.01 {
            continue;
        }
        of_ref[i] = Some(j);
        used[j] = true;
    }
    for &i in &refs {
        if of_ref[i].is_none() {
            fails.push(format!(
                "reference solid {} ('{}', bbox {:?}) has no solid of ours at its placed position",
                i, r.solids[i].instance, r.solids[i].bbox
            ));
        }
    }
    for (j, u) in used.iter().enumerate() {
        if !u {
            fails.push(format!(
                "our solid {j} (bbox {:?}) matches no reference solid",
                ours[j]
            ));
        }
    }
    of_ref
}

fn sample_edges(l: &RefLoop) -> (Vec<Segment>, Vec<Point>) {
    // Exact edges (lines, arcs) are sampled like our segments; polylines by their points and
    // chord midpoints (within SAMPLE_DEV of the curve).
    let mut exact = Vec::new();
    let mut pts = Vec::new();
    for e in &l.edges {
        match e {
            RefEdge::Sampled { points } => {
                for w in points.windows(2) {
                    pts.push(w[0]);
                    pts.push(w[0].midpoint(w[1]));
                }
                pts.extend(points.last());
            }
            _ => exact.extend(e.segments()),
        }
    }
    (exact, pts)
}

/// Full comparison of one solid's section on a clean grid layer.
fn compare_loops(ctx: &str, sec: &RefSection, ours: &[Contour], st: &mut Stats) {
    let refs: Vec<&RefLoop> = sec.loops.iter().filter(|l| l.closed).collect();
    if refs.len() != ours.len() {
        st.failures.push(format!(
            "{ctx}: {} contours, OCCT has {} closed loops (areas ours {:?}, OCCT {:?})",
            ours.len(),
            refs.len(),
            areas(ours),
            refs.iter()
                .map(|l| l.area.unwrap_or(0.0))
                .collect::<Vec<_>>()
        ));
    }
    // Greedy match by bounding box.
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, c) in ours.iter().enumerate() {
        let b = c.bbox();
        let ob = [b.min.x, b.min.y, b.max.x, b.max.y];
        for (j, l) in refs.iter().enumerate() {
            let cost = (0..4)
                .map(|k| (ob[k] - l.bbox[k]).abs())
                .fold(0.0, f64::max)
                + (c.area() - l.area.unwrap_or(0.0)).abs() * 1e-9;
            pairs.push((cost, i, j));
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut used_o, mut used_r) = (vec![false; ours.len()], vec![false; refs.len()]);
    // Extra area allowance of the solid's net area: the loops' fitted-curve allowances.
    let mut fit_allow = 0.0;
    for (cost, i, j) in pairs {
        if used_o[i] || used_r[j] {
            continue;
        }
        used_o[i] = true;
        used_r[j] = true;
        let (c, l) = (&ours[i], refs[j]);
        let lctx = format!(
            "{ctx} loop bbox [{:.4}, {:.4}, {:.4}, {:.4}]",
            l.bbox[0], l.bbox[1], l.bbox[2], l.bbox[3]
        );
        if cost > 1.0 {
            st.failures.push(format!(
                "{lctx}: nearest contour of ours is {cost:.3} mm off in bbox"
            ));
        }
        st.loops += 1;
        // Hausdorff, both ways.
        let ref_segs: Vec<Segment> = l.edges.iter().flat_map(|e| e.segments()).collect();
        let ref_idx = Index::new(ref_segs);
        let our_idx = Index::new(c.segments.clone());
        // OCCT's section edges may miss each other at a joint by up to its vertex tolerance (real
        // files: up to ~0.07 mm, see `max_joint_gap`): the reference is unknown within such a gap,
        // so within 2 gaps + 10 um of a joint the distance is counted less that gap.
        let joints: Vec<Joint> = joint_gaps(l);
        let slack = |p: Point| {
            joints
                .iter()
                .filter(|j| (p - j.mid).hypot() <= 2.0 * j.gap + 0.01)
                .map(|j| j.gap)
                .fold(0.0, f64::max)
        };
        let (d1, p1) = one_sided(&c.segments, &ref_idx, SPACING, 0.3 * HAUSDORFF, &slack);
        let (exact, pts) = sample_edges(l);
        let (d2a, p2a) = one_sided(&exact, &our_idx, SPACING, 0.3 * HAUSDORFF, &slack);
        let (d2b, p2b) = points_to(&pts, &our_idx, &slack);
        let (d2, p2) = if d2a >= d2b { (d2a, p2a) } else { (d2b, p2b) };
        let h = d1.max(d2);
        st.worst_h = st.worst_h.max(h);
        if exceeds(h, HAUSDORFF) {
            let (d, p, dir) = if d1 >= d2 {
                (d1, p1, "ours -> OCCT")
            } else {
                (d2, p2, "OCCT -> ours")
            };
            st.failures.push(format!(
                "{lctx}: Hausdorff {:.3} um > {:.3} um ({dir}, at ({:.5}, {:.5}))",
                d * 1e3,
                HAUSDORFF * 1e3,
                p.x,
                p.y
            ));
        }
        // Area and orientation.
        let ra = l.area.unwrap_or(0.0);
        let da = (c.area() - ra).abs();
        // Our fitted cubics are within TOL of the exact curve, not exact: the area between two
        // curves that stay within h of each other along a length L is at most h * L. The measured
        // two-sided distance h of this loop bounds it; loops of our lines and arcs get nothing.
        let cubic_len = cubic_length(c);
        // |ours - OCCT| <= |ours - true| + |true - OCCT|: our budget (1e-6 relative, plus the fit)
        // plus the reference's own uncertainty (area_tolerance: OCCT's two area computations
        // apart, and its loops' joint gaps), by the triangle inequality.
        // The stored areas are rounded to 1e-9 mm2 (REF_ROUNDING).
        let allow = 1e-6 * ra + l.area_tolerance + h * cubic_len + REF_ROUNDING;
        fit_allow += h * cubic_len;
        if ra > 0.0 {
            st.worst_area_rel = st.worst_area_rel.max(da / ra);
        }
        if exceeds(da, allow) {
            st.failures.push(format!(
                "{lctx}: area {:.9}, OCCT {:.9} (diff {:.3e} > {:.3e})",
                c.area(),
                ra,
                da,
                allow
            ));
        }
        // Length: exact for loops of lines and arcs; a fitted curve within TOL may be longer.
        let fitted = l.edges.iter().any(|e| matches!(e, RefEdge::Sampled { .. }));
        let dl = (c.length() - l.length).abs();
        // A fit within TOL may wiggle: its length is known to ~1e-3 relative of the fitted part.
        // OCCT's length is the sum of its edges: where two of them miss each other (see `joints`),
        // ours runs through a corner X of its own instead of their ends a and b: it differs by at
        // most |X - a| + |X - b| there (X's place itself is held by the Hausdorff check above),
        // and by at most twice the gap where no corner of ours is near (out and back).
        let gaps: f64 = joints.iter().map(|j| j.length_slack(&c.segments)).sum();
        let allow_l = 1e-6 * l.length
            + 1e-8 * l.edges.len() as f64
            + if fitted { 1e-3 * cubic_length(c) } else { 0.0 }
            + 2.0 * gaps;
        if exceeds(dl, allow_l) {
            st.failures.push(format!(
                "{lctx}: length {:.9}, OCCT {:.9} (diff {:.3e} > {:.3e})",
                c.length(),
                l.length,
                dl,
                allow_l
            ));
        }
        if (c.signed_area() > 0.0) != (l.depth % 2 == 0) {
            st.failures.push(format!(
                "{lctx}: oriented {} but it is {} (depth {})",
                if c.is_ccw() { "CCW" } else { "CW" },
                if l.depth % 2 == 0 {
                    "an outer boundary"
                } else {
                    "a hole"
                },
                l.depth
            ));
        }
        // Exact forms.
        for e in &l.edges {
            match e {
                RefEdge::Circle { center, radius, .. } => {
                    let arc = e.segments()[0];
                    for t in [0.25, 0.5, 0.75] {
                        let (si, _, _) = our_idx.nearest(arc.eval(t));
                        match &c.segments[si] {
                            Segment::Arc(a) if (a.center - *center).hypot() <= ARC_BOUND && (a.radius - radius).abs() <= ARC_BOUND => {}
                            Segment::Arc(a) => st.failures.push(format!(
                                "{lctx}: OCCT circle centre ({:.9}, {:.9}) r {:.9} is our arc centre ({:.9}, {:.9}) r {:.9} (off {:.2e}, {:.2e})",
                                center.x,
                                center.y,
                                radius,
                                a.center.x,
                                a.center.y,
                                a.radius,
                                (a.center - *center).hypot(),
                                (a.radius - radius).abs()
                            )),
                            s => st.failures.push(format!("{lctx}: OCCT circle centre ({:.6}, {:.6}) r {:.6} is a {} of ours", center.x, center.y, radius, s.kind())),
                        }
                    }
                }
                RefEdge::Line { from, to } => {
                    let (si, _, _) = our_idx.nearest(from.midpoint(*to));
                    if !matches!(c.segments[si], Segment::Line(_)) {
                        st.failures.push(format!(
                            "{lctx}: OCCT line ({:.6}, {:.6}) -> ({:.6}, {:.6}) is a {} of ours",
                            from.x,
                            from.y,
                            to.x,
                            to.y,
                            c.segments[si].kind()
                        ));
                    }
                }
                RefEdge::Sampled { .. } => {}
            }
        }
    }
    // Net area of the solid's section.
    let net: f64 = ours.iter().map(|c| c.signed_area()).sum();
    // Unmatched contours of ours (count mismatch, reported above) get the full TOL allowance.
    let unmatched_fit: f64 = ours
        .iter()
        .zip(&used_o)
        .filter(|(_, u)| !**u)
        .map(|(c, _)| cubic_length(c) * TOL)
        .sum();
    let allow = 1e-6 * sec.area.abs()
        + refs.iter().map(|l| l.area_tolerance).sum::<f64>()
        + fit_allow
        + unmatched_fit
        + REF_ROUNDING;
    if exceeds((net - sec.area).abs(), allow) {
        st.failures.push(format!(
            "{ctx}: net area {net:.9}, OCCT {:.9} (diff {:.3e} > {:.3e})",
            sec.area,
            (net - sec.area).abs(),
            allow
        ));
    }
}

/// Joints of a reference loop where consecutive edges (and the closure) miss each other by more
/// than the 1e-9 rounding: (midpoint, gap).
/// Where two consecutive OCCT edges of a loop miss each other: the first's end `a`, the next's
/// start `b`, their midpoint and distance.
struct Joint {
    a: Point,
    b: Point,
    mid: Point,
    gap: f64,
}

impl Joint {
    /// How much our contour's length may differ from OCCT's at this joint: our corner X nearest
    /// the joint (within 2 gaps + 10 um) takes the place of a and b, so |X - a| + |X - b|; twice
    /// the gap where the contour crosses the gap without a corner.
    fn length_slack(&self, ours: &[Segment]) -> f64 {
        let corner = ours
            .iter()
            .map(|s| s.start())
            .filter(|x| (*x - self.mid).hypot() <= 2.0 * self.gap + 0.01)
            .map(|x| (x - self.a).hypot() + (x - self.b).hypot())
            .fold(f64::INFINITY, f64::min);
        (2.0 * self.gap).max(if corner.is_finite() { corner } else { 0.0 })
    }
}

fn joint_gaps(l: &RefLoop) -> Vec<Joint> {
    let ends: Vec<(Point, Point)> = l
        .edges
        .iter()
        .map(|e| {
            let s = e.segments();
            (s[0].start(), s.last().unwrap().end())
        })
        .collect();
    let n = ends.len();
    (0..n)
        .filter_map(|i| {
            let (a, b) = (ends[i].1, ends[(i + 1) % n].0);
            let g = (a - b).hypot();
            (g > 1e-8).then_some(Joint {
                a,
                b,
                mid: a.midpoint(b),
                gap: g,
            })
        })
        .collect()
}

/// Length of the fitted (cubic) segments of a contour.
fn cubic_length(c: &Contour) -> f64 {
    c.segments
        .iter()
        .filter(|s| matches!(s, Segment::Cubic(_)))
        .map(|s| s.length())
        .sum()
}

fn areas(cs: &[Contour]) -> Vec<f64> {
    cs.iter()
        .map(|c| (c.signed_area() * 1e6).round() / 1e6)
        .collect()
}

/// Region comparison where OCCT's loops are not a clean answer.
fn compare_region(ctx: &str, layer: &RefLayer, sec: &RefSection, ours: &[Contour], st: &mut Stats) {
    st.region_checks += 1;
    let net: f64 = ours.iter().map(|c| c.signed_area()).sum();
    let loop_tol: f64 = sec.loops.iter().map(|l| l.area_tolerance).sum();
    // Fitted curves of ours are within TOL: their area is known to TOL * length.
    let fit: f64 = ours.iter().map(|c| cubic_length(c) * TOL).sum();
    let tol = |a: f64| (1e-6 * a.abs()).max(loop_tol).max(1e-9) + fit;
    let mut cands: Vec<(String, f64, f64)> =
        vec![("region".into(), sec.region_area, sec.region_area)];
    if sec.loops.iter().all(|l| l.closed) {
        cands.push(("loops".into(), sec.area, sec.area));
    }
    // OCCT's side values are 1e-6 mm off the plane, ours 2 Z_EPS = 2e-6 off, or Z_OFF = 2e-9 where
    // that cut has the same contours (slice::Z_OFF). The area there lies between the linear and
    // the square-root (a fillet tangent to the plane) extrapolation of the 1e-6 value from the
    // region at the plane: for 2e-6 between the 1e-6 value and twice its offset from the region.
    let off = nurbslice::slice::Z_OFF / 1e-6;
    for (name, side) in [("below", sec.area_below), ("above", sec.area_above)] {
        if let Some(a) = side {
            let r = sec.region_area;
            let ext = r + 2.0 * (a - r);
            cands.push((name.into(), a.min(ext), a.max(ext)));
            let (lin, root) = (r + off * (a - r), r + off.sqrt() * (a - r));
            cands.push((format!("{name} at Z_OFF"), lin.min(root), lin.max(root)));
        }
    }
    let ok = cands
        .iter()
        .any(|(_, lo, hi)| net >= lo - tol(*lo) && net <= hi + tol(*hi));
    if !ok {
        let list: Vec<String> = cands
            .iter()
            .map(|(n, lo, hi)| {
                if lo == hi {
                    format!("{n} {lo:.6}")
                } else {
                    format!("{n} {lo:.6}..{hi:.6}")
                }
            })
            .collect();
        st.failures.push(format!(
            "{ctx} ({} layer): net area {net:.6} matches none of OCCT's {}",
            layer.kind,
            list.join(", ")
        ));
    }
}

struct ModelRow {
    stem: String,
    solids: usize,
    prep_ms: f64,
    ms: f64,
    stats: Stats,
}

fn check_model(path: &Path) -> ModelRow {
    let t0 = Instant::now();
    let r = reference::load(path);
    let model = nurbslice::step::load(&root().join(&r.model));
    check_loaded(r, model, t0)
}

/// One model, loaded (from the reference's file or otherwise), against its reference.
fn check_loaded(
    r: Reference,
    model: Result<nurbslice::brep::model::Model, nurbslice::step::LoadError>,
    t0: Instant,
) -> ModelRow {
    let mut st = Stats::default();
    let model = match model {
        Ok(m) => m,
        Err(e) => {
            st.failures.push(format!("{}: load failed: {e}", r.stem));
            return ModelRow {
                stem: r.stem,
                solids: 0,
                prep_ms: 0.0,
                ms: t0.elapsed().as_secs_f64() * 1e3,
                stats: st,
            };
        }
    };
    let slicer = Slicer::new(&model);
    let prep_ms = t0.elapsed().as_secs_f64() * 1e3;
    for s in r.solids.iter().filter(|s| s.kind == "shell") {
        // A free shell is not a solid: the loader must say that it left it out.
        if !model.warnings.iter().any(|w| w.contains("OPEN_SHELL")) {
            st.failures.push(format!("{}: reference solid {} is a free shell and the loader reports no ignored OPEN_SHELL", r.stem, s.index));
        }
    }
    let (z0, z1) = slicer.z_range();
    if exceeds((z0 - r.zmin).abs(), 1e-6) || exceeds((z1 - r.zmax).abs(), 1e-6) {
        st.failures.push(format!(
            "{}: z range {z0:.9}..{z1:.9}, OCCT {:.9}..{:.9}",
            r.stem, r.zmin, r.zmax
        ));
    }
    let bbs: Vec<[f64; 6]> = slicer.solids.iter().map(solid_bbox).collect();
    let faces: Vec<usize> = slicer.solids.iter().map(|s| s.solid.face_count()).collect();
    let of_ref = match_solids(&r, &bbs, &faces, &mut st.failures);
    let ours_of: Vec<Option<usize>> = {
        let mut v = vec![None; slicer.solids.len()];
        for (i, j) in of_ref.iter().enumerate() {
            if let Some(j) = j {
                v[*j] = Some(i);
            }
        }
        v
    };
    let opts = SliceOptions { tolerance: TOL };
    let per_layer: Vec<Stats> = r
        .layers
        .par_iter()
        .map(|layer| {
            let mut st = Stats { layers: 1, ..Default::default() };
            let z = layer.z;
            let mut ours: Vec<Vec<Contour>> = vec![Vec::new(); slicer.solids.len()];
            for (j, ps) in slicer.solids.iter().enumerate() {
                match ps.section(z, &opts) {
                    Ok(c) => {
                        for (k, cc) in c.iter().enumerate() {
                            if !cc.is_closed() {
                                st.failures.push(format!("{} z={z}: solid #{} contour {k} is not closed (gap {:.3e})", r.stem, ps.solid.id, cc.max_gap()));
                            }
                        }
                        ours[j] = c;
                    }
                    Err(e) => st.failures.push(format!("{} z={z}: {e}", r.stem)),
                }
            }
            for sec in &layer.sections {
                let rs = &r.solids[sec.solid];
                if rs.kind != "solid" {
                    continue; // free shell: reported above
                }
                let Some(j) = of_ref[sec.solid] else { continue }; // reported by match_solids
                let ctx = format!("{} z={} solid {} (#{})", r.stem, z, sec.solid, slicer.solids[j].solid.id);
                if let Some(e) = &sec.error {
                    st.failures.push(format!("{ctx}: OCCT failed here ({e}); nothing to compare"));
                    continue;
                }
                let clean = layer.kind == "grid" && sec.consistent && sec.max_node_degree <= 2 && sec.loops.iter().all(|l| l.closed);
                if clean {
                    compare_loops(&ctx, sec, &ours[j], &mut st);
                } else {
                    compare_region(&ctx, layer, sec, &ours[j], &mut st);
                }
            }
            // Sections of ours where OCCT has none.
            for (j, c) in ours.iter().enumerate() {
                let has_ref = ours_of[j].is_some_and(|i| layer.sections.iter().any(|s| s.solid == i));
                let a: f64 = c.iter().map(|c| c.signed_area()).sum();
                if !has_ref && !c.is_empty() && a.abs() > 1e-9 {
                    st.failures.push(format!("{} z={z}: our solid #{} has {} contours (area {a:.6}) where OCCT has no section", r.stem, slicer.solids[j].solid.id, c.len()));
                }
            }
            st
        })
        .collect();
    for s in per_layer {
        st.merge(s);
    }
    ModelRow {
        stem: r.stem,
        solids: slicer.solids.len(),
        prep_ms,
        ms: t0.elapsed().as_secs_f64() * 1e3,
        stats: st,
    }
}

#[test]
fn reference_sections() {
    let paths = references();
    assert!(
        paths.len() >= 33,
        "expected a reference for every fixture and real model, found {}",
        paths.len()
    );
    // Every model has a reference.
    for dir in ["models/fixtures", "models/real", "models/stress"] {
        for e in std::fs::read_dir(root().join(dir)).unwrap() {
            let p = e.unwrap().path();
            let ext = p
                .extension()
                .map(|e| e.to_string_lossy().to_lowercase())
                .unwrap_or_default();
            if ext == "step" || ext == "stp" {
                let stem = p.file_stem().unwrap().to_string_lossy().to_string();
                assert!(
                    paths
                        .iter()
                        .any(|r| r.file_stem().unwrap().to_string_lossy() == stem),
                    "no reference for {}",
                    p.display()
                );
            }
        }
    }
    // KERNEL_ONLY=stem1,stem2 restricts the run (for debugging; the full run checks everything).
    let only = std::env::var("KERNEL_ONLY").ok();
    let paths: Vec<PathBuf> = paths
        .into_iter()
        .filter(|p| {
            only.as_deref().is_none_or(|o| {
                o.split(',')
                    .any(|s| p.file_stem().unwrap().to_string_lossy() == s)
            })
        })
        .collect();
    let fails = check_models(&paths);
    let (fails, known, fixed) = split_known(fails, KNOWN_REFERENCE_FAILURES);
    report_known("reference_sections", &known);
    let fails: Vec<String> = fails.into_iter().chain(fixed).collect();
    if !fails.is_empty() {
        for f in fails.iter().take(200) {
            println!("FAIL {f}");
        }
        panic!(
            "{} mismatches against OCCT (first: {})",
            fails.len(),
            fails[0]
        );
    }
}

/// The references in `KERNEL_REFERENCE_DIR` (made by scripts/stress_kernel.sh from random cadquery
/// solids; the model paths inside are relative to the repository), checked like the stored ones.
/// A tool, not a suite test: the models are generated, not shipped.
#[test]
#[ignore]
fn stress_references() {
    let dir = std::env::var("KERNEL_REFERENCE_DIR")
        .expect("KERNEL_REFERENCE_DIR: a directory of reference JSON (scripts/stress_kernel.sh)");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{dir}: {e}"))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    paths.sort();
    assert!(!paths.is_empty(), "{dir}: no reference JSON");
    let fails = check_models(&paths);
    for f in &fails {
        println!("FAIL {f}");
    }
    assert!(
        fails.is_empty(),
        "{} mismatches against OCCT in {} models",
        fails.len(),
        paths.len()
    );
}

/// Check every reference in `paths` (in parallel), print the per-model table, return the failures.
fn check_models(paths: &[PathBuf]) -> Vec<String> {
    let rows: Vec<ModelRow> = paths
        .par_iter()
        .map(|p| {
            let row = check_model(p);
            eprintln!(
                "  {} done: {:.0} ms, {} failures",
                row.stem,
                row.ms,
                row.stats.failures.len()
            );
            row
        })
        .collect();
    let mut out = String::new();
    writeln!(
        out,
        "{:<48} {:>6} {:>6} {:>6} {:>6} {:>10} {:>12} {:>9} {:>9} {:>6}",
        "model",
        "solids",
        "layers",
        "loops",
        "region",
        "worst H um",
        "worst dA rel",
        "prep ms",
        "total ms",
        "fails"
    )
    .unwrap();
    let mut fails = Vec::new();
    for row in &rows {
        let s = &row.stats;
        writeln!(
            out,
            "{:<48} {:>6} {:>6} {:>6} {:>6} {:>10.4} {:>12.3e} {:>9.0} {:>9.0} {:>6}",
            row.stem,
            row.solids,
            s.layers,
            s.loops,
            s.region_checks,
            s.worst_h * 1e3,
            s.worst_area_rel,
            row.prep_ms,
            row.ms,
            s.failures.len()
        )
        .unwrap();
        fails.extend(s.failures.iter().cloned());
    }
    println!("{out}");
    fails
}

/// Known failures, each with its cause: (model stem or file name, z as the failure prints it).
/// They are not passes: every run prints them as KNOWN FAIL, and a listed layer that stops
/// failing fails the test (so the list is kept exact); any other failure fails the test.
const KNOWN_REFERENCE_FAILURES: &[(&str, &str, &str)] = &[];

const KNOWN_LAYER_FAILURES: &[(&str, &str, &str)] = &[];

/// Print the known failures and keep them in target/tmp/known_failures_<test>.txt, which
/// scripts/test.sh shows at the end of every run (cargo hides a passing test's output).
fn report_known(test: &str, known: &[String]) {
    for f in known {
        println!("KNOWN FAIL {f}");
    }
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("known_failures_{test}.txt"));
    let _ = std::fs::write(
        path,
        known
            .iter()
            .map(|f| format!("KNOWN FAIL {f}\n"))
            .collect::<String>(),
    );
}

/// Split `fails` into (unexpected failures, known ones, listed entries that no longer fail).
fn split_known(
    fails: Vec<String>,
    known: &[(&str, &str, &str)],
) -> (Vec<String>, Vec<String>, Vec<String>) {
    let key = |f: &str, k: &(&str, &str, &str)| {
        let p = format!("{} z={}", k.0, k.1);
        f.starts_with(&p) && f[p.len()..].starts_with([' ', ':'])
    };
    let (mut unexpected, mut seen) = (Vec::new(), Vec::new());
    for f in fails {
        match known.iter().find(|k| key(&f, k)) {
            Some(k) => seen.push(format!("{f}  [known: {}]", k.2)),
            None => unexpected.push(f),
        }
    }
    let fixed = known
        .iter()
        .filter(|k| !seen.iter().any(|f| key(f, k)))
        .map(|k| {
            format!(
                "{} z={} no longer fails: remove it from the known failures",
                k.0, k.1
            )
        })
        .collect();
    (unexpected, seen, fixed)
}

fn layer_result(
    name: &str,
    z: f64,
    r: Result<Vec<nurbslice::slice::SolidSection>, nurbslice::slice::SliceError>,
) -> Option<String> {
    match r {
        Err(e) => Some(format!("{name} z={z}: {e}")),
        Ok(secs) => {
            let open: Vec<String> = secs
                .iter()
                .flat_map(|s| {
                    s.contours
                        .iter()
                        .filter(|c| !c.is_closed())
                        .map(move |c| format!("solid #{} gap {:.3e}", s.solid, c.max_gap()))
                })
                .collect();
            if open.is_empty() {
                None
            } else {
                Some(format!(
                    "{name} z={z}: {} contours not closed: {}",
                    open.len(),
                    open.join(", ")
                ))
            }
        }
    }
}

#[test]
fn real_files_every_layer() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join("models/real"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("step") || e.eq_ignore_ascii_case("stp"))
        })
        .collect();
    files.sort();
    assert_eq!(files.len(), 18, "models/real should hold 18 STEP files");
    let opts = SliceOptions { tolerance: TOL };
    let mut out = String::new();
    let mut fails: Vec<String> = Vec::new();
    writeln!(
        out,
        "{:<48} {:>7} {:>7} {:>9} {:>9}",
        "file", "layers", "failed", "prep ms", "slice ms"
    )
    .unwrap();
    // Seconds of slicing per file before its remaining layers count as failures.
    let budget: f64 = std::env::var("KERNEL_LAYER_BUDGET_S")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(240.0);
    let mut shown: Vec<String> = Vec::new();
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        let t0 = Instant::now();
        let model = match nurbslice::step::load(f) {
            Ok(m) => m,
            Err(e) => {
                fails.push(format!("{name}: load failed: {e}"));
                shown.push(fails.last().unwrap().clone());
                continue;
            }
        };
        let slicer = Slicer::new(&model);
        let prep = t0.elapsed().as_secs_f64() * 1e3;
        let (z0, z1) = slicer.z_range();
        let n = ((z1 - z0) / 0.15).floor() as usize + 1;
        let zs: Vec<f64> = (0..n)
            .map(|k| z0 + 0.15 * (k as f64 + 0.5))
            .filter(|z| *z < z1)
            .collect();
        let t1 = Instant::now();
        let bad: Vec<String> = zs
            .par_iter()
            .filter_map(|&z| {
                // A file slower than its budget fails on the layers it did not reach (CI time).
                if t1.elapsed().as_secs_f64() > budget {
                    return Some(format!("{name} z={z}: not sliced: the file exceeded its {budget:.0} s budget (KERNEL_LAYER_BUDGET_S)"));
                }
                layer_result(&name, z, slicer.section(z, &opts))
            })
            .collect();
        writeln!(
            out,
            "{:<48} {:>7} {:>7} {:>9.0} {:>9.0}",
            name,
            zs.len(),
            bad.len(),
            prep,
            t1.elapsed().as_secs_f64() * 1e3
        )
        .unwrap();
        // Per file: the first failing layers in full, the budget overrun as one line.
        let (late, errs): (Vec<String>, Vec<String>) =
            bad.iter().cloned().partition(|m| m.contains("not sliced:"));
        for m in errs.iter().take(12) {
            shown.push(m.clone());
        }
        if errs.len() > 12 {
            shown.push(format!(
                "{name}: ... and {} more failing layers",
                errs.len() - 12
            ));
        }
        if !late.is_empty() {
            shown.push(format!("{name}: {} layers not sliced: the file exceeded its {budget:.0} s budget (KERNEL_LAYER_BUDGET_S)", late.len()));
        }
        fails.extend(bad);
    }
    println!("{out}");
    let (fails, known, fixed) = split_known(fails, KNOWN_LAYER_FAILURES);
    report_known("real_files_every_layer", &known);
    let fails: Vec<String> = fails.into_iter().chain(fixed).collect();
    if !fails.is_empty() {
        for f in shown
            .iter()
            .filter(|f| !known.iter().any(|k| k.starts_with(f.as_str())))
        {
            println!("FAIL {f}");
        }
        for f in fails.iter().filter(|f| f.contains("no longer fails")) {
            println!("FAIL {f}");
        }
        panic!("{} failing layers (first: {})", fails.len(), fails[0]);
    }
}

/// The sweep fixture's one face is a B-spline closed in u (not flagged periodic): sections near
/// the top cross its seam, where the tracer must go on from the other side. Every layer there is
/// one closed contour, and the area changes smoothly between neighbours.
/// The tilted ogive (models/fixtures/ogive_tilted.step, a SURFACE_OF_REVOLUTION of a circular
/// arc whose centre lies 4 mm across its axis, radius 10) written as the spindle torus it is, a
/// DEGENERATE_TOROIDAL_SURFACE with select_outer .F. as Onshape writes such a nose, must cut like
/// the revolution: OCCT's sections of that are the reference. The lemon's parametrization turns
/// the face (its Su x Sv points inward), so an unturned face comes out as a hole; tilted, its
/// sections are traced, and the dome rises 0.06 mm above its tip, where the tip's pole bounds the
/// face in (u, v). (OCCT itself reads the tilted degenerate torus with nothing above the tip.)
/// A model's row matches OCCT's sections: no failures, at least 8 loops compared.
fn assert_like_occt(row: &ModelRow) {
    for f in &row.stats.failures {
        println!("FAIL {f}");
    }
    assert!(
        row.stats.failures.is_empty(),
        "{} mismatches",
        row.stats.failures.len()
    );
    assert!(row.stats.loops >= 8, "{} loops compared", row.stats.loops);
}

#[test]
fn a_tilted_lemon_torus_cuts_like_the_revolution_it_is() {
    let t0 = Instant::now();
    let r = reference::load(&root().join("kernel-tests/reference/ogive_tilted.json"));
    let text = std::fs::read_to_string(root().join("models/fixtures/ogive_tilted.step")).unwrap();
    // `#S = SURFACE_OF_REVOLUTION('',#C,#A);` with `#A = AXIS1_PLACEMENT('',#P,#D);`
    let line = |pat: &str| {
        text.lines()
            .find(|l| l.contains(pat))
            .unwrap_or_else(|| panic!("no {pat}"))
            .to_string()
    };
    let rev = line("SURFACE_OF_REVOLUTION(");
    let refs = |l: &str| -> Vec<String> {
        l.split(['(', ',', ')'])
            .skip(1)
            .filter(|t| t.starts_with('#'))
            .map(str::to_string)
            .collect()
    };
    let (s, a) = (
        rev.split(' ').next().unwrap().to_string(),
        refs(&rev)[1].clone(),
    );
    let ax = refs(&line(&format!("{a} = AXIS1_PLACEMENT(")));
    let lemon = text
        .replace(
            &rev,
            &format!("{s} = DEGENERATE_TOROIDAL_SURFACE('',#900001,4.,10.,.F.);"),
        )
        .replace(
            "ENDSEC;\nEND-ISO",
            &format!(
                "#900001 = AXIS2_PLACEMENT_3D('',{},{},#900002);\n#900002 = DIRECTION('',(1.,0.,0.));\nENDSEC;\nEND-ISO",
                ax[0], ax[1]
            ),
        );
    assert!(lemon.contains("DEGENERATE_TOROIDAL_SURFACE") && lemon.contains("#900002 ="));
    let model = nurbslice::step::load_str(&lemon, "ogive_tilted (lemon)");
    if let Ok(m) = &model {
        let faces: Vec<&str> = m
            .parts
            .iter()
            .flat_map(|p| &p.solids)
            .flat_map(|s| s.faces())
            .map(|f| f.surface.kind())
            .collect();
        assert_eq!(
            faces.iter().filter(|k| **k == "torus").count(),
            1,
            "{faces:?}"
        );
    }
    let row = check_loaded(r, model, t0);
    assert_like_occt(&row);
}

/// The tilted cylinder fixture with its top circle split at 0, 0.5 and pi rad into three arcs,
/// the first written from its end vertex to its start with the same sense (read as written, the
/// arc from 0.5 rad the long way round to 0, over the other two): a FreeCAD gear (OCCT 7.5)
/// wrote a set-screw hole's end so, and every layer through the hole had open section chains.
/// The loader turns the arc the other way round, says so, and the cylinder cuts as OCCT cuts
/// the fixture (read as written, its top cap's layers fail).
/// The cylinder fixture with its top vertex (#23, used by the top circle and the seam line)
/// written 1e-4 mm from the circle's centre towards where it belongs, 10 mm off both curves,
/// as a Fusion 360 export wrote a circle's vertex. The curves' ends still meet round each loop,
/// so the vertex is the slip: the part loads (it was an error) and cuts as OCCT cuts the
/// fixture. Moved 2 mm up instead, the seam line's end leaves the circle's: an error naming
/// the edge.
#[test]
fn a_vertex_far_off_curves_whose_ends_meet_is_the_writers_slip() {
    let t0 = Instant::now();
    let r = reference::load(&root().join("kernel-tests/reference/cylinder.json"));
    let text = std::fs::read_to_string(root().join("models/fixtures/cylinder.step")).unwrap();
    let from = "#23 = CARTESIAN_POINT('',(10.,-2.449293598295E-15,25.));";
    assert!(text.contains(from));
    let slipped = text.replace(from, "#23 = CARTESIAN_POINT('',(1.E-04,0.,25.));");
    let model = nurbslice::step::load_str(&slipped, "cylinder (vertex at the centre)");
    if let Ok(m) = &model {
        assert!(
            m.warnings.iter().any(|w| w.contains("off their curve")),
            "{:?}",
            m.warnings
        );
    }
    let row = check_loaded(r, model, t0);
    assert_like_occt(&row);
    let lifted = text.replace(from, "#23 = CARTESIAN_POINT('',(10.,0.,27.));");
    let err = match nurbslice::step::load_str(&lifted, "cylinder (vertex lifted)") {
        Ok(_) => panic!("a vertex whose curves' ends do not meet is an error"),
        Err(e) => e.to_string(),
    };
    assert!(
        err.contains("the edge and its geometry disagree")
            && (err.contains("#21") || err.contains("#55")),
        "{err}"
    );
}

#[test]
fn an_arc_written_the_long_way_round_over_its_loop_is_turned() {
    let t0 = Instant::now();
    let r = reference::load(&root().join("kernel-tests/reference/tilted_cylinder.json"));
    let text =
        std::fs::read_to_string(root().join("models/fixtures/tilted_cylinder.step")).unwrap();
    let edits = [
        (
            "#19 = EDGE_LOOP('',(#20,#54,#77,#104));",
            "#19 = EDGE_LOOP('',(#20,#958,#953,#54,#77,#104));",
        ),
        (
            "#20 = ORIENTED_EDGE('',*,*,#21,.F.);",
            "#20 = ORIENTED_EDGE('',*,*,#957,.F.);\n#958 = ORIENTED_EDGE('',*,*,#952,.F.);\n\
             #953 = ORIENTED_EDGE('',*,*,#21,.T.);",
        ),
        (
            "#21 = EDGE_CURVE('',#22,#22,#24,.T.);",
            "#21 = EDGE_CURVE('',#950,#22,#24,.T.);\n#952 = EDGE_CURVE('',#950,#955,#24,.T.);\n\
             #957 = EDGE_CURVE('',#955,#22,#24,.T.);\n#950 = VERTEX_POINT('',#951);\n\
             #951 = CARTESIAN_POINT('',(-3.835404308834,-8.919929659881,29.491092361094));\n\
             #955 = VERTEX_POINT('',#956);\n#956 = CARTESIAN_POINT('',(0.,-21.928203230272,21.980762113533));",
        ),
        (
            "#107 = EDGE_LOOP('',(#108));",
            "#107 = EDGE_LOOP('',(#108,#954,#959));",
        ),
        (
            "#108 = ORIENTED_EDGE('',*,*,#21,.T.);",
            "#108 = ORIENTED_EDGE('',*,*,#21,.F.);\n#954 = ORIENTED_EDGE('',*,*,#952,.T.);\n\
             #959 = ORIENTED_EDGE('',*,*,#957,.T.);",
        ),
    ];
    let mut split = text.clone();
    for (from, to) in edits {
        assert!(split.contains(from), "no {from}");
        split = split.replace(from, to);
    }
    let model = nurbslice::step::load_str(&split, "tilted_cylinder (arcs)");
    if let Ok(m) = &model {
        assert!(
            m.warnings
                .iter()
                .any(|w| w.contains("#21") && w.contains("other way round")),
            "{:?}",
            m.warnings
        );
    }
    let row = check_loaded(r, model, t0);
    assert_like_occt(&row);
}

/// The fillets_chamfers fixture with the vertices of one bottom fillet's end arc (#229, a
/// quarter circle of radius 1 from z = 1 down to the bottom) swapped: read as written, the arc
/// runs three quarters of the circle the other way, against both loops that use it, and the
/// layer at z = 0.975 crosses it on the wrong side. A FreeCAD encoder (OCCT 7.5) wrote its
/// pins' bends so, and its layers through them had open chains. The loader takes the arc from
/// its end vertex to its start, says so, and the part cuts as OCCT cuts the fixture.
#[test]
fn an_arc_whose_vertices_run_against_its_loops_is_turned() {
    let t0 = Instant::now();
    let r = reference::load(&root().join("kernel-tests/reference/fillets_chamfers.json"));
    let text =
        std::fs::read_to_string(root().join("models/fixtures/fillets_chamfers.step")).unwrap();
    let edge = "#229 = EDGE_CURVE('',#22,#230,#232,.T.);";
    assert!(text.contains(edge));
    let swapped = text.replace(edge, "#229 = EDGE_CURVE('',#230,#22,#232,.T.);");
    let model = nurbslice::step::load_str(&swapped, "fillets_chamfers (swapped)");
    if let Ok(m) = &model {
        assert!(
            m.warnings
                .iter()
                .any(|w| w.contains("#229") && w.contains("other way round")),
            "{:?}",
            m.warnings
        );
    }
    let row = check_loaded(r, model, t0);
    assert_like_occt(&row);
}

/// The loft fixture with one of its B-spline sides' normal turned (same sense .F. for .T.): a
/// mirrored SolidWorks keyboard case wrote B-spline walls so, and two of its four solids failed
/// with open section chains at nearly every layer. Its loops, used the other way by its
/// neighbours, are right, so the normal is turned back, and the loft cuts as OCCT cuts it.
#[test]
fn a_b_spline_face_whose_normal_is_turned_is_turned_back() {
    let t0 = Instant::now();
    let r = reference::load(&root().join("kernel-tests/reference/loft.json"));
    let text = std::fs::read_to_string(root().join("models/fixtures/loft.step")).unwrap();
    let face = "#173 = ADVANCED_FACE('',(#174),#87,.T.);";
    assert!(text.contains(face));
    let turned = text.replace(face, "#173 = ADVANCED_FACE('',(#174),#87,.F.);");
    let row = check_loaded(r, nurbslice::step::load_str(&turned, "loft (turned)"), t0);
    assert_like_occt(&row);
}

#[test]
fn sweep_sections_cross_the_seam_of_a_closed_b_spline() {
    let model = nurbslice::step::load(&root().join("models/fixtures/sweep.step")).unwrap();
    let slicer = Slicer::new(&model);
    let opts = SliceOptions { tolerance: TOL };
    let mut last: Option<f64> = None;
    for k in 0..=20 {
        let z = 25.875 + 0.075 * k as f64;
        let c = slicer.solids[0]
            .section(z, &opts)
            .unwrap_or_else(|e| panic!("z = {z}: {e}"));
        assert_eq!(c.len(), 1, "z = {z}");
        let a = c[0].signed_area().abs();
        if let Some(b) = last {
            assert!((a - b).abs() < 0.05 * b, "z = {z}: area {a} after {b}");
        }
        last = Some(a);
    }
}

/// A layer exactly on fillets_chamfers' horizontal face at z = 15, which a fillet is tangent to:
/// the section is that face's outline (OCCT's region at the plane), not the fillet's level curve
/// 2 um below it (slice::Z_EPS), which lay 0.17 mm2 outside it (a mean 1.4 um over the outline).
/// Cut Z_OFF = 2 nm off, the fillet's curve lies within sqrt(2 r 2 nm) of the outline: the mean
/// offset (area over outline length) must be under 0.1 um.
#[test]
fn a_layer_on_a_face_a_fillet_is_tangent_to_is_the_face_outline() {
    let r = reference::load(&root().join("kernel-tests/reference/fillets_chamfers.json"));
    let layer = r
        .layers
        .iter()
        .find(|l| l.kind == "face" && (l.z - 15.0).abs() < 1e-9)
        .expect("the reference's face layer at z = 15");
    let sec = &layer.sections[0];
    let model = nurbslice::step::load(&root().join(&r.model)).unwrap();
    let slicer = Slicer::new(&model);
    let c = slicer.solids[0]
        .section(layer.z, &SliceOptions { tolerance: TOL })
        .unwrap();
    let net: f64 = c.iter().map(|c| c.signed_area()).sum();
    let length: f64 = c.iter().map(|c| c.length()).sum();
    let mean = (net - sec.region_area) / length;
    assert!(
        mean.abs() < 1e-4,
        "net area {net:.6}, OCCT's region {:.6}: mean offset {:.3} um over {length:.3} mm",
        sec.region_area,
        mean * 1e3
    );
}
