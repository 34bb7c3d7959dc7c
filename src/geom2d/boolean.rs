//! Union of overlapping regions by exact boundary evaluation: every contour segment is split
//! where it crosses a contour of another region, and a piece is kept when the side its material
//! does not face (its right) lies outside every other region. Kept pieces are sub-segments of the
//! input (lines stay lines, arcs keep centre and radius, cubics are split by de Casteljau), so
//! the union is as exact as its input. Coincident edges (parts touching along a face) are
//! resolved by the material side: a piece shared by two regions facing the same way is kept
//! once, facing opposite ways it is dropped (the two regions merge across it).
//!
//! Fitted curves of one face shared by two solids agree only to the tolerance, so they cross
//! each other at random or miss each other by a micrometre. Within `NEAR_TOLS` tolerances:
//! a piece that runs along another region's boundary the other way is dropped (material on both
//! sides), a corner of one region near another's boundary cuts it there (a T-junction), and
//! chains whose ends miss each other by that much are joined by a straight connector.

use super::{
    BBox, Contour, Point, Region, Segment, Vec2, cross, intersect::line_hits, nest_contours,
};

/// Distance (mm) at which the side tests probe next to a piece.
const SIDE_EPS: f64 = 1e-6;
/// End points closer than this (mm) chain.
const JOIN_EPS: f64 = 1e-6;
/// Mean width (mm) below which a loop of the result is a sliver, not geometry.
const SLIVER: f64 = 1e-4;
/// Distance (in units of the tolerance) within which boundaries of two different regions are
/// one boundary fitted twice (each fit is within the tolerance of the exact section).
const NEAR_TOLS: f64 = 2.0;
/// Where along a piece the shared-boundary test samples it.
const SHARED_SAMPLES: [f64; 5] = [0.0, 0.25, 0.5, 0.75, 1.0];
/// Cosine above which two tangents run opposite ways for the shared-boundary test (25 degrees).
const ANTIPARALLEL: f64 = 0.9;
/// How far (in units of the near distance) beside a shared piece the shared-boundary test
/// looks for the other region's material: past the band where the two fits cross.
const SHARED_PROBE: f64 = 2.0;

fn overlaps(a: &BBox, b: &BBox, pad: f64) -> bool {
    a.min.x <= b.max.x + pad
        && b.min.x <= a.max.x + pad
        && a.min.y <= b.max.y + pad
        && b.min.y <= a.max.y + pad
}

/// Distance (mm) within which an end of one segment counts as lying on another (a T-junction or
/// the end of a shared stretch): the boundaries of touching parts meet to within this.
const ON_EPS: f64 = 1e-7;

/// Parameters (t on `a`, u on `b`) where two segments cross, by subdivision and Newton polish,
/// and where an end of one lies on the other (within [`ON_EPS`]): two parts touching along a
/// face have boundaries that agree only to the kernel's precision, so an end that stops on the
/// other boundary is a cut even when the crossing test misses it by a nanometre.
pub(super) fn crossings(a: &Segment, b: &Segment, out: &mut Vec<(f64, f64)>) {
    // Lines and arcs are exact: where two solids share a face they agree to ~1e-9 and an end
    // within ON_EPS of the other is on it. Fitted cubics agree only to the tolerance; their
    // ends are cut where they cross or coincide (below).
    if !matches!(a, Segment::Cubic(_)) && !matches!(b, Segment::Cubic(_)) {
        coincident(a, b, out);
    }
    if let (Segment::Line(p), Segment::Line(q)) = (a, b) {
        // Collinear to within ON_EPS (a shared face): the crossing of two nearly parallel lines
        // is ill-conditioned and means nothing; the ends on each other are the cuts.
        let off = |l: &super::Line, x: Point| {
            let d = l.to - l.from;
            let len = d.hypot();
            if len > 0.0 {
                (cross(d, x - l.from) / len).abs()
            } else {
                (x - l.from).hypot()
            }
        };
        let on_p = |x: Point| off(p, x) < ON_EPS;
        let on_q = |x: Point| off(q, x) < ON_EPS;
        if (on_p(q.from) && on_p(q.to)) || (on_q(p.from) && on_q(p.to)) {
            return;
        }
    }
    if let Segment::Line(l) = a {
        let mut hits = Vec::new();
        line_hits(l.from, l.to, b, &mut hits);
        for h in hits {
            if (-1e-12..=1.0 + 1e-12).contains(&h.s) {
                out.push((h.s.clamp(0.0, 1.0), h.t));
            }
        }
        return;
    }
    if let Segment::Line(l) = b {
        let mut hits = Vec::new();
        line_hits(l.from, l.to, a, &mut hits);
        for h in hits {
            if (-1e-12..=1.0 + 1e-12).contains(&h.s) {
                out.push((h.t, h.s.clamp(0.0, 1.0)));
            }
        }
        return;
    }
    if let (Segment::Arc(p), Segment::Arc(q)) = (a, b) {
        let d = (q.center - p.center).hypot();
        if d < 1e-9 && (p.radius - q.radius).abs() < 1e-9 {
            coincident(a, b, out);
            return;
        }
        if d > p.radius + q.radius + 1e-12 || d < (p.radius - q.radius).abs() - 1e-12 || d == 0.0 {
            return;
        }
        let e = (q.center - p.center) / d;
        let x = (p.radius * p.radius - q.radius * q.radius + d * d) / (2.0 * d);
        let h = (p.radius * p.radius - x * x).max(0.0).sqrt();
        let perp = Vec2::new(-e.y, e.x);
        for sgn in [1.0, -1.0] {
            let pt = p.center + e * x + perp * (h * sgn);
            let (t, dt) = a.nearest(pt);
            let (u, du) = b.nearest(pt);
            if dt < 1e-7 && du < 1e-7 {
                out.push((t, u));
            }
            if h == 0.0 {
                break;
            }
        }
        return;
    }
    // Same curve (two solids sharing a face): the ends of each on the other are the cuts.
    let on = |s: &Segment, p: Point| s.distance(p) < 1e-7;
    if (on(b, a.start()) || on(a, b.start()))
        && (on(b, a.end()) || on(a, b.end()))
        && (on(b, a.eval(0.5)) || on(a, b.eval(0.5)))
    {
        coincident(a, b, out);
        return;
    }
    match (a, b) {
        (Segment::Arc(p), Segment::Cubic(_)) => {
            for (t, u) in arc_cubic_crossings(a, p, b) {
                out.push((t, u));
            }
            return;
        }
        (Segment::Cubic(_), Segment::Arc(q)) => {
            for (u, t) in arc_cubic_crossings(b, q, a) {
                out.push((t, u));
            }
            return;
        }
        _ => {}
    }
    let mut stack = vec![(0.0, 1.0, 0.0, 1.0, 0u32)];
    let mut found: Vec<(f64, f64)> = Vec::new();
    let mut budget = 4_000usize;
    while let Some((t0, t1, u0, u1, depth)) = stack.pop() {
        if budget == 0 {
            // Overlapping along a stretch: cut at the ends instead.
            coincident(a, b, out);
            return;
        }
        budget -= 1;
        let (sa, sb) = (a.subsegment(t0, t1), b.subsegment(u0, u1));
        let (ba, bb) = (hull_box(&sa), hull_box(&sb));
        if !overlaps(&ba, &bb, 1e-9) {
            continue;
        }
        let small = ba.width().max(ba.height()) < 1e-4 && bb.width().max(bb.height()) < 1e-4;
        if small || depth > 40 {
            // Newton on a(t) - b(u) = 0 from the centre of the boxes.
            let (mut t, mut u) = (0.5 * (t0 + t1), 0.5 * (u0 + u1));
            let mut ok = false;
            for _ in 0..30 {
                let r = a.eval(t) - b.eval(u);
                if r.hypot() < 1e-12 {
                    ok = true;
                    break;
                }
                let (da, db) = (a.deriv(t), b.deriv(u));
                let det = cross(da, -db);
                if det.abs() < 1e-300 {
                    break;
                }
                // [da -db] [dt du]^T = -r
                let dt = cross(-r, -db) / det;
                let du = cross(da, -r) / det;
                t = (t + dt).clamp(0.0, 1.0);
                u = (u + du).clamp(0.0, 1.0);
            }
            if (ok || (a.eval(t) - b.eval(u)).hypot() < 1e-9)
                && !found
                    .iter()
                    .any(|&(ft, fu)| (ft - t).abs() < 1e-9 && (fu - u).abs() < 1e-9)
            {
                found.push((t, u));
            }
            continue;
        }
        let (tm, um) = (0.5 * (t0 + t1), 0.5 * (u0 + u1));
        stack.push((t0, tm, u0, um, depth + 1));
        stack.push((t0, tm, um, u1, depth + 1));
        stack.push((tm, t1, u0, um, depth + 1));
        stack.push((tm, t1, um, u1, depth + 1));
    }
    out.extend(found);
}

