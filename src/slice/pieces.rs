//! Section pieces of one face at one height, for the faces whose section has an exact form:
//! lines (planes, horizontal cylinders), circles (surfaces of revolution about a vertical axis,
//! spheres), profile curves (vertical extrusions) and ellipses (tilted cylinders, as cubics
//! within a closed-form bound; tilted cones steeper than their generators, fitted to the exact
//! conic).
//!
//! The untrimmed section (a whole circle, an infinite line, the whole profile) is split at the
//! face's boundary crossings; a piece between two crossings lies in the face when the first one
//! enters it. A boundary edge enters the face (in the section's direction of travel, material on
//! the left) exactly where the loop runs downwards: with t = z x n and m = n x e, t . m = -e_z.
//! When the crossings do not alternate (a defect of the file or a missed crossing), each piece is
//! classified by a point-in-face test at its middle instead.

use super::face::PreparedFace;
use super::profile::{profile_segments, project_xy};
use crate::brep::curve::Curve3;
use crate::brep::surface::Surface;
use crate::brep::topology::{Face, Solid};
use crate::geom2d::{Arc, Point, Segment};
use std::f64::consts::{PI, TAU};
use truck_base::cgmath64::{InnerSpace, Point3, Vector3};

/// A boundary crossing as seen from one face.
#[derive(Clone, Copy, Debug)]
pub struct FaceCrossing {
    /// Index into the layer's crossing list (shared with the neighbouring face).
    pub id: usize,
    pub p: Point3,
    pub entering: bool,
    /// Tangent of the crossing's edge there (not normalised; vertical for a crossing in the gap
    /// between a curve's end and its vertex).
    pub dir: Vector3,
    /// The vertex, for a crossing in the gap between a curve's end and its vertex
    /// ([`super::crossing::Crossing::in_gap`]).
    pub gap: Option<Point3>,
}

/// A directed piece of section (material on its left).
#[derive(Clone, Debug)]
pub struct Piece {
    pub segs: Vec<Segment>,
    /// Crossing ids at the ends; None for a closed piece (a whole circle, a closed trace).
    pub start: Option<usize>,
    pub end: Option<usize>,
    /// STEP id of the face.
    pub face: u64,
}

pub struct FaceCtx<'a> {
    pub solid: &'a Solid,
    pub face: &'a Face,
    pub pf: &'a PreparedFace,
    pub h: f64,
    pub tol: f64,
}

#[cfg(test)]
impl<'a> FaceCtx<'a> {
    /// The context of a one-face solid's face (`Solid::of_face`) at height `h`, tolerance 1 um.
    pub fn lone(solid: &'a Solid, pf: &'a PreparedFace, h: f64) -> FaceCtx<'a> {
        FaceCtx {
            solid,
            face: solid.faces().next().expect("one face"),
            pf,
            h,
            tol: 1e-3,
        }
    }
}

impl FaceCtx<'_> {
    /// Point-in-face test of a point on the surface at the section height.
    pub fn inside(&self, p: Point3, hint: Option<(f64, f64)>) -> Option<bool> {
        let uvb = self.pf.uv(self.solid, self.face);
        // A face bounded by no edge loop (a whole sphere or torus, at most a VERTEX_LOOP) is its
        // whole surface.
        if uvb.loops.is_empty() {
            return Some(true);
        }
        let (u, v) = self.face.surface.inverse(p, hint);
        uvb.contains(u, v)
    }
    /// Outward normal at a surface point.
    pub fn normal_at(&self, p: Point3) -> Vector3 {
        let (u, v) = self.face.surface.inverse(p, None);
        self.pf.normal(self.face, u, v)
    }
}

fn xy(p: Point3) -> Point {
    Point::new(p.x, p.y)
}

/// Crossings in travel order with their parameters; equal parameters put the exit first.
fn sort_crossings(mut v: Vec<(f64, FaceCrossing)>, scale: f64) -> Vec<(f64, FaceCrossing)> {
    v.sort_by(|a, b| {
        if (a.0 - b.0).abs() <= 1e-12 * scale {
            a.1.entering.cmp(&b.1.entering)
        } else {
            a.0.total_cmp(&b.0)
        }
    });
    v
}

/// Which consecutive pairs (i, i+1) bound pieces inside the face.
/// `period` is Some for a closed carrier (circle, closed profile), None for an open one.
fn inside_pairs(
    list: &[(f64, FaceCrossing)],
    period: Option<f64>,
    mid_inside: &dyn Fn(f64, f64) -> Option<bool>,
) -> Vec<(usize, usize)> {
    let closed = period.is_some();
    let n = list.len();
    let pairs: Vec<(usize, usize)> = if closed {
        (0..n).map(|i| (i, (i + 1) % n)).collect()
    } else {
        (0..n.saturating_sub(1)).map(|i| (i, i + 1)).collect()
    };
    let alternating = n.is_multiple_of(2)
        && pairs
            .iter()
            .all(|&(i, j)| list[i].1.entering != list[j].1.entering)
        && (closed || n == 0 || (list[0].1.entering && !list[n - 1].1.entering));
    if alternating {
        return pairs
            .into_iter()
            .filter(|&(i, _)| list[i].1.entering)
            .collect();
    }
    pairs
        .into_iter()
        .filter(|&(i, j)| {
            let (a, mut b) = (list[i].0, list[j].0);
            if let Some(p) = period
                && (j <= i || b <= a)
            {
                b += p;
            }
            mid_inside(a, b).unwrap_or(list[i].1.entering)
        })
        .collect()
}

