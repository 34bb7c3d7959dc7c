//! Is a surface point inside a face? Decided in the face's (u, v) parameter plane.
//!
//! The face's boundary loops are sampled, mapped to (u, v) (periodic parameters unwrapped), and a
//! ray is cast from the query point along +v, -v, +u and -u: the nearest boundary crossing along
//! the rays tells the side, from the loop's orientation (the face lies to the left of its loops
//! when its normal agrees with Su x Sv, to the right otherwise). Loops that wrap around a
//! periodic direction (the top and bottom circles of a cylinder band) need no special case.

use crate::brep::surface::Surface;
use crate::brep::topology::{Face, Solid};

#[derive(Clone, Debug)]
pub struct UvBoundary {
    /// One closed polyline per loop, in (u, v).
    pub loops: Vec<Vec<(f64, f64)>>,
    /// The same samples in model space.
    pub points: Vec<Vec<truck_base::cgmath64::Point3>>,
    /// Per loop, per polyline segment (from sample i to i + 1, the last one closing the loop):
    /// does it lie on a seam, an edge the face uses twice (once each way)? The surface goes on
    /// across a seam, so a ray along the periodic direction meets its two copies at the same
    /// distance from opposite sides: seams are no boundary for the inside test.
    pub seam: Vec<Vec<bool>>,
    /// The face has no boundary but seams and VERTEX_LOOPs (a whole torus, a closed surface of
    /// revolution bounded by a pole): it is the surface's whole domain.
    pub whole: bool,
    /// The surface's parameter domain (the box of a face with no edge loop).
    pub domain: ((f64, f64), (f64, f64)),
    pub u_period: Option<f64>,
    pub v_period: Option<f64>,
    /// +1 when the face normal is Su x Sv.
    pub sign: f64,
    pub bbox: (f64, f64, f64, f64),
    /// Per loop, its index in `Face::loops` (VERTEX_LOOPs have no polyline).
    src: Vec<usize>,
    /// Per loop, its (u0, u1, v0, v1) box.
    loop_boxes: Vec<(f64, f64, f64, f64)>,
    /// [`Self::closed_loops_area`], computed once (the winding test asks it at every point).
    closed_area: Option<f64>,
}

/// Samples per edge for the boundary polyline (the polyline only classifies points that lie
/// away from the boundary; pieces are split at exact crossings before this is used).
fn edge_samples(e: &crate::brep::topology::Edge) -> usize {
    use crate::brep::curve::Curve3;
    match &e.curve {
        Curve3::Line { .. } => 8,
        Curve3::Circle { .. } | Curve3::Ellipse { .. } => {
            let turns = ((e.t1 - e.t0).abs() / std::f64::consts::TAU).max(0.05);
            (96.0 * turns).ceil() as usize
        }
        Curve3::Nurbs(n) => (n.ctrl.len() * 8).clamp(16, 2000),
        Curve3::Polyline(p) => p.len() * 4,
        Curve3::Composite(p) => p.len() * 32,
        _ => 64,
    }
}

fn unwrap_near(x: f64, prev: f64, period: Option<f64>) -> f64 {
    match period {
        Some(p) => x + ((prev - x) / p).round() * p,
        None => x,
    }
}