/// Samples of a cubic on which the arc crossings are bracketed.
const ARC_CUBIC_SAMPLES: usize = 128;

/// Parameters (t on the arc `seg` = `arc`, u on the cubic) where they cross: the roots in
/// [0, 1] of |B(u) - centre|^2 - r^2, a polynomial of degree 6, bracketed between samples and
/// bisected to the last bit, whose points lie on the arc's sweep (within 1e-7 mm). Subdivision
/// of both ran out of its budget where a cubic crosses a whole circle at 10 degrees (an OCCT
/// thread on a shaft, z = 154.575), and the union kept the two parts apart: their walls 50 um
/// from each other's boundary. Tangent contacts (no sign change) are not crossings.
fn arc_cubic_crossings(seg: &Segment, arc: &super::Arc, cubic: &Segment) -> Vec<(f64, f64)> {
    let f = |u: f64| (cubic.eval(u) - arc.center).hypot2() - arc.radius * arc.radius;
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut u0 = 0.0;
    let mut f0 = f(0.0);
    for k in 1..=ARC_CUBIC_SAMPLES {
        let u1 = k as f64 / ARC_CUBIC_SAMPLES as f64;
        let f1 = f(u1);
        if f0 == 0.0 || (f1 != 0.0 && f0.signum() != f1.signum()) {
            let (mut lo, mut hi, mut flo) = (u0, u1, f0);
            while flo != 0.0 {
                let m = 0.5 * (lo + hi);
                if m <= lo || m >= hi {
                    break;
                }
                let fm = f(m);
                if fm == 0.0 || fm.signum() != flo.signum() {
                    hi = m;
                    if fm == 0.0 {
                        lo = m;
                        break;
                    }
                } else {
                    lo = m;
                    flo = fm;
                }
            }
            let u = if flo == 0.0 { lo } else { 0.5 * (lo + hi) };
            let (t, d) = seg.nearest(cubic.eval(u));
            if d < 1e-7 && !out.iter().any(|&(_, v)| (v - u).abs() < 1e-9) {
                out.push((t, u));
            }
        }
        u0 = u1;
        f0 = f1;
    }
    out
}

/// A box around a segment: its control points for a cubic (convex hull), exact otherwise.
fn hull_box(s: &Segment) -> BBox {
    match s {
        Segment::Cubic(c) => {
            let mut b = BBox::EMPTY;
            for p in c.p {
                b.add(p);
            }
            b
        }
        _ => s.bbox(),
    }
}

/// Cuts where two segments run along each other or one ends on the other: every end of one
/// that lies on the other (within [`ON_EPS`]).
fn coincident(a: &Segment, b: &Segment, out: &mut Vec<(f64, f64)>) {
    let (ba, bb) = (hull_box(a).inflate(ON_EPS), hull_box(b).inflate(ON_EPS));
    for (t, p) in [(0.0, a.start()), (1.0, a.end())] {
        if !bb.contains(p) {
            continue;
        }
        let (u, d) = b.nearest(p);
        if d < ON_EPS {
            out.push((t, u));
        }
    }
    for (u, p) in [(0.0, b.start()), (1.0, b.end())] {
        if !ba.contains(p) {
            continue;
        }
        let (t, d) = a.nearest(p);
        if d < ON_EPS {
            out.push((t, u));
        }
    }
}

/// Winding number of `p` around `c`, by an exact ray cast along a direction chosen not to pass
/// through segment ends.
fn winding(c: &Contour, p: Point) -> i32 {
    let dir = Vec2::new(0.819_152_044_288_991_8, 0.573_576_436_351_046); // 35 degrees
    let far = p + dir * 1e6;
    let mut w = 0;
    let mut hits = Vec::new();
    for s in &c.segments {
        // The ray runs towards +x and +y: segments wholly behind it cannot meet it.
        let b = s.bbox();
        if b.max.x < p.x || b.max.y < p.y {
            continue;
        }
        hits.clear();
        line_hits(p, far, s, &mut hits);
        for h in &hits {
            if h.s > 0.0 {
                let d = s.deriv(h.t);
                let side = cross(dir, d);
                if side > 0.0 {
                    w += 1;
                } else if side < 0.0 {
                    w -= 1;
                }
            }
        }
    }
    w
}