/// Radii of the circles a surface of revolution about a vertical axis cuts at height h.
fn revolution_radii(s: &Surface, h: f64) -> Vec<f64> {
    match s {
        Surface::Cylinder { r, .. } => vec![*r],
        Surface::Cone { f, r, tan } => {
            let v = (h - f.o.z) / f.z.z;
            let rr = (r + v * tan).abs();
            if rr > 1e-12 { vec![rr] } else { vec![] }
        }
        Surface::Torus { f, major, minor } => {
            let w = (h - f.o.z) / f.z.z;
            let sv = w / minor;
            if sv.abs() >= 1.0 {
                return vec![];
            }
            let cv = (1.0 - sv * sv).sqrt();
            let mut v = vec![];
            // A radius below zero is a point across the axis, on the other sheet of a spindle
            // torus (major < minor): the lemon of an apple (major > 0) or the apple of a lemon
            // (major < 0), which is not the surface.
            for rr in [major + minor * cv, major - minor * cv] {
                if rr > 1e-12 {
                    v.push(rr);
                }
            }
            v
        }
        Surface::Revolution { curve, axis } => {
            // Roots of the profile's axial coordinate.
            let target = (h - axis.o.z) / axis.z.z;
            let (a, b) = curve.domain();
            let (a, b) = if a.is_finite() && b.is_finite() {
                (a, b)
            } else {
                (-1e4, 1e4)
            };
            let n = 400;
            let f = |t: f64| axis.local(curve.eval(t)).z - target;
            let mut out = Vec::new();
            let mut ta = a;
            let mut fa = f(a);
            for i in 1..=n {
                let tb = a + (b - a) * i as f64 / n as f64;
                let fb = f(tb);
                if fa == 0.0 || fa * fb < 0.0 {
                    let (mut lo, mut hi, mut flo) = (ta, tb, fa);
                    for _ in 0..200 {
                        let m = 0.5 * (lo + hi);
                        let fm = f(m);
                        if (fm < 0.0) == (flo < 0.0) {
                            lo = m;
                            flo = fm;
                        } else {
                            hi = m;
                        }
                        if hi - lo < 1e-15 * (1.0 + lo.abs()) {
                            break;
                        }
                    }
                    let l = axis.local(curve.eval(0.5 * (lo + hi)));
                    let rr = (l.x * l.x + l.y * l.y).sqrt();
                    if rr > 1e-12 {
                        out.push(rr);
                    }
                }
                ta = tb;
                fa = fb;
            }
            out
        }
        _ => vec![],
    }
}

/// Pieces of a closed carrier parametrised by an angle (a circle, an ellipse), material on the
/// left when travelled in the direction `sgn` (+1: increasing angle): the crossings sorted by
/// `sgn * angle`, the whole loop when there is none and the carrier lies in the face, else the
/// stretches between consecutive crossings that lie in it. `at(th)` is the carrier's point at
/// angle th and `segs(th0, sweep)` its segments over th0 .. th0 + sweep.
fn angle_pieces(
    cx: &FaceCtx,
    sgn: f64,
    list: Vec<(f64, FaceCrossing)>,
    at: &dyn Fn(f64) -> Point3,
    segs: &mut dyn FnMut(f64, f64) -> Vec<Segment>,
    out: &mut Vec<Piece>,
) {
    let list: Vec<(f64, FaceCrossing)> = list
        .into_iter()
        .map(|(a, c)| ((sgn * a).rem_euclid(TAU), c))
        .collect();
    let list = sort_crossings(list, TAU);
    if list.is_empty() {
        if cx.inside(at(0.3), None).unwrap_or(false) {
            out.push(Piece {
                segs: segs(0.3, sgn * TAU),
                start: None,
                end: None,
                face: cx.face.id,
            });
        }
        return;
    }
    let mid = |a: f64, b: f64| cx.inside(at(sgn * 0.5 * (a + b)), None);
    for (i, j) in inside_pairs(&list, Some(TAU), &mid) {
        let (ta, ca) = list[i];
        let (tb, cb) = list[j];
        let mut sweep = tb - ta;
        if sweep <= 1e-12 {
            sweep += TAU;
        }
        // Nearly a whole turn between crossings a writer's gap apart, round the far side where
        // the face is not: the crossings' order is the file's slip, the piece is the short way
        // between them. An Inventor filter base's cylinder face spans 44 degrees; its sloped
        // top edge starts 34 um off its vertex and crosses a layer 0.03 degrees outside the
        // face, before the straight edge's crossing: the layer got a whole circle of radius 5
        // as material.
        let gap = (xy(ca.p) - xy(cb.p)).hypot();
        if sweep > PI
            && gap < super::corner::CORNER_GAP
            && cx.inside(at(sgn * (ta + 0.5 * sweep)), None) == Some(false)
        {
            if gap > 0.0 {
                out.push(Piece {
                    segs: vec![Segment::line(xy(ca.p), xy(cb.p))],
                    start: Some(ca.id),
                    end: Some(cb.id),
                    face: cx.face.id,
                });
            }
            continue;
        }
        out.push(Piece {
            segs: segs(sgn * ta, sgn * sweep),
            start: Some(ca.id),
            end: Some(cb.id),
            face: cx.face.id,
        });
    }
}