impl UvBoundary {
    pub fn new(solid: &Solid, face: &Face) -> UvBoundary {
        let s = &face.surface;
        let d = s.domain();
        let mut loops = Vec::new();
        let mut points = Vec::new();
        let mut seam = Vec::new();
        let mut src = Vec::new();
        let mut uses: std::collections::HashMap<usize, usize> = Default::default();
        for l in &face.loops {
            for oe in &l.edges {
                *uses.entry(oe.edge).or_default() += 1;
            }
        }
        let mut bbox = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        for (li, l) in face.loops.iter().enumerate() {
            let mut poly: Vec<(f64, f64)> = Vec::new();
            let mut pts = Vec::new();
            let mut on_seam = Vec::new();
            let mut prev: Option<(f64, f64)> = None;
            for oe in &l.edges {
                let e = &solid.edges[oe.edge];
                let n = edge_samples(e);
                let is_seam = uses.get(&oe.edge).copied().unwrap_or(0) >= 2;
                for i in 0..n {
                    let k = if oe.forward { i } else { n - i };
                    let p = e.at(k as f64 / n as f64);
                    let (mut u, mut v) = s.inverse(p, prev);
                    if prev.is_some() && stuck_at_pole(s, p, (u, v)) {
                        (u, v) = s.inverse(p, None);
                    }
                    if let Some((pu, pv)) = prev {
                        u = unwrap_near(u, pu, d.u_period);
                        v = unwrap_near(v, pv, d.v_period);
                        // Poles (sphere, cone apex): u is arbitrary there; keep it continuous.
                        if is_pole(s, p) {
                            u = pu;
                        }
                    }
                    prev = Some((u, v));
                    poly.push((u, v));
                    pts.push(p);
                    on_seam.push(is_seam);
                    bbox = (bbox.0.min(u), bbox.1.min(v), bbox.2.max(u), bbox.3.max(v));
                }
            }
            if poly.len() >= 2 {
                loops.push(poly);
                points.push(pts);
                seam.push(on_seam);
                src.push(li);
            }
        }
        let whole = seam.iter().all(|l| l.iter().all(|&x| x));
        // Loops that go round a period (the two end circles of a seamless closed tube) are each
        // unwrapped from their own start, so together they can span more than one period: the
        // face's box is one period wide in a periodic direction (the inside test wraps).
        if let Some(p) = d.u_period {
            bbox.2 = bbox.2.min(bbox.0 + p);
        }
        if let Some(p) = d.v_period {
            bbox.3 = bbox.3.min(bbox.1 + p);
        }
        if loops.is_empty() {
            // Bounded by VERTEX_LOOPs at most: the face's box is the surface's domain.
            bbox = (d.u.0, d.v.0, d.u.1, d.v.1);
        }
        // Singular points inside the face (a cone's apex, a sphere's poles) belong to its box.
        let mut uvb = UvBoundary {
            loops,
            points,
            seam,
            whole,
            domain: (d.u, d.v),
            u_period: d.u_period,
            v_period: d.v_period,
            sign: if face.same_sense { 1.0 } else { -1.0 },
            bbox,
            src,
            loop_boxes: Vec::new(),
            closed_area: None,
        };
        uvb.loop_boxes = uvb
            .loops
            .iter()
            .map(|poly| {
                poly.iter().fold(
                    (
                        f64::INFINITY,
                        f64::NEG_INFINITY,
                        f64::INFINITY,
                        f64::NEG_INFINITY,
                    ),
                    |b, q| (b.0.min(q.0), b.1.max(q.0), b.2.min(q.1), b.3.max(q.1)),
                )
            })
            .collect();
        uvb.closed_area = uvb.closed_loops_area();

        uvb.narrow_periodic_box();

        let singular: Vec<f64> = match s {
            Surface::Cone { r, tan, .. } => vec![-r / tan],
            Surface::Sphere { .. } => {
                vec![std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2]
            }
            // The axis points of a spindle torus, where major + minor cos v = 0 (v in [0, 2 pi)).
            Surface::Torus { major, minor, .. } if major.abs() < *minor => {
                let vp = (-major / minor).acos();
                vec![vp, std::f64::consts::TAU - vp]
            }
            _ => vec![],
        };
        for vs in singular {
            let (b0, b1) = (uvb.bbox.1, uvb.bbox.3);
            if !(b0.is_finite() && b1.is_finite()) || (vs >= b0 && vs <= b1) {
                continue;
            }
            // Just off the singular point, towards the face.
            let towards = if vs < b0 { 1.0 } else { -1.0 };
            let probe = vs + towards * 1e-6 * (1.0 + (b1 - b0).abs());
            let um = 0.5 * (uvb.bbox.0 + uvb.bbox.2);
            if uvb.contains(um, probe) == Some(true) {
                uvb.bbox.1 = uvb.bbox.1.min(vs);
                uvb.bbox.3 = uvb.bbox.3.max(vs);
            }
        }
        uvb
    }