fn inside(r: &Region, p: Point) -> bool {
    winding(&r.outer, p) != 0 && !r.holes.iter().any(|h| winding(h, p) != 0)
}

/// Regions whose material overlaps are merged into their union; the rest are returned as they
/// are. `tol` is only used to nest the resulting loops. A group of overlapping regions whose
/// boundaries cannot be cut consistently is returned as it was ([`union_regions_checked`]).
pub fn union_regions(regions: Vec<Region>, tol: f64) -> Vec<Region> {
    union_regions_checked(regions, tol).0
}

/// [`union_regions`], and whether every group of overlapping regions was united (false: at
/// least one group came back as its separate input regions).
pub fn union_regions_checked(regions: Vec<Region>, tol: f64) -> (Vec<Region>, bool) {
    let n = regions.len();
    if n < 2 {
        return (regions, true);
    }
    let boxes: Vec<BBox> = regions.iter().map(|r| r.outer.bbox()).collect();
    // Groups of regions with overlapping boxes.
    let mut group: Vec<usize> = (0..n).collect();
    fn find(g: &mut [usize], i: usize) -> usize {
        let mut i = i;
        while g[i] != i {
            g[i] = g[g[i]];
            i = g[i];
        }
        i
    }
    let mut any = false;
    for i in 0..n {
        for j in i + 1..n {
            if overlaps(&boxes[i], &boxes[j], NEAR_TOLS * tol) {
                let (a, b) = (find(&mut group, i), find(&mut group, j));
                if a != b {
                    group[a] = b;
                    any = true;
                }
            }
        }
    }
    if !any {
        return (regions, true);
    }
    let mut members: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for i in 0..n {
        let g = find(&mut group, i);
        members.entry(g).or_default().push(i);
    }
    let mut out = Vec::new();
    let mut ok = true;
    for (_, m) in members {
        if m.len() == 1 {
            out.push(regions[m[0]].clone());
            continue;
        }
        let group = cancel_shared_loops(m.iter().map(|&i| regions[i].clone()).collect(), tol);
        if group.len() == 1 {
            out.extend(group);
            continue;
        }
        let rs: Vec<&Region> = group.iter().collect();
        match union_group(&rs, tol) {
            Some(u) => out.extend(u),
            None => {
                ok = false;
                out.extend(union_greedy(group, tol))
            }
        }
    }
    (out, ok)
}

/// A group whose union cannot be cut consistently as a whole, united one region at a time,
/// largest first: a region that cannot join what is united so far stays apart. (A cabinet door
/// of 23 touching parts, one countersunk screw head among them cut inconsistently against its
/// countersink, came back as 23 separate regions and every wall doubled; then only the screw;
/// the shared-boundary rule of [`union_group`] now unites it.)
fn union_greedy(mut group: Vec<Region>, tol: f64) -> Vec<Region> {
    group.sort_by(|a, b| b.outer.area().total_cmp(&a.outer.area()));
    let mut united: Vec<Region> = Vec::new();
    let mut apart: Vec<Region> = Vec::new();
    for r in group {
        let box_r = r.outer.bbox();
        let (touch, rest): (Vec<Region>, Vec<Region>) = united
            .into_iter()
            .partition(|u| overlaps(&u.outer.bbox(), &box_r, NEAR_TOLS * tol));
        united = rest;
        if touch.is_empty() {
            united.push(r);
            continue;
        }
        let mut trial = touch.clone();
        trial.push(r.clone());
        let trial = cancel_shared_loops(trial, tol);
        let rs: Vec<&Region> = trial.iter().collect();
        match union_group(&rs, tol) {
            Some(u) => united.extend(u),
            None => {
                united.extend(touch);
                apart.push(r);
            }
        }
    }
    united.extend(apart);
    united
}

/// Two contours of different regions within this many `tol` of each other all along (both
/// ways) are one loop fitted twice: the sections of one face shared by two solids.
const SHARED_LOOP_TOLS: f64 = 4.0;
/// Samples per segment for the shared-loop test (each way, ends included).
const SHARED_LOOP_SAMPLES: usize = 8;

/// Is every sample of `a` within `eps` of `b`?
fn within(a: &Contour, b: &Contour, eps: f64) -> bool {
    let boxes: Vec<BBox> = b.segments.iter().map(|s| s.bbox()).collect();
    a.segments.iter().all(|s| {
        (0..=SHARED_LOOP_SAMPLES).all(|k| {
            let p = s.eval(k as f64 / SHARED_LOOP_SAMPLES as f64);
            b.segments
                .iter()
                .zip(&boxes)
                .any(|(g, bx)| bx.inflate(eps).contains(p) && g.distance(p) <= eps)
        })
    })
}

/// Are `a` and `b` one closed loop, within `eps` (mm) both ways?
fn same_loop(a: &Contour, b: &Contour, eps: f64) -> bool {
    let (ba, bb) = (a.bbox(), b.bbox());
    (ba.min - bb.min).hypot() <= eps * 2.0
        && (ba.max - bb.max).hypot() <= eps * 2.0
        && within(a, b, eps)
        && within(b, a, eps)
}

/// Material on both sides of one loop: where a hole of one region and the outer boundary of
/// another are the same loop (a shaft in its bore, a bolt in its nut; the two solids' sections
/// of their shared face, fitted separately, agree only to the tolerance and cross each other
/// along the whole loop, which no exact cut resolves), the loop is no boundary of the union:
/// the hole is dropped and the inner region's holes become the outer region's.
fn cancel_shared_loops(mut rs: Vec<Region>, tol: f64) -> Vec<Region> {
    let eps = SHARED_LOOP_TOLS * tol;
    'again: loop {
        for i in 0..rs.len() {
            for h in 0..rs[i].holes.len() {
                for j in 0..rs.len() {
                    if j != i && same_loop(&rs[i].holes[h], &rs[j].outer, eps) {
                        let inner = rs.remove(j);
                        let i = if j < i { i - 1 } else { i };
                        rs[i].holes.remove(h);
                        rs[i].holes.extend(inner.holes);
                        continue 'again;
                    }
                }
            }
        }
        return rs;
    }
}