/// Circles: vertical-axis revolutions and spheres.
pub fn circle_pieces(
    cx: &FaceCtx,
    center: Point,
    radii: &[f64],
    crossings: &[FaceCrossing],
    out: &mut Vec<Piece>,
) {
    // Assign each crossing to the circle with the nearest radius.
    let mut per: Vec<Vec<(f64, FaceCrossing)>> = vec![Vec::new(); radii.len()];
    for c in crossings {
        let d = (xy(c.p) - center).hypot();
        if let Some((k, _)) = radii
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - d).abs().total_cmp(&(b.1 - d).abs()))
        {
            per[k].push((0.0, *c));
        }
    }
    for (k, &r) in radii.iter().enumerate() {
        // Direction of travel: the section runs along z x n; at angle 0 that is +y when ccw.
        let p0 = Point3::new(center.x + r, center.y, cx.h);
        let n = cx.normal_at(p0);
        let t = Vector3::new(0.0, 0.0, 1.0).cross(n);
        let ccw = t.y > 0.0;
        let sgn = if ccw { 1.0 } else { -1.0 };
        let at = |a: f64| Point3::new(center.x + r * a.cos(), center.y + r * a.sin(), cx.h);
        let list: Vec<(f64, FaceCrossing)> = per[k]
            .iter()
            .map(|(_, c)| ((xy(c.p) - center).atan2(), *c))
            .collect();
        let mut arc = |a0: f64, sweep: f64| vec![Segment::Arc(Arc::new(center, r, a0, sweep))];
        angle_pieces(cx, sgn, list, &at, &mut arc, out);
    }
}

pub fn revolution_pieces(
    cx: &FaceCtx,
    cxy: Point,
    crossings: &[FaceCrossing],
    out: &mut Vec<Piece>,
) {
    let radii = revolution_radii(&cx.face.surface, cx.h);
    circle_pieces(cx, cxy, &radii, crossings, out);
}

pub fn sphere_pieces(
    cx: &FaceCtx,
    c: Point3,
    r: f64,
    crossings: &[FaceCrossing],
    out: &mut Vec<Piece>,
) {
    let w = cx.h - c.z;
    if w.abs() >= r {
        return;
    }
    let rr = (r * r - w * w).sqrt();
    if rr > 1e-12 {
        circle_pieces(cx, xy(c), &[rr], crossings, out);
    }
}

/// Straight lines: a point on the line and the unit direction of travel.
pub fn line_pieces(
    cx: &FaceCtx,
    p0: Point3,
    dir: Vector3,
    crossings: &[FaceCrossing],
    out: &mut Vec<Piece>,
) {
    let list: Vec<(f64, FaceCrossing)> = crossings
        .iter()
        .map(|c| ((c.p - p0).dot(dir), *c))
        .collect();
    let scale = list.iter().map(|x| x.0.abs()).fold(1.0, f64::max);
    let list = sort_crossings(list, scale);
    if list.is_empty() {
        return;
    }
    let mid = |a: f64, b: f64| cx.inside(p0 + dir * (0.5 * (a + b)), None);
    for (i, j) in inside_pairs(&list, None, &mid) {
        let ((ta, ca), (tb, cb)) = (list[i], list[j]);
        // The ends on the exact line, as arcs end on their exact circle: a crossing off the
        // surface (an edge the writer left off it, where the neighbouring face meets this one
        // tangentially) leaves a gap for the stitcher to close, not a tilted line.
        let (pa, pb) = (xy(p0 + dir * ta), xy(p0 + dir * tb));
        if (pa - pb).hypot() > 0.0 {
            out.push(Piece {
                segs: vec![Segment::line(pa, pb)],
                start: Some(ca.id),
                end: Some(cb.id),
                face: cx.face.id,
            });
        }
    }
}

pub fn plane_pieces(cx: &FaceCtx, crossings: &[FaceCrossing], out: &mut Vec<Piece>) {
    let Surface::Plane(f) = &cx.face.surface else {
        return;
    };
    let n = f.z * cx.pf.sign;
    let z = Vector3::new(0.0, 0.0, 1.0);
    let g = z - f.z * f.z.z; // steepest ascent in the plane
    let gz = g.z;
    if gz.abs() < 1e-300 {
        return;
    }
    let p0 = f.o + g * ((cx.h - f.o.z) / gz);
    let dir = z.cross(n);
    let dir = dir / dir.magnitude();
    line_pieces(cx, p0, dir, crossings, out);
}