    /// In a periodic direction, the box is the period less the widest stretch outside the face
    /// with no boundary sample in it. Loops that each go round the other period (the two end
    /// circles of a bent tube: a torus band between two meridians) are unwrapped each from its
    /// own start, and the box between their extremes can be the band's complement (a
    /// choke's lead: the box held the 296 degrees the face leaves out and the grid that seeds
    /// its closed sections never saw the face).
    fn narrow_periodic_box(&mut self) {
        if self.whole || self.loops.is_empty() {
            return;
        }
        for k in 0..2 {
            let Some(p) = (if k == 0 { self.u_period } else { self.v_period }) else {
                continue;
            };
            let (lo, hi) = if k == 0 {
                (self.bbox.0, self.bbox.2)
            } else {
                (self.bbox.1, self.bbox.3)
            };
            if !(lo.is_finite() && hi.is_finite()) {
                continue;
            }
            let mut xs: Vec<f64> = self
                .loops
                .iter()
                .flatten()
                .map(|q| (if k == 0 { q.0 } else { q.1 } - lo).rem_euclid(p))
                .collect();
            xs.sort_by(f64::total_cmp);
            // Gaps between consecutive samples round the period: (start, length).
            let mut gaps: Vec<(f64, f64)> = xs
                .windows(2)
                .map(|w| (w[0], w[1] - w[0]))
                .chain(std::iter::once((
                    xs[xs.len() - 1],
                    xs[0] + p - xs[xs.len() - 1],
                )))
                .filter(|g| g.1 > 1e-6 * p)
                .collect();
            gaps.sort_by(|a, b| b.1.total_cmp(&a.1));
            let other = if k == 0 {
                0.5 * (self.bbox.1 + self.bbox.3)
            } else {
                0.5 * (self.bbox.0 + self.bbox.2)
            };
            for &(g0, len) in gaps.iter().take(3) {
                let mid = lo + g0 + 0.5 * len;
                let probe = if k == 0 {
                    self.contains(mid, other)
                } else {
                    self.contains(other, mid)
                };
                if probe != Some(false) {
                    continue;
                }
                // The face runs from the gap's end round to its start.
                let width = p - len;
                if width < (hi - lo) - 1e-9 * p {
                    let a = lo + (g0 + len).rem_euclid(p);
                    if k == 0 {
                        self.bbox.0 = a;
                        self.bbox.2 = a + width;
                    } else {
                        self.bbox.1 = a;
                        self.bbox.3 = a + width;
                    }
                }
                break;
            }
        }
    }

    /// (u, v) of the boundary sample nearest to `p`: a starting point for Newton.
    pub fn hint(&self, p: truck_base::cgmath64::Point3) -> Option<(f64, f64)> {
        use truck_base::cgmath64::InnerSpace;
        let mut best: Option<((f64, f64), f64)> = None;
        for (l, pts) in self.points.iter().enumerate() {
            for (i, q) in pts.iter().enumerate() {
                let d = (q - p).magnitude2();
                if best.is_none_or(|b| d < b.1) {
                    best = Some((self.loops[l][i], d));
                }
            }
        }
        best.map(|b| b.0)
    }

    /// Inside test for a point given in (u, v). None when no ray meets the boundary.
    pub fn contains(&self, u: f64, v: f64) -> Option<bool> {
        if self.whole {
            // Inside the domain in the directions that do not wrap around.
            let ((u0, u1), (v0, v1)) = self.domain;
            let tol = 1e-9;
            let ok_u = self.u_period.is_some()
                || (u >= u0 - tol * (1.0 + u0.abs()) && u <= u1 + tol * (1.0 + u1.abs()));
            let ok_v = self.v_period.is_some()
                || (v >= v0 - tol * (1.0 + v0.abs()) && v <= v1 + tol * (1.0 + v1.abs()));
            return Some(ok_u && ok_v);
        }
        if let Some(x) = self.cast_all(u, v, true) {
            return Some(x);
        }
        // Only seams in every direction (a torus with a hole that no ray through the point
        // meets): the seams bound the face's fundamental box, so cast within that box without
        // going round the periods.
        if !self.seam.iter().any(|l| l.iter().any(|&x| x)) {
            return None;
        }
        let (b0, b1, b2, b3) = self.bbox;
        let into = |x: f64, lo: f64, hi: f64, p: Option<f64>| match p {
            Some(p) if x < lo || x > hi => lo + (x - lo).rem_euclid(p),
            _ => x,
        };
        self.cast_all(
            into(u, b0, b2, self.u_period),
            into(v, b1, b3, self.v_period),
            false,
        )
    }

