//! Gap fill: a single centred line along strips too narrow for the next wall.
//!
//! The strips are found on the area left inside the walls printed so far (an exact offset of
//! the region): every boundary point, sampled at [`SAMPLE_FRACTION`] of the line width, casts
//! a ray along its inward normal; the first boundary hit at distance h, with the far side
//! facing back, marks a strip of width h whose centre is the ray's midpoint. Points are kept
//! where min_width <= h < line width, the midpoint is centred (no other boundary nearer than
//! [`CENTRED`] * h) and the next wall does not cover it. Runs of kept points along a contour
//! form the gap-fill lines (each strip is taken once, from the side that comes first in contour
//! order); they are simplified within [`SIMPLIFY_TOL`] and printed with their median width.
//! On strips between two parallel or concentric boundaries (the common case between offset
//! curves) the midpoints are exactly on the medial axis.

use super::grid::Grid;
use crate::geom2d::{BBox, Contour, Point, Segment, Vec2, line_hits};

/// Boundary sample spacing, as a fraction of the line width.
pub const SAMPLE_FRACTION: f64 = 0.25;
/// A strip's midpoint must be at least this fraction of the strip width from every boundary.
pub const CENTRED: f64 = 0.4;
/// Gap-fill polylines are simplified within this (mm).
pub const SIMPLIFY_TOL: f64 = 0.005;

struct Sample {
    m: Point,
    h: f64,
    ok: bool,
}

/// Gap-fill lines (segments, width) inside `area` where the next wall (`next_wall`, centre
/// lines) does not reach. `w` is the line width; strips narrower than `min_w` mm are left.
pub(crate) fn gap_fill(
    area: &[Contour],
    next_wall: &[Contour],
    w: f64,
    min_w: f64,
) -> Vec<(Vec<Segment>, f64)> {
    let flat: Vec<(usize, usize, &Segment)> = area
        .iter()
        .enumerate()
        .flat_map(|(ci, c)| {
            c.segments
                .iter()
                .enumerate()
                .map(move |(si, s)| (ci, si, s))
        })
        .collect();
    if flat.is_empty() {
        return Vec::new();
    }
    let grid = Grid::new(&flat.iter().map(|f| f.2.bbox()).collect::<Vec<_>>(), 0.0, w);
    let wall_segs: Vec<&Segment> = next_wall.iter().flat_map(|c| c.segments.iter()).collect();
    let wall_grid = Grid::new(
        &wall_segs.iter().map(|s| s.bbox()).collect::<Vec<_>>(),
        0.0,
        w,
    );
    let step = w * SAMPLE_FRACTION;
    let mut cand = Vec::new();
    let mut hits = Vec::new();
    let mut out = Vec::new();
    for (ci, c) in area.iter().enumerate() {
        let mut samples: Vec<Sample> = Vec::new();
        for (si, s) in c.segments.iter().enumerate() {
            let n = ((s.length() / step).ceil() as usize).max(1);
            for k in 0..n {
                let t = (k as f64 + 0.5) / n as f64;
                let p = s.eval(t);
                let tan = s.tangent(t);
                let nin = Vec2::new(-tan.y, tan.x);
                let q = p + nin * w;
                let mut bb = BBox::EMPTY;
                bb.add(p);
                bb.add(q);
                cand.clear();
                grid.query(&bb, &mut cand);
                let mut best: Option<(f64, usize, f64)> = None;
                for &fi in &cand {
                    let (_, _, g) = flat[fi as usize];
                    hits.clear();
                    line_hits(p, q, g, &mut hits);
                    for hh in &hits {
                        if hh.s > 1e-6 && hh.s <= 1.0 && best.is_none_or(|b| hh.s < b.0) {
                            best = Some((hh.s, fi as usize, hh.t));
                        }
                    }
                }
                let mut smp = Sample {
                    m: p,
                    h: 0.0,
                    ok: false,
                };
                if let Some((sh, fi, th)) = best {
                    let h = sh * w;
                    let (cj, sj, g) = flat[fi];
                    let th_tan = g.tangent(th);
                    let facing = Vec2::new(-th_tan.y, th_tan.x).dot(nin) < -0.5;
                    let owner = (ci, si as f64 + t) < (cj, sj as f64 + th);
                    if h >= min_w && h < w && facing && owner {
                        let m = p + nin * (0.5 * h);
                        let centred =
                            nearest_dist(&flat, &grid, m, 0.5 * h, &mut cand) >= CENTRED * h;
                        let covered = !wall_segs.is_empty()
                            && nearest_dist_segs(&wall_segs, &wall_grid, m, 0.5 * w, &mut cand)
                                < 0.5 * w;
                        smp = Sample {
                            m,
                            h,
                            ok: centred && !covered,
                        };
                    }
                }
                samples.push(smp);
            }
        }
        chains(&samples, step, w, &mut out);
    }
    out
}