pub fn horizontal_cylinder_pieces(cx: &FaceCtx, crossings: &[FaceCrossing], out: &mut Vec<Piece>) {
    let Surface::Cylinder { f, r } = &cx.face.surface else {
        return;
    };
    let a = Vector3::new(f.z.x, f.z.y, 0.0).normalize();
    let w = cx.h - f.o.z;
    if w.abs() >= *r {
        return;
    }
    let e = (r * r - w * w).sqrt();
    let b = Vector3::new(0.0, 0.0, 1.0).cross(a);
    // Two lines; assign crossings by side.
    for k in [1.0, -1.0] {
        let pk = f.o + b * (k * e) + Vector3::new(0.0, 0.0, w);
        let nrm = (b * (k * e) + Vector3::new(0.0, 0.0, w)) / *r * cx.pf.sign;
        let dir = Vector3::new(0.0, 0.0, 1.0).cross(nrm);
        if dir.magnitude() < 1e-300 {
            continue;
        }
        let dir = dir.normalize();
        let mine: Vec<FaceCrossing> = crossings
            .iter()
            .copied()
            .filter(|c| (c.p - f.o).dot(b) * k > 0.0)
            .collect();
        line_pieces(cx, pk, dir, &mine, out);
    }
}

/// Share of the tolerance an ellipse's cubics may deviate from it.
const ELLIPSE_SHARE: f64 = 0.25;

/// The ellipse a horizontal plane cuts from a cylinder with a tilted axis, as
/// `centre + e1 a cos(th) + e2 b sin(th)`: e1 along the axis' horizontal direction, a = r / |axis_z|,
/// b = r. None when the axis is (nearly) horizontal or vertical.
pub fn cylinder_ellipse(s: &Surface, h: f64) -> Option<(Point, crate::geom2d::Vec2, f64, f64)> {
    let Surface::Cylinder { f, r } = s else {
        return None;
    };
    let az = f.z.z;
    let hz = (f.z.x * f.z.x + f.z.y * f.z.y).sqrt();
    if az.abs() < 1e-9 || hz < 1e-12 {
        return None;
    }
    let c = f.o + f.z * ((h - f.o.z) / az);
    let e1 = crate::geom2d::Vec2::new(f.z.x / hz, f.z.y / hz);
    Some((xy(c), e1, r / az.abs(), *r))
}

/// Cubics within `tol` of the ellipse arc `centre + e1 a cos + e2 b sin` over angles
/// th0 .. th0 + sweep: each the image of the standard cubic of a circular arc (whose largest
/// radial error on the unit circle is 2/27 sin^6(phi/4) / cos^2(phi/4) for a piece of angle phi)
/// under the ellipse's affine map, which stretches that error by at most a.
pub fn ellipse_cubics(
    centre: Point,
    e1: crate::geom2d::Vec2,
    a: f64,
    b: f64,
    th0: f64,
    sweep: f64,
    tol: f64,
) -> Vec<Segment> {
    let e2 = crate::geom2d::Vec2::new(-e1.y, e1.x);
    let err = |phi: f64| {
        let q = phi / 4.0;
        2.0 / 27.0 * q.sin().powi(6) / (q.cos() * q.cos()) * a.max(b)
    };
    let mut n = (sweep.abs() / std::f64::consts::FRAC_PI_2).ceil().max(1.0) as usize;
    while err(sweep.abs() / n as f64) > tol && n < 4096 {
        n += 1;
    }
    let map = |x: f64, y: f64| centre + e1 * (a * x) + e2 * (b * y);
    let phi = sweep / n as f64;
    let k = 4.0 / 3.0 * (phi / 4.0).tan();
    (0..n)
        .map(|i| {
            let t0 = th0 + phi * i as f64;
            let t1 = if i + 1 == n { th0 + sweep } else { t0 + phi };
            let (s0, c0) = t0.sin_cos();
            let (s1, c1) = t1.sin_cos();
            Segment::Cubic(crate::geom2d::Cubic::new(
                map(c0, s0),
                map(c0 - k * s0, s0 + k * c0),
                map(c1 + k * s1, s1 - k * c1),
                map(c1, s1),
            ))
        })
        .collect()
}