    fn cast_all(&self, u: f64, v: f64, wrap: bool) -> Option<bool> {
        // (distance along the ray, inside?) of the nearest crossing per direction.
        let mut best: Option<(f64, bool)> = None;
        for dir in 0..4 {
            if let Some(hit) = self.cast(u, v, dir, wrap)
                && best.is_none_or(|b| hit.0 < b.0)
            {
                best = Some(hit);
            }
            // Prefer the v rays; only fall back on u rays when they found nothing.
            if dir == 1 && best.is_some() {
                break;
            }
        }
        if best.is_some() || !wrap {
            return best.map(|b| b.1);
        }
        // No ray met the boundary: a face on a sphere or a cone whose loops all close in the
        // parameter plane (a sphere with a hole, seen from a point whose meridian and parallel
        // miss it).
        self.winding_inside(u, v)
    }

    /// Inside test by winding numbers, for faces whose loops all close in (u, v) without going
    /// round a period: a loop that runs counter-clockwise (face normal up) holds face inside it,
    /// a clockwise one a hole; where the loops' signed areas add up to less than zero the face
    /// has no outer loop and holds everything outside its holes.
    fn winding_inside(&self, u: f64, v: f64) -> Option<bool> {
        if self.loops.is_empty() {
            return None;
        }
        let area = self.closed_area?;
        let mut total = 0i64;
        for (poly, &(u0, u1, v0, v1)) in self.loops.iter().zip(&self.loop_boxes) {
            // The copies of the point, a period apart, that can lie in the loop's box.
            let shifts = |x: f64, lo: f64, hi: f64, p: Option<f64>| match p {
                Some(p) => {
                    let k0 = ((lo - x) / p).floor() as i64;
                    let k1 = ((hi - x) / p).ceil() as i64;
                    (k0, k1.min(k0 + 4), p)
                }
                None => (0, 0, 0.0),
            };
            let (ku0, ku1, pu) = shifts(u, u0, u1, self.u_period);
            let (kv0, kv1, pv) = shifts(v, v0, v1, self.v_period);
            for ku in ku0..=ku1 {
                for kv in kv0..=kv1 {
                    total += winding(poly, u + ku as f64 * pu, v + kv as f64 * pv);
                }
            }
        }
        let base = if area * self.sign < 0.0 { 1 } else { 0 };
        Some(base + total * self.sign as i64 == 1)
    }