fn nearest_dist(
    flat: &[(usize, usize, &Segment)],
    grid: &Grid,
    p: Point,
    r: f64,
    cand: &mut Vec<u32>,
) -> f64 {
    cand.clear();
    grid.query(&BBox { min: p, max: p }.inflate(r), cand);
    cand.iter()
        .map(|&i| flat[i as usize].2.distance(p))
        .fold(f64::INFINITY, f64::min)
}

fn nearest_dist_segs(segs: &[&Segment], grid: &Grid, p: Point, r: f64, cand: &mut Vec<u32>) -> f64 {
    cand.clear();
    grid.query(&BBox { min: p, max: p }.inflate(r), cand);
    cand.iter()
        .map(|&i| segs[i as usize].distance(p))
        .fold(f64::INFINITY, f64::min)
}

/// Runs of kept samples as simplified polylines with their median width.
fn chains(samples: &[Sample], step: f64, w: f64, out: &mut Vec<(Vec<Segment>, f64)>) {
    let n = samples.len();
    if n == 0 {
        return;
    }
    let linked = |i: usize, j: usize| {
        samples[i].ok && samples[j].ok && (samples[i].m - samples[j].m).hypot() < 3.0 * step
    };
    let all = (0..n).all(|i| linked(i, (i + 1) % n));
    let mut runs: Vec<(Vec<usize>, bool)> = Vec::new();
    if all {
        runs.push(((0..n).collect(), true));
    } else {
        // Start after a break so that runs do not wrap.
        let start = (0..n).find(|&i| !linked((i + n - 1) % n, i)).unwrap_or(0);
        let mut cur: Vec<usize> = Vec::new();
        for k in 0..n {
            let i = (start + k) % n;
            if !samples[i].ok {
                if cur.len() > 1 {
                    runs.push((std::mem::take(&mut cur), false));
                }
                cur.clear();
                continue;
            }
            if let Some(&last) = cur.last()
                && !linked(last, i)
            {
                if cur.len() > 1 {
                    runs.push((std::mem::take(&mut cur), false));
                }
                cur.clear();
            }
            cur.push(i);
        }
        if cur.len() > 1 {
            runs.push((cur, false));
        }
    }
    for (idx, closed) in runs {
        let mut pts: Vec<Point> = idx.iter().map(|&i| samples[i].m).collect();
        if closed {
            pts.push(pts[0]);
        }
        let len: f64 = pts.windows(2).map(|p| (p[1] - p[0]).hypot()).sum();
        if len < w {
            continue;
        }
        let mut hs: Vec<f64> = idx.iter().map(|&i| samples[i].h).collect();
        hs.sort_by(f64::total_cmp);
        let width = hs[hs.len() / 2];
        let simp = simplify(&pts, SIMPLIFY_TOL);
        let segs: Vec<Segment> = simp.windows(2).map(|p| Segment::line(p[0], p[1])).collect();
        if !segs.is_empty() {
            out.push((segs, width));
        }
    }
}

/// Douglas-Peucker simplification within `tol`.
fn simplify(pts: &[Point], tol: f64) -> Vec<Point> {
    if pts.len() <= 2 {
        return pts.to_vec();
    }
    let mut keep = vec![false; pts.len()];
    keep[0] = true;
    keep[pts.len() - 1] = true;
    let mut stack = vec![(0, pts.len() - 1)];
    while let Some((a, b)) = stack.pop() {
        let l = crate::geom2d::Line::new(pts[a], pts[b]);
        let (mut worst, mut wi) = (0.0, a);
        for (i, p) in pts.iter().enumerate().take(b).skip(a + 1) {
            let d = l.nearest(*p).1;
            if d > worst {
                worst = d;
                wi = i;
            }
        }
        if worst > tol {
            keep[wi] = true;
            stack.push((a, wi));
            stack.push((wi, b));
        }
    }
    pts.iter()
        .zip(keep)
        .filter(|(_, k)| *k)
        .map(|(p, _)| *p)
        .collect()
}