/// A tilted cylinder: its ellipse, split at the crossings, as cubics within a quarter of the
/// tolerance.
pub fn tilted_cylinder_pieces(cx: &FaceCtx, crossings: &[FaceCrossing], out: &mut Vec<Piece>) {
    let Some((centre, e1, a, b)) = cylinder_ellipse(&cx.face.surface, cx.h) else {
        return;
    };
    let e2 = crate::geom2d::Vec2::new(-e1.y, e1.x);
    let at = |th: f64| {
        let p = centre + e1 * (a * th.cos()) + e2 * (b * th.sin());
        Point3::new(p.x, p.y, cx.h)
    };
    // Direction of travel (material on the left): z x n at th = 0 against the tangent e2.
    let n = cx.normal_at(at(0.0));
    let t = Vector3::new(0.0, 0.0, 1.0).cross(n);
    let ccw = t.x * e2.x + t.y * e2.y > 0.0;
    let sgn = if ccw { 1.0 } else { -1.0 };
    let angle = |p: Point3| {
        let d = xy(p) - centre;
        (d.dot(e2) / b).atan2(d.dot(e1) / a)
    };
    let tol = cx.tol * ELLIPSE_SHARE;
    let list: Vec<(f64, FaceCrossing)> = crossings.iter().map(|c| (angle(c.p), *c)).collect();
    let mut cubics = |th0: f64, sweep: f64| ellipse_cubics(centre, e1, a, b, th0, sweep, tol);
    angle_pieces(cx, sgn, list, &at, &mut cubics, out);
}

/// The ellipse a horizontal plane cuts from a cone (o, frame, radius r at v = 0, tan of the
/// semi-angle) whose axis is steeper than its generators, parametrised by the cone's u: the
/// generator at u meets the plane at v(u) = (h - o_z - r rz(u)) / (tan rz(u) + z_z), with
/// rz(u) = x_z cos u + y_z sin u.
struct ConeEllipse {
    f: crate::brep::frame::Frame,
    r: f64,
    tan: f64,
    h: f64,
}

impl ConeEllipse {
    /// Section point and d/du, both in the plane.
    fn at(&self, u: f64) -> (Point, crate::geom2d::Vec2) {
        let f = &self.f;
        let (s, c) = u.sin_cos();
        let rz = f.x.z * c + f.y.z * s;
        let drz = f.y.z * c - f.x.z * s;
        let num = self.h - f.o.z - self.r * rz;
        let den = self.tan * rz + f.z.z;
        let v = num / den;
        let dv = (-self.r * drz * den - num * self.tan * drz) / (den * den);
        let radial = f.x * c + f.y * s;
        let dradial = f.y * c - f.x * s;
        let rho = self.r + v * self.tan;
        let p = f.o + radial * rho + f.z * v;
        let d = dradial * rho + (radial * self.tan + f.z) * dv;
        (xy(p), crate::geom2d::Vec2::new(d.x, d.y))
    }
    /// The cone's u of a point of the section (on the nappe the section lies on).
    fn u_of(&self, p: Point3, nappe: f64) -> f64 {
        let l = self.f.local(p);
        (nappe * l.y).atan2(nappe * l.x)
    }
}

/// u over [u0, u0 + sweep] as t over [0, 1], for the fitter.
struct ConeArc<'a> {
    e: &'a ConeEllipse,
    u0: f64,
    sweep: f64,
}

impl super::fit::Source for ConeArc<'_> {
    fn eval(&self, t: f64) -> (Point, crate::geom2d::Vec2) {
        let (p, d) = self.e.at(self.u0 + self.sweep * t);
        (p, d * self.sweep)
    }
}

/// A tilted cone cut in an ellipse: split at the crossings by the cone's u and fitted with
/// cubics within half the tolerance.
pub fn tilted_cone_pieces(
    cx: &FaceCtx,
    crossings: &[FaceCrossing],
    out: &mut Vec<Piece>,
) -> Result<(), String> {
    let Surface::Cone { f, r, tan } = &cx.face.surface else {
        return Ok(());
    };
    let e = ConeEllipse {
        f: *f,
        r: *r,
        tan: *tan,
        h: cx.h,
    };
    // rho = r + v tan = (r z_z + tan (h - o_z)) / den: one sign all round (den keeps its sign).
    let k = r * f.z.z + tan * (cx.h - f.o.z);
    if k.abs() < 1e-9 {
        return Ok(()); // through the apex: a point
    }
    let den0 = tan * f.x.z + f.z.z;
    let nappe = (k * den0).signum();
    // The face lies on one nappe (its boundary's radii have one sign): a plane below a cone
    // sector's apex cuts the other nappe, no part of the face (an Alibre key plate's drill
    // point, a sector from its apex 43 um above the layer, gave a closed ellipse of 0.006 mm2).
    if face_nappe(cx, f, *r, *tan).is_some_and(|s| s != nappe) {
        return Ok(());
    }
    let at3 = |u: f64| {
        let (p, _) = e.at(u);
        Point3::new(p.x, p.y, cx.h)
    };
    let (_, d0) = e.at(0.0);
    let n = cx.normal_at(at3(0.0));
    let t = Vector3::new(0.0, 0.0, 1.0).cross(n);
    let sgn = if t.x * d0.x + t.y * d0.y > 0.0 {
        1.0
    } else {
        -1.0
    };
    let tol = 0.5 * cx.tol;
    let mut worst: f64 = 0.0;
    let mut fit = |u0: f64, sweep: f64| {
        let mut segs = Vec::new();
        let w = super::fit::fit_cubics(&ConeArc { e: &e, u0, sweep }, tol, &mut segs);
        worst = worst.max(w);
        segs
    };
    let list: Vec<(f64, FaceCrossing)> =
        crossings.iter().map(|c| (e.u_of(c.p, nappe), *c)).collect();
    angle_pieces(cx, sgn, list, &at3, &mut fit, out);
    if worst > tol {
        return Err(format!(
            "face #{}: its elliptic section cannot be fitted within the tolerance {} mm (a span stays {:.6} mm off)",
            cx.face.id, tol, worst
        ));
    }
    Ok(())
}