    /// Do the face's loops, all closing in (u, v) (none goes round a period or runs along a
    /// seam), hold it on the wrong side: their signed areas add up to clearly less than zero
    /// times the sign? For a face on a surface that cannot hold it outside its loops, that is
    /// a face whose normal or loops the writer turned (see `orient_face_loops` in slice).
    pub fn turned_against_loops(&self) -> bool {
        if self.whole || self.loops.is_empty() || self.seam.iter().flatten().any(|&x| x) {
            return false;
        }
        let Some(area) = self.closed_area else {
            return false;
        };
        let (u0, v0, u1, v1) = self.bbox;
        let bx = (u1 - u0) * (v1 - v0);
        // Loops that lie along one line of a finite domain (a B-spline closed in u without a
        // period, its boundary all at u = 0: a Switchwire pinion) enclose no area to judge by.
        let ((du0, du1), (dv0, dv1)) = self.domain;
        let thin = |a: f64, b: f64, d: f64| d.is_finite() && b - a < 1e-6 * d;
        if thin(u0, u1, du1 - du0) || thin(v0, v1, dv1 - dv0) {
            return false;
        }
        // Nor do loops with an edge that maps to one point of a finite domain (a PARTsolutions
        // DC jack's rational patches: two of three sides at (pi / 2, 1), the third along v = 1).
        let diag = (du1 - du0).hypot(dv1 - dv0);
        if diag.is_finite() {
            let collapsed = self.loops.iter().any(|l| {
                let mut run = 0;
                l.windows(2).any(|w| {
                    let same = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1) < 1e-9 * diag;
                    run = if same { run + 1 } else { 0 };
                    run >= 3
                })
            });
            if collapsed {
                return false;
            }
        }
        bx.is_finite() && bx > 0.0 && 0.5 * area * self.sign < -1e-6 * bx
    }

    /// Twice the loops' summed signed area in (u, v), or None when a loop does not come back to
    /// its start (it goes round a period).
    fn closed_loops_area(&self) -> Option<f64> {
        let mut area = 0.0;
        for poly in &self.loops {
            let n = poly.len();
            let (f, l) = (poly[0], poly[n - 1]);
            let round =
                |a: f64, b: f64, p: Option<f64>| p.is_some_and(|p| ((a - b) / p).round() != 0.0);
            if round(f.0, l.0, self.u_period) || round(f.1, l.1, self.v_period) {
                return None;
            }
            for i in 0..n {
                let (a, b) = (poly[i], poly[(i + 1) % n]);
                area += a.0 * b.1 - b.0 * a.1;
            }
        }
        Some(area)
    }

    /// The face loops (indices into `Face::loops`) that run along a seam, an edge the face uses
    /// twice, with both sides of it outside the face. The surface goes on across a seam, so a
    /// face always lies on both sides of one: such a loop is reversed. OCCT writes them (a
    /// fillet band on a torus, bounded by its two circles and the seam twice, with a FACE_BOUND
    /// orientation that only its pcurves put right) and reads them back by fixing the wire's
    /// orientation; see [`crate::slice::PreparedSolid::new`].
    pub fn inverted_seam_loops(&self) -> Vec<usize> {
        let mut out = Vec::new();
        if self.whole {
            return out;
        }
        let size = (self.bbox.2 - self.bbox.0).max(self.bbox.3 - self.bbox.1);
        if !size.is_finite() {
            return out;
        }
        for l in 0..self.loops.len() {
            let n = self.loops[l].len();
            let seam = &self.seam[l];
            // The longest run of seam segments decides at its middle (both sides outside:
            // turned), and any other run with the face on a side vetoes: a Fusion 360 cylinder
            // face runs down its seam, down and back up a slit along it and round a lobe, and
            // the slit's run alone (both sides outside) turned the face into its complement.
            let Some(first) = (0..n).find(|&i| !seam[i]) else {
                continue;
            };
            // (run length, its vote) of the longest run, which must say turned; any run with
            // the face beside it keeps the loop.
            let mut longest = (0usize, false);
            let mut kept = false;
            let mut k = 0;
            while k < n {
                let i = (first + k) % n;
                if !seam[i] {
                    k += 1;
                    continue;
                }
                let mut len = 0;
                while k + len < n && seam[(first + k + len) % n] {
                    len += 1;
                }
                let mid = (first + k + len - 1 - len / 2) % n;
                k += len;
                let (a, b) = (self.loops[l][mid], self.loops[l][(mid + 1) % n]);
                let (du, dv) = (b.0 - a.0, b.1 - a.1);
                let step = (du * du + dv * dv).sqrt();
                if step == 0.0 || step > 0.5 * size {
                    if len > longest.0 {
                        longest = (len, false);
                    }
                    continue;
                }
                let (mu, mv) = (0.5 * (a.0 + b.0), 0.5 * (a.1 + b.1));
                let eps = 1e-5 * size.max(1e-9);
                let (nu, nv) = (-dv / step * eps, du / step * eps);
                let left = self.cast_all(mu + nu, mv + nv, true);
                let right = self.cast_all(mu - nu, mv - nv, true);
                let turned = left == Some(false) && right == Some(false);
                kept |= left.is_some() && right.is_some() && !turned;
                if len > longest.0 {
                    longest = (len, turned);
                }
            }
            if longest.1 && !kept {
                out.push(self.src[l]);
            }
        }
        out
    }

    fn cast(&self, u: f64, v: f64, dir: usize, wrap: bool) -> Option<(f64, bool)> {
        let along_v = dir < 2;
        let sgn = if dir.is_multiple_of(2) { 1.0 } else { -1.0 };
        // Coordinates: a = across the ray, b = along the ray.
        let (qa, qb) = if along_v { (u, v) } else { (v, u) };
        let (pa, pb) = if along_v {
            (self.u_period, self.v_period)
        } else {
            (self.v_period, self.u_period)
        };
        let mut best: Option<(f64, bool)> = None;
        for (poly, seam) in self.loops.iter().zip(&self.seam) {
            let n = poly.len();
            for i in 0..n {
                if wrap && seam[i] && pb.is_some() {
                    continue;
                }
                let (a0, b0) = if along_v {
                    poly[i]
                } else {
                    (poly[i].1, poly[i].0)
                };
                let (mut a1, mut b1) = if along_v {
                    poly[(i + 1) % n]
                } else {
                    (poly[(i + 1) % n].1, poly[(i + 1) % n].0)
                };
                if i + 1 == n {
                    // The closing step of a loop that wraps around a periodic direction (a circle
                    // bounding a cylinder or torus band) goes on across the period, not back.
                    if let Some(p) = pa {
                        a1 += ((a0 - a1) / p).round() * p;
                    }
                    if let Some(p) = pb {
                        b1 += ((b0 - b1) / p).round() * p;
                    }
                }
                if a0 == a1 {
                    continue;
                }
                // Shift the query across by whole periods into the segment's span.
                let (lo, hi) = (a0.min(a1), a0.max(a1));
                // (No Vec: this runs per boundary step and ray, at every inside test.)
                let (k0, k1, step) = match pa.filter(|_| wrap) {
                    Some(p) => {
                        let k0 = ((lo - qa) / p).ceil() as i64;
                        let k1 = ((hi - qa) / p).floor() as i64;
                        if k1 - k0 > 4 {
                            continue;
                        }
                        (k0, k1, p)
                    }
                    None => (0, 0, 0.0),
                };
                for k in k0..=k1 {
                    let qa2 = if step == 0.0 {
                        qa
                    } else {
                        qa + k as f64 * step
                    };
                    // half-open rule to count a vertex once
                    if !((a0 <= qa2 && qa2 < a1) || (a1 <= qa2 && qa2 < a0)) {
                        continue;
                    }
                    let lam = (qa2 - a0) / (a1 - a0);
                    let bh = b0 + lam * (b1 - b0);
                    let mut dist = (bh - qb) * sgn;
                    if let Some(p) = pb.filter(|_| wrap) {
                        dist = dist.rem_euclid(p);
                    }
                    if dist <= 0.0 {
                        continue;
                    }
                    // Which side of the oriented segment is the query on? In (u, v):
                    let (du, dv, qu, qv) = if along_v {
                        (a1 - a0, b1 - b0, qa2 - a0, (bh - dist * sgn) - b0)
                    } else {
                        (b1 - b0, a1 - a0, (bh - dist * sgn) - b0, qa2 - a0)
                    };
                    let cross = du * qv - dv * qu;
                    let inside = cross * self.sign > 0.0;
                    if best.is_none_or(|bb| dist < bb.0) {
                        best = Some((dist, inside));
                    }
                }
            }
        }
        best
    }
}

