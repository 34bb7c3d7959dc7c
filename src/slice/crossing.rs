//! Where the edges of a solid cross a horizontal plane.
//!
//! Crossings are computed once per edge and layer and shared by the two faces that use the edge,
//! so adjacent faces' section pieces meet at the very same point and stitch topologically.

use crate::brep::curve::Curve3;
use crate::brep::topology::Edge;
use truck_base::cgmath64::{InnerSpace, Point3, Vector3};

/// Samples of z along an edge, to bracket roots quickly.
#[derive(Clone, Debug)]
pub struct ZProfile {
    /// Curve parameters from t0 to t1 (possibly decreasing).
    pub ts: Vec<f64>,
    pub zs: Vec<f64>,
    pub zmin: f64,
    pub zmax: f64,
}

/// One crossing of an edge with the plane.
#[derive(Clone, Copy, Debug)]
pub struct Crossing {
    pub edge: usize,
    /// Curve parameter.
    pub t: f64,
    /// Position along the edge, 0 at its start, 1 at its end.
    pub s: f64,
    pub p: Point3,
    /// Edge direction (d/ds), start to end.
    pub dir: Vector3,
}

fn samples_for(curve: &Curve3) -> usize {
    match curve {
        Curve3::Line { .. } => 1,
        Curve3::Circle { .. } | Curve3::Ellipse { .. } => 8,
        Curve3::Nurbs(n) => (n.ctrl.len() * 6).clamp(8, 4000),
        Curve3::Polyline(p) => p.len(),
        Curve3::Composite(p) => p.len() * 16,
        _ => 32,
    }
}

impl ZProfile {
    pub fn new(e: &Edge) -> ZProfile {
        let n = samples_for(&e.curve);
        let mut ts = Vec::with_capacity(n + 1);
        let mut zs = Vec::with_capacity(n + 1);
        for i in 0..=n {
            let t = e.t0 + (e.t1 - e.t0) * i as f64 / n as f64;
            ts.push(t);
            zs.push(e.curve.eval(t).z);
        }
        let (mut zmin, mut zmax) = zs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| (a.min(*z), b.max(*z)));
        // Conics bulge between samples: use their exact z range.
        if let Curve3::Circle { f, r } = &e.curve {
            let amp = *r * (f.x.z * f.x.z + f.y.z * f.y.z).sqrt();
            zmin = zmin.min(f.o.z - amp);
            zmax = zmax.max(f.o.z + amp);
        } else if let Curve3::Ellipse { f, a, b } = &e.curve {
            let amp = ((a * f.x.z).powi(2) + (b * f.y.z).powi(2)).sqrt();
            zmin = zmin.min(f.o.z - amp);
            zmax = zmax.max(f.o.z + amp);
        } else if let Curve3::Nurbs(nc) = &e.curve {
            // The control polygon bounds the curve.
            for c in &nc.ctrl {
                let z = c[2] / c[3];
                zmin = zmin.min(z);
                zmax = zmax.max(z);
            }
        } else if !matches!(e.curve, Curve3::Line { .. } | Curve3::Polyline(_)) {
            let pad = (zmax - zmin).abs() * 0.1 + 1e-6;
            zmin -= pad;
            zmax += pad;
        }
        ZProfile { ts, zs, zmin, zmax }
    }
}

/// All crossings of edge `idx` with z = h, in order along the edge. Tangential touches (no sign
/// change) are not crossings.
pub fn edge_crossings(idx: usize, e: &Edge, prof: &ZProfile, h: f64, out: &mut Vec<Crossing>) {
    if h < prof.zmin || h > prof.zmax {
        return;
    }
    let len = e.t1 - e.t0;
    let mut push = |t: f64| {
        let (p, d1, _) = e.curve.eval2(t);
        let s = if len != 0.0 { (t - e.t0) / len } else { 0.0 };
        if !(0.0..=1.0).contains(&s) {
            return;
        }
        out.push(Crossing { edge: idx, t, s, p, dir: d1 * len });
    };
    match &e.curve {
        Curve3::Line { o, d } => {
            if d.z != 0.0 {
                push((h - o.z) / d.z);
            }
        }
        Curve3::Circle { .. } | Curve3::Ellipse { .. } => {
            // z(t) = oz + A cos t + B sin t
            let (f, a, b) = match &e.curve {
                Curve3::Circle { f, r } => (f, *r, *r),
                Curve3::Ellipse { f, a, b } => (f, *a, *b),
                _ => unreachable!(),
            };
            let ca = a * f.x.z;
            let cb = b * f.y.z;
            let amp = (ca * ca + cb * cb).sqrt();
            if amp < 1e-300 {
                return;
            }
            let c = (h - f.o.z) / amp;
            if !(-1.0..=1.0).contains(&c) {
                return;
            }
            let phi = cb.atan2(ca);
            let d = c.acos();
            let mut roots: Vec<f64> = Vec::new();
            for base in [phi + d, phi - d] {
                // into the edge's range
                let (lo, hi) = if e.t1 >= e.t0 { (e.t0, e.t1) } else { (e.t1, e.t0) };
                let mut t = base;
                let tau = std::f64::consts::TAU;
                t += ((lo - t) / tau).ceil() * tau;
                while t <= hi {
                    roots.push(t);
                    t += tau;
                }
            }
            if d.abs() < 1e-9 {
                // tangential touch (plane at the top or bottom of the conic)
                return;
            }
            let mut keyed: Vec<(f64, f64)> = roots.into_iter().map(|t| ((t - e.t0) / len, t)).collect();
            keyed.sort_by(|x, y| x.0.total_cmp(&y.0));
            keyed.dedup_by(|x, y| (x.0 - y.0).abs() < 1e-12);
            for (_, t) in keyed {
                push(t);
            }
        }
        _ => {
            for i in 0..prof.ts.len() - 1 {
                let (za, zb) = (prof.zs[i] - h, prof.zs[i + 1] - h);
                if za == 0.0 {
                    if i > 0 && (prof.zs[i - 1] - h) * zb < 0.0 {
                        push(prof.ts[i]);
                    }
                    continue;
                }
                if za * zb < 0.0 {
                    push(refine_root(&e.curve, prof.ts[i], prof.ts[i + 1], za, zb, h));
                }
            }
        }
    }
}

/// Root of z(t) = h in a bracket: Newton guarded by bisection.
pub fn refine_root(c: &Curve3, mut a: f64, mut b: f64, mut fa: f64, _fb: f64, h: f64) -> f64 {
    let mut t = 0.5 * (a + b);
    for _ in 0..100 {
        let (p, d, _) = c.eval2(t);
        let f = p.z - h;
        if f == 0.0 {
            return t;
        }
        if (f < 0.0) == (fa < 0.0) {
            a = t;
            fa = f;
        } else {
            b = t;
        }
        let nt = if d.z != 0.0 { t - f / d.z } else { f64::NAN };
        let next = if nt.is_finite() && (nt - a) * (nt - b) < 0.0 { nt } else { 0.5 * (a + b) };
        if (next - t).abs() <= 1e-15 * (1.0 + t.abs()) || (b - a).abs() <= 1e-15 * (1.0 + t.abs()) {
            return next;
        }
        t = next;
    }
    t
}

/// Unit tangent of a crossing's edge, for orientation tests.
pub fn unit(v: Vector3) -> Vector3 {
    let m = v.magnitude();
    if m > 0.0 { v / m } else { v }
}