/// The sign of the radius r + v tan along the face's boundary (sampled at each edge's ends and
/// middle), where it has one sign and points off the apex (beyond 1e-9 (1 + r)) give it.
fn face_nappe(cx: &FaceCtx, f: &crate::brep::frame::Frame, r: f64, tan: f64) -> Option<f64> {
    let mut sign = None;
    for l in &cx.face.loops {
        for oe in &l.edges {
            let e = cx.solid.edges.get(oe.edge)?;
            for s in [0.0, 0.5, 1.0] {
                let rho = r + (e.at(s) - f.o).dot(f.z) * tan;
                if rho.abs() <= 1e-9 * (1.0 + r.abs()) {
                    continue;
                }
                match sign {
                    None => sign = Some(rho.signum()),
                    Some(g) if g != rho.signum() => return None,
                    _ => {}
                }
            }
        }
    }
    sign
}

/// Vertical extrusion: the profile curve's xy projection, split at the crossings.
pub fn extrusion_pieces(
    cx: &FaceCtx,
    profile: &Curve3,
    forward: bool,
    crossings: &[FaceCrossing],
    out: &mut Vec<Piece>,
) -> Result<(), String> {
    let mut worst: f64 = 0.0;
    let (a, b) = profile.domain();
    let (a, b) = if a.is_finite() && b.is_finite() {
        (a, b)
    } else {
        return Ok(());
    };
    let closed = profile.is_closed(1e-9);
    let len = b - a;
    let list: Vec<(f64, FaceCrossing)> = crossings
        .iter()
        .map(|c| {
            let t = project_xy(profile, xy(c.p), a, b);
            // travel parameter, increasing along the direction of travel
            let s = if forward { t - a } else { b - t };
            (s, *c)
        })
        .collect();
    let list = sort_crossings(list, len.abs());
    let from_s = |s: f64| if forward { a + s } else { b - s };
    let point = |s: f64| {
        let q = profile.eval(from_s(s.rem_euclid(len)));
        Point3::new(q.x, q.y, cx.h)
    };
    if list.is_empty() {
        if closed && cx.inside(point(0.37 * len), None).unwrap_or(false) {
            let mut segs = Vec::new();
            worst = worst.max(profile_segments(
                profile,
                from_s(0.0),
                from_s(len),
                cx.tol,
                &mut segs,
            ));
            out.push(Piece {
                segs,
                start: None,
                end: None,
                face: cx.face.id,
            });
        }
        return fit_check(cx, worst);
    }
    let mid = |x: f64, y: f64| cx.inside(point(0.5 * (x + y)), None);
    let pairs = inside_pairs(&list, if closed { Some(len) } else { None }, &mid);
    for (i, j) in pairs {
        let (sa, ca) = list[i];
        let (mut sb, cb) = list[j];
        if closed && sb <= sa + 1e-12 * len {
            sb += len;
        }
        let mut segs = Vec::new();
        if closed && sb > len {
            worst = worst.max(profile_segments(
                profile,
                from_s(sa),
                from_s(len),
                cx.tol,
                &mut segs,
            ));
            worst = worst.max(profile_segments(
                profile,
                from_s(0.0),
                from_s(sb - len),
                cx.tol,
                &mut segs,
            ));
        } else {
            worst = worst.max(profile_segments(
                profile,
                from_s(sa),
                from_s(sb),
                cx.tol,
                &mut segs,
            ));
        }
        segs.retain(|s| s.length() > 0.0);
        if !segs.is_empty() {
            out.push(Piece {
                segs,
                start: Some(ca.id),
                end: Some(cb.id),
                face: cx.face.id,
            });
        }
    }
    fit_check(cx, worst)
}