/// Winding number of the closed polyline `poly` around (u, v).
fn winding(poly: &[(f64, f64)], u: f64, v: f64) -> i64 {
    let n = poly.len();
    let mut w = 0;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let side = (b.0 - a.0) * (v - a.1) - (u - a.0) * (b.1 - a.1);
        if a.1 <= v {
            if b.1 > v && side > 0.0 {
                w += 1;
            }
        } else if b.1 <= v && side < 0.0 {
            w -= 1;
        }
    }
    w
}

/// Is `p` at a singular point of the parametrisation (sphere pole, cone apex)?
/// Did the projection of `p` from the previous sample's (u, v) stop at `uv`, a point where
/// the free-form surface's parametrisation degenerates (Su x Sv vanishes), away from `p`? From
/// there Newton cannot leave: a SolidWorks bearing ball's hemisphere is a bicubic patch with
/// two sides collapsed to points of its rim, and every sample of the rim's second half came out
/// at the corner where the first half ended (the face read as half its square, its top missed).
fn stuck_at_pole(s: &Surface, p: truck_base::cgmath64::Point3, uv: (f64, f64)) -> bool {
    use truck_base::cgmath64::InnerSpace;
    if !matches!(s, Surface::Nurbs(_)) {
        return false;
    }
    let (q, su, sv) = s.ders(uv.0, uv.1);
    let scale = su.magnitude().max(sv.magnitude());
    (q - p).magnitude() > 1e-6 * (1.0 + scale) && su.cross(sv).magnitude() <= 1e-6 * scale * scale
}

