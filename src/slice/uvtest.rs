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
    pub u_period: Option<f64>,
    pub v_period: Option<f64>,
    /// +1 when the face normal is Su x Sv.
    pub sign: f64,
    pub bbox: (f64, f64, f64, f64),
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
        let mut bbox = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        for l in &face.loops {
            let mut poly: Vec<(f64, f64)> = Vec::new();
            let mut pts = Vec::new();
            let mut prev: Option<(f64, f64)> = None;
            for oe in &l.edges {
                let e = &solid.edges[oe.edge];
                let n = edge_samples(e);
                for i in 0..n {
                    let k = if oe.forward { i } else { n - i };
                    let p = e.at(k as f64 / n as f64);
                    let (mut u, mut v) = s.inverse(p, prev);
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
                    bbox = (bbox.0.min(u), bbox.1.min(v), bbox.2.max(u), bbox.3.max(v));
                }
            }
            if poly.len() >= 2 {
                loops.push(poly);
                points.push(pts);
            }
        }
        // Singular points inside the face (a cone's apex, a sphere's poles) belong to its box.
        let mut uvb = UvBoundary {
            loops,
            points,
            u_period: d.u_period,
            v_period: d.v_period,
            sign: if face.same_sense { 1.0 } else { -1.0 },
            bbox,
        };
        let singular: Vec<f64> = match s {
            Surface::Cone { r, tan, .. } => vec![-r / tan],
            Surface::Sphere { .. } => {
                vec![std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2]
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
        if self.loops.is_empty() {
            return None;
        }
        // (distance along the ray, inside?) of the nearest crossing per direction.
        let mut best: Option<(f64, bool)> = None;
        for dir in 0..4 {
            if let Some(hit) = self.cast(u, v, dir)
                && best.is_none_or(|b| hit.0 < b.0)
            {
                best = Some(hit);
            }
            // Prefer the v rays; only fall back on u rays when they found nothing.
            if dir == 1 && best.is_some() {
                break;
            }
        }
        best.map(|b| b.1)
    }

    /// dir: 0 +v, 1 -v, 2 +u, 3 -u.
    fn cast(&self, u: f64, v: f64, dir: usize) -> Option<(f64, bool)> {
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
        for poly in &self.loops {
            let n = poly.len();
            for i in 0..n {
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
                let shifts: Vec<f64> = match pa {
                    Some(p) => {
                        let k0 = ((lo - qa) / p).ceil() as i64;
                        let k1 = ((hi - qa) / p).floor() as i64;
                        if k1 - k0 > 4 {
                            continue;
                        }
                        (k0..=k1).map(|k| qa + k as f64 * p).collect()
                    }
                    None => vec![qa],
                };
                for qa2 in shifts {
                    // half-open rule to count a vertex once
                    if !((a0 <= qa2 && qa2 < a1) || (a1 <= qa2 && qa2 < a0)) {
                        continue;
                    }
                    let lam = (qa2 - a0) / (a1 - a0);
                    let bh = b0 + lam * (b1 - b0);
                    let mut dist = (bh - qb) * sgn;
                    if let Some(p) = pb {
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

/// Is `p` at a singular point of the parametrisation (sphere pole, cone apex)?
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
        _ => false,
    }
}