/// A profile curve's fit that missed the tolerance is an error naming the face.
fn fit_check(cx: &FaceCtx, worst: f64) -> Result<(), String> {
    if worst > cx.tol {
        return Err(format!(
            "face #{}: its profile curve cannot be fitted within the tolerance {} mm (a span stays {:.6} mm off)",
            cx.face.id, cx.tol, worst
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    /// A spindle torus (major radius 1 < minor radius 3.5, a DEGENERATE_TOROIDAL_SURFACE with
    /// select_outer, as Onshape writes a rounded dome): a plane 1.3 mm above its centre meets the
    /// outer sheet in one circle of radius 1 + sqrt(3.5^2 - 1.3^2); the second root, 1 - sqrt(..),
    /// lies across the axis on the inner sheet, which is not the surface (it was kept as a
    /// circle of radius 2.25 inside the dome's section).
    #[test]
    fn a_spindle_torus_cuts_one_circle_of_its_outer_sheet() {
        use crate::brep::frame::Frame;
        let t = Surface::Torus {
            f: Frame::WORLD,
            major: 1.0,
            minor: 3.5,
        };
        let r = revolution_radii(&t, 1.3);
        let want = 1.0 + (3.5f64 * 3.5 - 1.3 * 1.3).sqrt();
        assert_eq!(r.len(), 1, "{r:?}");
        assert!((r[0] - want).abs() < 1e-12);
        // An ordinary torus still cuts two circles.
        let t = Surface::Torus {
            f: Frame::WORLD,
            major: 5.0,
            minor: 2.0,
        };
        let r = revolution_radii(&t, 1.0);
        assert_eq!(r.len(), 2, "{r:?}");
    }

    use super::*;
    use crate::brep::frame::Frame;

    /// A one-face solid of `surface` bounded by one loop of all `edges` (straight, so their
    /// z ranges are their ends'), and the face prepared.
    fn lone_face(
        surface: Surface,
        edges: Vec<crate::brep::topology::Edge>,
    ) -> (Solid, PreparedFace) {
        let face = Face {
            id: 1,
            surface,
            same_sense: true,
            loops: vec![crate::brep::topology::Loop::of_edges(2, edges.len())],
        };
        let ranges: Vec<(f64, f64)> = edges
            .iter()
            .map(|e| (e.start.z.min(e.end.z), e.start.z.max(e.end.z)))
            .collect();
        let solid = Solid::of_face(face.clone(), edges);
        let pf = PreparedFace::new(&solid, 0, &face, &ranges);
        (solid, pf)
    }

    /// A cylinder of radius 5 tilted 60 degrees from vertical: its sections are ellipses with
    /// semi-axes 10 and 5 about the axis point at that height; the cubics stay within the bound
    /// (measured on the implicit form: (x/a)^2 + (y/b)^2 = 1 scaled by a), meet end to end,
    /// and are no more than the bound asks.
    #[test]
    fn tilted_cylinder_sections_are_ellipses_within_the_bound() {
        let ax = Vector3::new(60f64.to_radians().sin(), 0.0, 60f64.to_radians().cos());
        let f = Frame {
            o: Point3::new(1.0, 2.0, 3.0),
            x: Vector3::new(0.0, 1.0, 0.0),
            y: ax.cross(Vector3::new(0.0, 1.0, 0.0)),
            z: ax,
        };
        let s = Surface::Cylinder { f, r: 5.0 };
        let (c, e1, a, b) = cylinder_ellipse(&s, 13.0).unwrap();
        assert!((a - 10.0).abs() < 1e-12 && (b - 5.0).abs() < 1e-12);
        let want = f.o + ax * (10.0 / ax.z);
        assert!((c - Point::new(want.x, want.y)).hypot() < 1e-12);
        assert!((e1.x - 1.0).abs() < 1e-12);
        for tol in [1e-3, 1e-6] {
            let segs = ellipse_cubics(c, e1, a, b, 0.3, -1.7, tol);
            let mut worst: f64 = 0.0;
            for w in segs.windows(2) {
                assert!((w[0].end() - w[1].start()).hypot() < 1e-12);
            }
            for g in &segs {
                for k in 0..=200 {
                    let p = g.eval(k as f64 / 200.0) - c;
                    let (x, y) = (p.dot(e1) / a, (p.x * -e1.y + p.y * e1.x) / b);
                    worst = worst.max(((x * x + y * y).sqrt() - 1.0).abs() * a);
                }
            }
            assert!(worst <= tol, "{worst} > {tol}");
            // At most a quarter turn per piece, and past that one piece fewer would break the
            // bound: the pieces are as few as it allows.
            let quarter = (1.7 / std::f64::consts::FRAC_PI_2).ceil() as usize;
            assert!(segs.len() >= quarter);
            if segs.len() > quarter {
                let q = 1.7 / (segs.len() - 1) as f64 / 4.0;
                assert!(2.0 / 27.0 * q.sin().powi(6) / (q.cos() * q.cos()) * a > tol);
            }
        }
    }

    /// A sector of a cone (radius 0.45 at its origin, 45 degrees, axis leaning 6.5 degrees, as an
    /// Alibre drill point) from its apex up: a plane 43 um below the apex cuts the other nappe
    /// in a closed ellipse, which is no part of the face; a plane above it cuts the face's own.
    /// A cylinder face of radius 5 spanning 45 degrees (0 to pi/4) cut at half its height, with
    /// one crossing on its edge at angle 0 and the other 0.0005 rad outside it (a writer's
    /// sloped edge that starts 34 um off its vertex). Whichever way the crossings' flags say,
    /// the piece between them is the short way, 2.5 um: the whole turn round the far side,
    /// where the face is not, was a circle of material (an Inventor filter base).
    #[test]
    fn crossings_a_gap_apart_outside_a_cylinder_face_join_the_short_way() {
        use crate::brep::frame::Frame;
        use crate::brep::topology::Edge;
        let r = 5.0;
        let on = |u: f64, z: f64| Point3::new(r * u.cos(), r * u.sin(), z);
        let q = std::f64::consts::FRAC_PI_4;
        let corners = [on(0.0, 0.0), on(q, 0.0), on(q, 1.0), on(0.0, 1.0)];
        let edges: Vec<Edge> = (0..4)
            .map(|k| {
                let (a, b) = (corners[k], corners[(k + 1) % 4]);
                Edge::line(a, b, a, b)
            })
            .collect();
        let (solid, pf) = lone_face(Surface::Cylinder { f: Frame::WORLD, r }, edges);
        let cx = FaceCtx::lone(&solid, &pf, 0.5);
        let crossing = |id: usize, u: f64, entering: bool| FaceCrossing {
            id,
            p: on(u, 0.5),
            entering,
            dir: Vector3::new(0.0, 0.0, 1.0),
            gap: None,
        };
        for first in [true, false] {
            let list = [crossing(0, 0.0, first), crossing(1, -5e-4, !first)];
            let mut out = Vec::new();
            circle_pieces(&cx, Point::new(0.0, 0.0), &[r], &list, &mut out);
            assert_eq!(out.len(), 1);
            let len: f64 = out[0].segs.iter().map(|s| s.length()).sum();
            assert!(len < 3e-3, "entering first {first}: piece {len} mm long");
        }
    }

    #[test]
    fn a_plane_below_a_cone_sectors_apex_cuts_nothing_of_it() {
        use crate::brep::topology::Edge;
        let z = Vector3::new(6.5f64.to_radians().sin(), 0.0, 6.5f64.to_radians().cos());
        let x = Vector3::new(z.z, 0.0, -z.x);
        let f = Frame {
            o: Point3::new(0.0, 0.0, 0.0),
            x,
            y: z.cross(x),
            z,
        };
        let (r, tan) = (0.45, 1.0);
        let cone = Surface::Cone { f, r, tan };
        let apex = f.o - z * (r / tan);
        let on = |u: f64, v: f64| f.o + (f.x * u.cos() + f.y * u.sin()) * (r + v * tan) + z * v;
        let (b, c) = (on(-0.5, 1.0), on(0.5, 1.0));
        let line = |p: Point3, q: Point3| Edge::line(p, q, p, q);
        let edges = vec![line(apex, b), line(b, c), line(c, apex)];
        let (solid, pf) = lone_face(cone, edges);
        assert_eq!(
            face_nappe(&FaceCtx::lone(&solid, &pf, 0.0), &f, r, tan),
            Some(1.0)
        );
        let mut out = Vec::new();
        tilted_cone_pieces(&FaceCtx::lone(&solid, &pf, apex.z - 0.043), &[], &mut out).unwrap();
        assert!(out.is_empty(), "{} pieces", out.len());
    }

    /// The plane x = 0 cut at z = 0, between a crossing 1.5 um off it and one on it: the section
    /// line runs on the plane (x = 0) from end to end, not tilted to the stray crossing.
    #[test]
    fn a_plane_section_line_ends_on_the_plane() {
        let f = Frame {
            o: Point3::new(0.0, 0.0, 0.0),
            x: Vector3::new(0.0, 1.0, 0.0),
            y: Vector3::new(0.0, 0.0, 1.0),
            z: Vector3::new(1.0, 0.0, 0.0),
        };
        let face = Face {
            id: 1,
            surface: Surface::Plane(f),
            same_sense: true,
            loops: Vec::new(),
        };
        let solid = Solid::of_face(face.clone(), Vec::new());
        let pf = PreparedFace::new(&solid, 0, &face, &[]);
        let cx = FaceCtx::lone(&solid, &pf, 0.0);
        let up = Vector3::new(0.0, 0.0, 1.0);
        let xs = [
            FaceCrossing {
                id: 0,
                p: Point3::new(1.5e-3, -1.0, 0.0),
                entering: true,
                dir: -up,
                gap: None,
            },
            FaceCrossing {
                id: 1,
                p: Point3::new(0.0, 1.0, 0.0),
                entering: false,
                dir: up,
                gap: None,
            },
        ];
        let mut out = Vec::new();
        plane_pieces(&cx, &xs, &mut out);
        assert_eq!(out.len(), 1);
        let s = &out[0].segs[0];
        assert_eq!((out[0].start, out[0].end), (Some(0), Some(1)));
        assert!(
            (s.start() - Point::new(0.0, -1.0)).hypot() < 1e-15,
            "{:?}",
            s.start()
        );
        assert!(
            (s.end() - Point::new(0.0, 1.0)).hypot() < 1e-15,
            "{:?}",
            s.end()
        );
    }
}