fn is_pole(s: &Surface, p: truck_base::cgmath64::Point3) -> bool {
    use truck_base::cgmath64::InnerSpace;
    match s {
        Surface::Sphere { f, r } => {
            let l = f.local(p);
            (l.x * l.x + l.y * l.y).sqrt() < 1e-9 * r.max(1.0)
        }
        Surface::Cone { f, r, tan } => {
            let apex = f.o + f.z * (-r / tan);
            (p - apex).magnitude() < 1e-9
        }
        // A spindle torus meets its axis at two points, the tips of the lemon and the dimples
        // of the apple.
        Surface::Torus { f, major, minor } if major.abs() < *minor => {
            let l = f.local(p);
            (l.x * l.x + l.y * l.y).sqrt() < 1e-9 * minor.max(1.0)
        }
        // A profile that ends on the axis (the tip of an ogive, the top of a dome).
        Surface::Revolution { axis, .. } => {
            let l = axis.local(p);
            (l.x * l.x + l.y * l.y).sqrt() < 1e-9 * (1.0 + l.z.abs())
        }
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A face's boundary of one loop through `poly` in the unit domain, normal Su x Sv.
    fn boundary(poly: Vec<(f64, f64)>) -> UvBoundary {
        let n = poly.len();
        let bbox = poly.iter().fold(
            (
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ),
            |b, q| (b.0.min(q.0), b.1.min(q.1), b.2.max(q.0), b.3.max(q.1)),
        );
        let mut b = UvBoundary {
            loops: vec![poly],
            points: vec![Vec::new()],
            seam: vec![vec![false; n]],
            whole: false,
            domain: ((0.0, 1.0), (0.0, 1.0)),
            u_period: None,
            v_period: None,
            sign: 1.0,
            bbox,
            src: vec![0],
            loop_boxes: Vec::new(),
            closed_area: None,
        };
        b.closed_area = b.closed_loops_area();
        b
    }

    #[test]
    fn loops_are_judged_by_their_area_unless_they_enclose_nothing() {
        let cw = vec![(0.2, 0.2), (0.2, 0.8), (0.8, 0.8), (0.8, 0.2)];
        assert!(boundary(cw.clone()).turned_against_loops());
        assert!(!boundary(cw.iter().rev().copied().collect()).turned_against_loops());
        // One side mapped to one point (a DC jack's rational patch), or every side along
        // u = 0 (switchwire_pinion's three-sided patches): not judged.
        let collapsed = vec![
            (0.2, 0.2),
            (0.2, 0.8),
            (0.8, 0.8),
            (0.8, 0.8),
            (0.8, 0.8),
            (0.8, 0.8),
            (0.8, 0.2),
        ];
        assert!(!boundary(collapsed).turned_against_loops());
        let along = vec![(0.0, 0.1), (1e-9, 0.9), (0.0, 0.5), (2e-9, 0.3)];
        assert!(!boundary(along).turned_against_loops());
    }

    /// A planar patch over [0, 1]^2 whose side u = 0 is one point A (a bilinear B-spline with
    /// two corner points at A), bounded by the triangle C -> A -> B -> C. The rim's samples
    /// after A are projected from A's (u, v), where Su x Sv vanishes: each must come out at
    /// its own point of the patch (they stayed at the corner where the loop reached A, and
    /// the face was read as part of its square: a SolidWorks bearing ball's top was missed).
    #[test]
    fn a_boundary_leaving_a_pole_is_projected_where_it_runs() {
        use crate::brep::topology::{Edge, Loop};
        use truck_base::cgmath64::{InnerSpace, Point3};
        let (a, b, c) = (
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(2.0, -1.0, 0.5),
            Point3::new(2.0, 1.5, 0.5),
        );
        let h = |p: Point3| [p.x, p.y, p.z, 1.0];
        let surface = Surface::bilinear(vec![h(a), h(a), h(b), h(c)]);
        let edges = vec![
            Edge::line(c, a, c, a),
            Edge::line(a, b, a, b),
            Edge::line(b, c, b, c),
        ];
        let face = Face {
            id: 7,
            surface: surface.clone(),
            same_sense: true,
            loops: vec![Loop::of_edges(1, 3)],
        };
        let solid = Solid::of_face(face.clone(), edges);
        let uvb = UvBoundary::new(&solid, &face);
        let mut worst: f64 = 0.0;
        for (poly, pts) in uvb.loops.iter().zip(&uvb.points) {
            for (&(u, v), &p) in poly.iter().zip(pts) {
                worst = worst.max((surface.eval(u, v) - p).magnitude());
            }
        }
        assert!(worst < 1e-9, "a rim sample {worst} mm off its (u, v)");
        // Inside: the patch's middle (u, v) = (0.5, 0.2) is in the face.
        assert_eq!(uvb.contains(0.5, 0.2), Some(true));
    }

    /// A band once round a tube (u periodic, period 1), its loop up the seam at u = 1, along the
    /// top, down the seam at u = 0 and on down a slit below the band and back (seam segments
    /// too, the longest run's middle). The slit has both sides outside, the seam at u = 1 has
    /// the band on both: the loop is not turned (a Fusion 360 cylinder face whose slit alone
    /// decided turned it into its complement). Written the other way round it is turned.
    #[test]
    fn a_seam_loop_is_turned_only_if_every_seam_run_has_both_sides_outside() {
        // Sides from corner to corner in steps of 0.1, each flagged seam or not.
        let band = |corners: &[(f64, f64, bool)]| {
            let (mut poly, mut seam) = (Vec::new(), Vec::new());
            for w in corners.windows(2) {
                let ((u0, v0, on), (u1, v1, _)) = (w[0], w[1]);
                let n = (((u1 - u0).abs() + (v1 - v0).abs()) / 0.1).round() as usize;
                for k in 0..n {
                    let t = k as f64 / n as f64;
                    poly.push((u0 + (u1 - u0) * t, v0 + (v1 - v0) * t));
                    seam.push(on);
                }
            }
            let mut b = boundary(poly);
            b.seam = vec![seam];
            b.u_period = Some(1.0);
            b.domain = ((0.0, 1.0), (-1.0, 1.0));
            b.closed_area = b.closed_loops_area();
            b
        };
        let slit = [
            (0.0, 0.0, false),
            (1.0, 0.0, true),
            (1.0, 1.0, false),
            (0.0, 1.0, true),
            (0.0, 0.0, true),
            (0.0, -1.5, true),
            (0.0, 0.0, false),
        ];
        assert!(band(&slit).inverted_seam_loops().is_empty());
        // The band without its slit, turned: both seams have it on neither side.
        let turned = [
            (0.0, 1.0, false),
            (1.0, 1.0, true),
            (1.0, 0.0, false),
            (0.0, 0.0, true),
            (0.0, 1.0, false),
        ];
        assert_eq!(band(&turned).inverted_seam_loops(), vec![0]);
    }
}