fn union_group(rs: &[&Region], tol: f64) -> Option<Vec<Region>> {
    // Every segment with its region and contour.
    let mut segs: Vec<(usize, usize, Segment)> = Vec::new();
    let mut ncont = 0;
    for (ri, r) in rs.iter().enumerate() {
        for c in r.contours() {
            for s in &c.segments {
                segs.push((ri, ncont, *s));
            }
            ncont += 1;
        }
    }
    let region_boxes: Vec<BBox> = rs.iter().map(|r| r.outer.bbox()).collect();
    let bbs: Vec<BBox> = segs.iter().map(|(_, _, s)| s.bbox()).collect();
    let near = NEAR_TOLS * tol;
    let mut cuts: Vec<Vec<f64>> = vec![Vec::new(); segs.len()];
    // Segments of other regions within `near` of each segment's box.
    let mut nbr: Vec<Vec<usize>> = vec![Vec::new(); segs.len()];
    let mut xs = Vec::new();
    // Sweep over x for the pairs whose boxes meet.
    let mut order: Vec<usize> = (0..segs.len()).collect();
    order.sort_by(|&a, &b| bbs[a].min.x.total_cmp(&bbs[b].min.x));
    for (oi, &i) in order.iter().enumerate() {
        for &j in &order[oi + 1..] {
            if bbs[j].min.x > bbs[i].max.x + near {
                break;
            }
            if segs[i].0 == segs[j].0 || !overlaps(&bbs[i], &bbs[j], near) {
                continue;
            }
            nbr[i].push(j);
            nbr[j].push(i);
            if !overlaps(&bbs[i], &bbs[j], JOIN_EPS) {
                continue;
            }
            xs.clear();
            crossings(&segs[i].2, &segs[j].2, &mut xs);
            for &(t, u) in &xs {
                cuts[i].push(t);
                cuts[j].push(u);
            }
        }
    }
    // A corner of one region within `near` of another's boundary is where the two boundaries
    // meet (a T-junction) even when fitted curves miss each other there by a micrometre: the
    // other boundary is cut at its nearest point, and the chains join across the gap below.
    for k in 0..segs.len() {
        for &j in &nbr[k] {
            let inflated = bbs[j].inflate(near);
            for p in [segs[k].2.start(), segs[k].2.end()] {
                if !inflated.contains(p) {
                    continue;
                }
                let (u, d) = segs[j].2.nearest(p);
                if d < near && u > 1e-9 && u < 1.0 - 1e-9 {
                    cuts[j].push(u);
                }
            }
        }
    }
    let inside_other = |ri: usize, p: Point, below: bool| -> bool {
        rs.iter().enumerate().any(|(rj, r)| {
            (if below { rj < ri } else { rj != ri })
                && p.x >= region_boxes[rj].min.x
                && p.x <= region_boxes[rj].max.x
                && p.y >= region_boxes[rj].min.y
                && p.y <= region_boxes[rj].max.y
                && inside(r, p)
        })
    };
    // Is every sample of piece `p` (of segment `k`) within `near` of another region's boundary
    // running the other way? Then material lies on both sides: two solids touching along a
    // face whose sections were fitted separately (a screw head in its countersink), which
    // cross each other at random within the tolerance, and no exact cut resolves. The material
    // must also reach past that band: beside the piece's middle, SHARED_PROBE near outside it,
    // another region holds the point. (Where one part ends in a cusp, a line tangent to its
    // arc, against a second part's arc a micrometre off it, the cusp's sliver runs along the
    // second arc the other way yet stays inside it: that arc is the union's boundary there.)
    let shared_opposite = |k: usize, p: &Segment| -> bool {
        !nbr[k].is_empty()
            && SHARED_SAMPLES.iter().all(|&t| {
                let (q, dir) = (p.eval(t), p.tangent(t));
                nbr[k].iter().any(|&j| {
                    let s = &segs[j].2;
                    if !bbs[j].inflate(near).contains(q) {
                        return false;
                    }
                    let (u, d) = s.nearest(q);
                    d < near && dir.dot(s.tangent(u)) < -ANTIPARALLEL
                })
            })
            && {
                let t = p.tangent(0.5);
                let right = Vec2::new(t.y, -t.x);
                inside_other(
                    segs[k].0,
                    p.eval(0.5) + right * (SHARED_PROBE * near),
                    false,
                )
            }
    };
    // A contour that no other boundary crosses and that shares no segment with another region
    // is kept or dropped whole (one test).
    let mut contour_cut = vec![false; ncont];
    for (k, c) in cuts.iter().enumerate() {
        if !c.is_empty() || shared_opposite(k, &segs[k].2) {
            contour_cut[segs[k].1] = true;
        }
    }
    // A piece is kept when its outer side is outside every other region and no earlier region
    // holds its inner side without its outer side (the same edge kept once), and it is not
    // shared with a region on its other side.
    let keep = |ri: usize, k: usize, p: &Segment| -> bool {
        if shared_opposite(k, p) {
            return false;
        }
        let m = p.eval(0.5);
        let t = p.tangent(0.5);
        let left = Vec2::new(-t.y, t.x);
        let (right_pt, left_pt) = (m - left * SIDE_EPS, m + left * SIDE_EPS);
        !inside_other(ri, right_pt, false) && !inside_other(ri, left_pt, true)
    };
    let mut whole: Vec<Option<bool>> = vec![None; ncont];
    let mut pieces: Vec<Segment> = Vec::new();
    for (k, (ri, ci, s)) in segs.iter().enumerate() {
        if !contour_cut[*ci] {
            let w = *whole[*ci].get_or_insert_with(|| keep(*ri, k, s));
            if w {
                pieces.push(*s);
            }
            continue;
        }
        let mut ts = cuts[k].clone();
        ts.push(0.0);
        ts.push(1.0);
        ts.sort_by(|a, b| a.total_cmp(b));
        ts.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        for w in ts.windows(2) {
            let p = s.subsegment(w[0], w[1]);
            if p.length() < 1e-9 {
                continue;
            }
            if keep(*ri, k, &p) {
                pieces.push(p);
            }
        }
    }
    // Chain the pieces (starts sorted by x for the look-up). A piece continues from the start
    // nearest its end: within JOIN_EPS where the cuts are exact, else within `near`, bridged by
    // a straight connector (where fitted boundaries meet a micrometre apart).
    let mut by_x: Vec<(f64, usize)> = pieces
        .iter()
        .enumerate()
        .map(|(k, p)| (p.start().x, k))
        .collect();
    by_x.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut used = vec![false; pieces.len()];
    let next_from = |end: Point, used: &[bool], within: f64| -> Option<usize> {
        let lo = by_x.partition_point(|e| e.0 < end.x - within);
        let mut best: Option<(f64, usize)> = None;
        for &(x, k) in &by_x[lo..] {
            if x > end.x + within {
                break;
            }
            let d = (pieces[k].start() - end).hypot();
            if !used[k] && d < within && best.is_none_or(|b| d < b.0) {
                best = Some((d, k));
            }
        }
        best.map(|b| b.1)
    };
    let bridge = |c: &mut Vec<Segment>, to: Point| {
        let from = c.last().map(|p| p.end()).unwrap_or(to);
        if (to - from).hypot() > 1e-12 {
            c.push(Segment::line(from, to));
        }
    };
    let mut loops = Vec::new();
    'chains: for s in 0..pieces.len() {
        if used[s] {
            continue;
        }
        used[s] = true;
        let start = pieces[s].start();
        let mut c = vec![pieces[s]];
        loop {
            let end = c.last().map(|p| p.end()).unwrap_or(start);
            let gap = (end - start).hypot();
            let closed = gap < JOIN_EPS;
            if closed
                && (c.len() > 1
                    || matches!(c[0], Segment::Arc(a) if a.sweep.abs() > std::f64::consts::TAU - 1e-9))
            {
                break;
            }
            if let Some(k) = next_from(end, &used, JOIN_EPS) {
                used[k] = true;
                c.push(pieces[k]);
                continue;
            }
            if closed {
                break;
            }
            if gap < near && c.len() > 1 {
                bridge(&mut c, start);
                break;
            }
            match next_from(end, &used, near) {
                Some(k) => {
                    used[k] = true;
                    bridge(&mut c, pieces[k].start());
                    c.push(pieces[k]);
                }
                // Debris of cuts a micrometre apart that belongs to no loop.
                None if c.iter().map(|p| p.length()).sum::<f64>() < 10.0 * near => {
                    continue 'chains;
                }
                None => return None,
            }
        }
        // Where two boundaries touch tangentially the cuts there are ill-conditioned, and a
        // crumb of one may chain out and back (a spike under `near`): cut out.
        let c = Contour::new(c).despiked(near);
        // A crumb (pieces between two cuts a nanometre apart that chained alone) is no loop,
        // nor is a sliver shorter than the debris of an open chain (below `near` across, where
        // two boundaries touch tangentially and their cuts are ill-conditioned).
        let thin = 2.0 * c.area() < SLIVER * c.length();
        if c.length() < 10.0 * JOIN_EPS || (thin && c.length() < 10.0 * near) {
            continue;
        }
        // A loop thinner than SLIVER on average (twice its area over its length) is not
        // material nor a hole: it is two nearly coincident boundaries (fitted within the
        // tolerance, not exactly equal) cut inconsistently. The group falls back.
        if thin {
            return None;
        }
        loops.push(c);
    }
    Some(nest_contours(loops, tol.max(1e-4)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom2d::Arc;

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Contour {
        let p = [
            Point::new(x0, y0),
            Point::new(x1, y0),
            Point::new(x1, y1),
            Point::new(x0, y1),
        ];
        Contour::new(
            (0..4)
                .map(|i| Segment::line(p[i], p[(i + 1) % 4]))
                .collect(),
        )
    }

    fn rect_region(x0: f64, y0: f64, x1: f64, y1: f64) -> Region {
        Region {
            outer: rect(x0, y0, x1, y1),
            holes: vec![],
        }
    }

    #[test]
    fn square_and_circle_union_is_exact() {
        let sq = rect_region(0.0, 0.0, 10.0, 10.0);
        let c = Region {
            outer: Contour::new(vec![Segment::Arc(Arc::circle(
                Point::new(10.0, 5.0),
                3.0,
                0.0,
                true,
            ))]),
            holes: vec![],
        };
        let u = union_regions(vec![sq, c], 1e-3);
        assert_eq!(u.len(), 1);
        let a = u[0].area();
        let expect = 100.0 + 0.5 * std::f64::consts::PI * 9.0;
        assert!((a - expect).abs() < 1e-9, "{a} vs {expect}");
        assert!(u[0].outer.segments.iter().any(|s| matches!(s, Segment::Arc(a) if (a.radius - 3.0).abs() < 1e-12 && (a.center - Point::new(10.0, 5.0)).hypot() < 1e-12)));
        assert!(u[0].outer.is_ccw());
    }

    #[test]
    fn overlapping_squares_with_hole_and_touching() {
        // A with a hole; B covers part of the hole.
        let a = Region {
            outer: rect(0.0, 0.0, 10.0, 10.0),
            holes: vec![rect(2.0, 2.0, 8.0, 8.0).reversed()],
        };
        let b = rect_region(6.0, 4.0, 14.0, 6.0);
        let u = union_regions(vec![a, b], 1e-3);
        let area: f64 = u.iter().map(|r| r.area()).sum();
        // 100 - 36 + (hole part covered 2x2) + (outside part 4x2)
        assert!((area - (64.0 + 4.0 + 8.0)).abs() < 1e-9, "{area}");
        // Two squares sharing an edge merge into one rectangle.
        let l = rect_region(0.0, 0.0, 5.0, 5.0);
        let r = rect_region(5.0, 0.0, 10.0, 5.0);
        let u = union_regions(vec![l, r], 1e-3);
        assert_eq!(u.len(), 1);
        assert!((u[0].area() - 50.0).abs() < 1e-9);
        // Identical discs (a part placed twice at the same spot) give one disc.
        let d = || Region {
            outer: Contour::new(vec![Segment::Arc(Arc::circle(
                Point::new(1.0, 2.0),
                3.0,
                0.3,
                true,
            ))]),
            holes: vec![],
        };
        let u = union_regions(vec![d(), d()], 1e-3);
        assert_eq!(u.len(), 1);
        assert!(
            (u[0].area() - std::f64::consts::PI * 9.0).abs() < 1e-9,
            "{}",
            u[0].area()
        );
        // Disjoint boxes stay as they are.
        let l = rect_region(0.0, 0.0, 1.0, 1.0);
        let r = rect_region(3.0, 0.0, 4.0, 1.0);
        assert_eq!(union_regions(vec![l, r], 1e-3).len(), 2);
    }

    /// A circle as `n` cubics (each within 0.03 um of it for n >= 8), starting at `phase`.
    fn cubic_circle(c: Point, r: f64, n: usize, phase: f64) -> Contour {
        let step = std::f64::consts::TAU / n as f64;
        let k = 4.0 / 3.0 * (step / 4.0).tan() * r;
        let at = |a: f64| c + Vec2::new(a.cos(), a.sin()) * r;
        let tan = |a: f64| Vec2::new(-a.sin(), a.cos());
        Contour::new(
            (0..n)
                .map(|i| {
                    let (a0, a1) = (phase + step * i as f64, phase + step * (i + 1) as f64);
                    Segment::Cubic(crate::geom2d::Cubic::new(
                        at(a0),
                        at(a0) + tan(a0) * k,
                        at(a1) - tan(a1) * k,
                        at(a1),
                    ))
                })
                .collect(),
        )
    }

    #[test]
    fn a_bolt_in_its_nut_fills_it() {
        // caxif_as1 (CAx-IF AS1, OCCT) at z = -2.875: a nut (a 20 x 15 block with a bore) and
        // the bolt through it; their sections are two B-spline fits of one circle with their
        // joints 90 degrees apart, up to 0.5 um from each other and crossing all along. The
        // union is one block without the bore (it used to fall back to the two parts, which
        // printed two walls on one circle).
        const BOLT: [[f64; 8]; 8] = [
            [
                25.0,
                70.0,
                26.079785406069938,
                70.0,
                27.135734081034148,
                70.35180056078563,
                27.999999999978996,
                70.99999999999548,
            ],
            [
                27.999999999978996,
                70.99999999999548,
                29.257078562606612,
                71.94280892196797,
                29.999999999975,
                73.42772050695567,
                29.999999999975,
                74.99999999999999,
            ],
            [
                29.999999999975,
                74.99999999999999,
                29.999999999975,
                76.57227949304438,
                29.257078562606647,
                78.05719107803198,
                27.999999999978996,
                79.00000000000448,
            ],
            [
                27.999999999978996,
                79.00000000000448,
                27.13573408103406,
                79.6481994392144,
                26.079785406070034,
                80.0,
                25.0,
                80.0,
            ],
            [
                25.0,
                80.0,
                23.920214593929966,
                80.0,
                22.864265918965938,
                79.6481994392144,
                22.000000000020997,
                79.00000000000448,
            ],
            [
                22.000000000020997,
                79.00000000000448,
                20.742921437393345,
                78.05719107803198,
                20.000000000025,
                76.57227949304435,
                20.000000000025,
                74.99999999999999,
            ],
            [
                20.000000000025,
                74.99999999999999,
                20.000000000025,
                73.42772050695567,
                20.742921437393385,
                71.94280892196795,
                22.000000000020997,
                70.99999999999548,
            ],
            [
                22.000000000020997,
                70.99999999999548,
                22.864265918965874,
                70.3518005607856,
                23.920214593930055,
                70.0,
                25.0,
                70.0,
            ],
        ];
        const BORE: [[f64; 8]; 8] = [
            [
                20.0,
                75.0,
                20.0,
                76.07978540606996,
                20.351800560785605,
                77.1357340810341,
                20.99999999999549,
                77.999999999979,
            ],
            [
                20.99999999999549,
                77.999999999979,
                21.942808921967973,
                79.25707856260661,
                23.42772050695566,
                79.999999999975,
                25.0,
                79.999999999975,
            ],
            [
                25.0,
                79.999999999975,
                26.572279493044356,
                79.999999999975,
                28.057191078032,
                79.25707856260662,
                29.000000000004494,
                77.999999999979,
            ],
            [
                29.000000000004494,
                77.999999999979,
                29.648199439214395,
                77.13573408103409,
                30.0,
                76.07978540606999,
                30.0,
                75.0,
            ],
            [
                30.0,
                75.0,
                30.0,
                73.92021459392997,
                29.648199439214387,
                72.8642659189659,
                29.000000000004494,
                72.00000000002099,
            ],
            [
                29.000000000004494,
                72.00000000002099,
                28.057191078032012,
                70.74292143739338,
                26.57227949304434,
                70.000000000025,
                25.0,
                70.000000000025,
            ],
            [
                25.0,
                70.000000000025,
                23.42772050695567,
                70.000000000025,
                21.942808921967977,
                70.74292143739336,
                20.99999999999549,
                72.00000000002099,
            ],
            [
                20.99999999999549,
                72.00000000002099,
                20.351800560785602,
                72.86426591896588,
                20.0,
                73.92021459393001,
                20.0,
                75.0,
            ],
        ];
        let loop_of = |cs: &[[f64; 8]; 8]| {
            Contour::new(
                cs.iter()
                    .map(|v| {
                        Segment::Cubic(crate::geom2d::Cubic::new(
                            Point::new(v[0], v[1]),
                            Point::new(v[2], v[3]),
                            Point::new(v[4], v[5]),
                            Point::new(v[6], v[7]),
                        ))
                    })
                    .collect(),
            )
        };
        let nut = Region {
            outer: rect(15.0, 67.5, 35.0, 82.5),
            holes: vec![loop_of(&BORE)],
        };
        assert!(!nut.holes[0].is_ccw());
        let bolt = Region {
            outer: loop_of(&BOLT),
            holes: vec![],
        };
        let (u, ok) = union_regions_checked(vec![nut, bolt], 1e-3);
        assert!(ok);
        assert_eq!(u.len(), 1);
        assert!(u[0].holes.is_empty());
        assert!((u[0].area() - 300.0).abs() < 1e-9, "{}", u[0].area());
    }

    #[test]
    fn a_tube_in_a_bore_keeps_its_own_hole() {
        let c = Point::new(10.0, 10.0);
        let plate = || Region {
            outer: rect(0.0, 0.0, 20.0, 20.0),
            holes: vec![cubic_circle(c, 5.0, 8, 0.0).reversed()],
        };
        let bore_area = plate().holes[0].area();
        // A tube in the bore: its own hole is the union's hole.
        let tube = Region {
            outer: cubic_circle(c, 5.0, 12, 0.1),
            holes: vec![cubic_circle(c, 2.0, 8, 0.0).reversed()],
        };
        let hole_area = tube.holes[0].area();
        let u = union_regions(vec![tube, plate()], 1e-3);
        assert_eq!(u.len(), 1);
        assert_eq!(u[0].holes.len(), 1);
        assert!((u[0].area() - (400.0 - hole_area)).abs() < 1e-9);
        // A shaft 20 um thinner than the bore (a real clearance, over 4 tol) stays apart.
        let thin = Region {
            outer: cubic_circle(c, 4.98, 12, 0.1),
            holes: vec![],
        };
        let thin_area = thin.area();
        let u = union_regions(vec![plate(), thin], 1e-3);
        assert_eq!(u.len(), 2);
        let area: f64 = u.iter().map(|r| r.area()).sum();
        assert!((area - (400.0 - bore_area + thin_area)).abs() < 1e-9);
    }

    #[test]
    fn touching_parts_whose_shared_edges_agree_to_a_nanometre() {
        // B's left edge runs along A's right edge, 1e-9 mm off and tilted so that the two cross
        // (as two solids' sections of one face do); B's corners stop 1e-9 off A's edge.
        let a = rect_region(0.0, 0.0, 1.0, 1.0);
        let p = [
            Point::new(1.0 + 1e-9, 0.2),
            Point::new(2.0, 0.2),
            Point::new(2.0, 0.8),
            Point::new(1.0 - 1e-9, 0.8),
        ];
        let b = Region {
            outer: Contour::new(
                (0..4)
                    .map(|i| Segment::line(p[i], p[(i + 1) % 4]))
                    .collect(),
            ),
            holes: vec![],
        };
        let (u, ok) = union_regions_checked(vec![a, b], 1e-3);
        assert!(ok);
        assert_eq!(u.len(), 1);
        assert!(u[0].holes.is_empty());
        assert!((u[0].area() - 1.6).abs() < 1e-8, "{}", u[0].area());
    }

    /// `n` cubics along the circle about `c` of radius `r` from angle `a0` to `a1` (radians,
    /// either way round); each bulges up to 2.7e-4 r off the circle for quarter turns.
    fn arc_cubics(c: Point, r: f64, a0: f64, a1: f64, n: usize) -> Vec<Segment> {
        let step = (a1 - a0) / n as f64;
        let k = 4.0 / 3.0 * (step / 4.0).tan() * r;
        let at = |a: f64| c + Vec2::new(a.cos(), a.sin()) * r;
        let tan = |a: f64| Vec2::new(-a.sin(), a.cos());
        (0..n)
            .map(|i| {
                let (b0, b1) = (a0 + step * i as f64, a0 + step * (i + 1) as f64);
                Segment::Cubic(crate::geom2d::Cubic::new(
                    at(b0),
                    at(b0) + tan(b0) * k,
                    at(b1) - tan(b1) * k,
                    at(b1),
                ))
            })
            .collect()
    }

    /// A 10 x 10 plate with a half-round notch of radius 3 about (5, 10) in its top edge, the
    /// notch as two quarter-turn cubics (up to 0.8 um outside the circle, on it at its ends
    /// and its bottom).
    fn notched_plate() -> Region {
        let c = Point::new(5.0, 10.0);
        let mut segs = vec![
            Segment::line(Point::new(0.0, 0.0), Point::new(10.0, 0.0)),
            Segment::line(Point::new(10.0, 0.0), Point::new(10.0, 10.0)),
            Segment::line(Point::new(10.0, 10.0), Point::new(8.0, 10.0)),
        ];
        segs.extend(arc_cubics(c, 3.0, 0.0, -std::f64::consts::PI, 2));
        segs.push(Segment::line(Point::new(2.0, 10.0), Point::new(0.0, 10.0)));
        segs.push(Segment::line(Point::new(0.0, 10.0), Point::new(0.0, 0.0)));
        Region {
            outer: Contour::new(segs),
            holes: vec![],
        }
    }

    /// Largest distance (mm) of samples of `c` from the outline of the notched plate with a
    /// disc of radius `r` about the notch's centre filling it (its upper half above the plate).
    fn off_plate_and_disc(c: &Contour, r: f64) -> f64 {
        let centre = Point::new(5.0, 10.0);
        let sides = [
            Segment::line(Point::new(0.0, 0.0), Point::new(10.0, 0.0)),
            Segment::line(Point::new(10.0, 0.0), Point::new(10.0, 10.0)),
            Segment::line(Point::new(10.0, 10.0), Point::new(5.0 + r, 10.0)),
            Segment::line(Point::new(5.0 - r, 10.0), Point::new(0.0, 10.0)),
            Segment::line(Point::new(0.0, 10.0), Point::new(0.0, 0.0)),
        ];
        let mut worst: f64 = 0.0;
        for s in &c.segments {
            for p in s.sample(16) {
                let mut d = sides.iter().map(|l| l.distance(p)).fold(f64::MAX, f64::min);
                if p.y >= 10.0 - 1e-6 {
                    d = d.min(((p - centre).hypot() - r).abs());
                }
                worst = worst.max(d);
            }
        }
        worst
    }

    #[test]
    fn a_disc_in_a_notch_fitted_apart_fills_it() {
        // The cabinet door's countersunk screw head in its countersink (FreeCAD, z = 3.825):
        // one cone in two solids, its two sections fitted apart, up to a micrometre from each
        // other, crossing and touching along the head. That group could not be cut
        // consistently and the screw was left apart, its walls printed across the door's.
        // Here the notch's fit bulges up to 0.8 um from the circle and the disc is a finer fit
        // of a circle a little smaller, equal or a little larger.
        for r in [3.0 - 4e-4, 3.0, 3.0 + 4e-4] {
            let disc = Region {
                outer: Contour::new(arc_cubics(
                    Point::new(5.0, 10.0),
                    r,
                    0.3,
                    0.3 + std::f64::consts::TAU,
                    7,
                )),
                holes: vec![],
            };
            let (u, ok) = union_regions_checked(vec![notched_plate(), disc], 1e-3);
            assert!(ok, "r {r}");
            assert_eq!(u.len(), 1, "r {r}");
            assert!(u[0].holes.is_empty(), "r {r}");
            let expect = 100.0 + 0.5 * std::f64::consts::PI * r * r;
            assert!(
                (u[0].area() - expect).abs() < 0.01,
                "r {r}: {}",
                u[0].area()
            );
            let off = off_plate_and_disc(&u[0].outer, r);
            assert!(off < 1e-3, "r {r}: {off}");
        }
        // A disc 10 um smaller does not touch the plate: two regions.
        let disc = Region {
            outer: Contour::new(arc_cubics(
                Point::new(5.0, 10.0),
                2.99,
                0.3,
                0.3 + std::f64::consts::TAU,
                7,
            )),
            holes: vec![],
        };
        let (u, ok) = union_regions_checked(vec![notched_plate(), disc], 1e-3);
        assert!(ok);
        assert_eq!(u.len(), 2);
    }

    #[test]
    fn a_part_half_a_micrometre_off_another_joins_it() {
        // The iPhone case's side button (Fusion 360, z = 3.275) against the phone's side: the
        // two edges 0.5 um apart, the button's corners 0.5 um off the phone's edge, which no
        // exact cut meets; the group fell back to its separate parts.
        for gap in [5e-4, -5e-4, 1.5e-3] {
            let a = rect_region(0.0, 0.0, 10.0, 10.0);
            let b = rect_region(10.0 + gap, 3.0, 12.0, 7.0);
            let (u, ok) = union_regions_checked(vec![a, b], 1e-3);
            assert!(ok, "gap {gap}");
            assert_eq!(u.len(), 1, "gap {gap}");
            assert!(u[0].holes.is_empty(), "gap {gap}");
            let expect = 100.0 + 4.0 * (2.0 - gap.max(0.0)) + 4.0 * gap.max(0.0);
            assert!(
                (u[0].area() - expect).abs() < 1e-2,
                "gap {gap}: {}",
                u[0].area()
            );
        }
        // 3 um apart (more than two fits' disagreement): two parts.
        let a = rect_region(0.0, 0.0, 10.0, 10.0);
        let b = rect_region(10.003, 3.0, 12.0, 7.0);
        assert_eq!(union_regions(vec![a, b], 1e-3).len(), 2);
    }

    #[test]
    fn three_parts_meeting_at_a_tangency_unite() {
        // The Zoo shoe's sections at z = 38.175 as the kernel cuts them: the arc part, a block
        // whose corner is the arcs' tangency point and the cusp part. The cuts at the tangency
        // left a crumb of the larger arc 0.36 um long that chained alone into a loop of no
        // area, and the group fell back to its separate parts.
        let arc =
            |c: (f64, f64), r, a0, sw| Segment::Arc(Arc::new(Point::new(c.0, c.1), r, a0, sw));
        let line = |a: (f64, f64), b: (f64, f64)| {
            Segment::line(Point::new(a.0, a.1), Point::new(b.0, b.1))
        };
        let region = |segs: Vec<Segment>| Region {
            outer: Contour::new(segs),
            holes: vec![],
        };
        let (r0, ri, r1) = (130.17754, 124.6782786859688, 130.17499999999995);
        let h = 5.49926131403119;
        let parts = vec![
            region(vec![
                arc((0.0, r0), r0, 4.71238898038469, std::f64::consts::FRAC_PI_2),
                line((r0, 130.17753999999996), (ri, r0)),
                arc((0.0, r0), ri, 0.0, -std::f64::consts::FRAC_PI_2),
                line(
                    (7.634342745798668e-15, 5.4992613140311875),
                    (-2.3913226152281478e-14, 0.0),
                ),
            ]),
            region(vec![
                line((-22.224999999999998, 0.0), (0.0, 0.0)),
                line((0.0, 0.0), (0.0, h)),
                line((0.0, h), (-22.224999999999998, h)),
                line((-22.224999999999998, h), (-22.224999999999998, 0.0)),
            ]),
            region(vec![
                line((7.970919853950333e-15, 0.0), (75.15657129175952, 0.0)),
                line(
                    (75.15657129175952, 0.0),
                    (112.73485693763924, 65.08749999999995),
                ),
                arc((0.0, r1), r1, -0.5235987755982991, -1.0471975511965974),
            ]),
        ];
        let sum: f64 = parts.iter().map(|r| r.area()).sum();
        let (u, ok) = union_regions_checked(parts, 1e-3);
        assert!(ok);
        assert_eq!(u.len(), 1);
        assert!(u[0].holes.is_empty());
        // Less the crescent where the arc part and the cusp part overlap (0.0599 mm2).
        let overlap = sum - u[0].area();
        assert!((overlap - 0.0599).abs() < 1e-3, "{overlap}");
    }

    #[test]
    fn a_cusp_along_another_parts_arc_joins_it_at_the_crossing() {
        // The Zoo shoe (z = 36.525): a part that ends in a cusp (a line tangent to its arc)
        // lies along a second part's arc of a radius 2.54 um larger, tangent to it at the
        // origin. The cusp's last 0.575 mm lies inside the second part, so the union leaves the
        // line where it crosses the larger arc. The cusp's arc and that stretch of the larger
        // arc run a micrometre apart the opposite way, and were taken for a shared boundary
        // (both dropped); the chain stopped at the crossing and the parts stayed apart.
        let (r0, r1, ri) = (130.17754, 130.175, 124.6782786859688);
        let (c0, c1) = (Point::new(0.0, r0), Point::new(0.0, r1));
        let q = std::f64::consts::FRAC_PI_2;
        // As the shoe's section has them at z = 36.525 and 38.175 (the origin and the arc's
        // start a few 1e-15 apart, which left a crumb of the larger arc 0.36 um long alone).
        for (start, x0) in [(-q, 0.0), (4.71238898038469, 7.970919853950333e-15)] {
            let a = Region {
                outer: Contour::new(vec![
                    Segment::Arc(Arc::new(c0, r0, start, q)),
                    Segment::line(Point::new(r0, r0), Point::new(ri, r0)),
                    Segment::Arc(Arc::new(c0, ri, 0.0, -q)),
                    Segment::line(Point::new(0.0, r0 - ri), Point::new(0.0, 0.0)),
                ]),
                holes: vec![],
            };
            let th = -std::f64::consts::FRAC_PI_6;
            let corner = c1 + Vec2::new(th.cos(), th.sin()) * r1;
            let foot = Point::new(corner.x - corner.y / 3f64.sqrt(), 0.0);
            let b = Region {
                outer: Contour::new(vec![
                    Segment::line(Point::new(x0, 0.0), foot),
                    Segment::line(foot, corner),
                    Segment::Arc(Arc::new(c1, r1, th, -q - th)),
                ]),
                holes: vec![],
            };
            assert!(a.outer.is_ccw() && b.outer.is_ccw());
            let (u, ok) = union_regions_checked(vec![a.clone(), b.clone()], 1e-3);
            assert!(ok);
            assert_eq!(u.len(), 1);
            // The overlap is the crescent between the arcs from -90 to -30 degrees: the width
            // (r0 - r1)(1 + sin) integrated, 0.0599 mm2.
            let overlap = a.area() + b.area() - u[0].area();
            let crescent = (r0 - r1) * r0 * (2.0 * q / 3.0 - 0.75f64.sqrt());
            assert!(
                (overlap - crescent).abs() < 0.02 * crescent,
                "{overlap} vs {crescent}"
            );
            // Every point of the result lies on an input boundary with neither input beside it
            // on its outer side.
            let on = |r: &Region, p: Point| r.outer.segments.iter().any(|g| g.distance(p) < 1e-7);
            for g in &u[0].outer.segments {
                for k in 0..=8 {
                    let t = k as f64 / 8.0;
                    let (p, d) = (g.eval(t), g.tangent(t));
                    assert!(on(&a, p) || on(&b, p), "{p:?} off both boundaries");
                    let out = p + Vec2::new(d.y, -d.x) * 1e-5;
                    assert!(
                        !inside(&a, out) && !inside(&b, out),
                        "{p:?} inside the union"
                    );
                }
            }
        }
    }
}
