//! Surfaces as STEP defines them, each with STEP's own (u, v) parametrisation.
//!
//! The surface normal is Su x Sv (for the elementary surfaces this points away from the axis or
//! along the placement's z). A face's outward normal is that times its `same_sense`.

use super::curve::{Curve3, wrap_from};
use super::frame::{Frame, Transform};
use super::nurbs::NurbsSurf;
use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::sync::Arc;
use truck_base::cgmath64::{InnerSpace, Point3, Vector3};

/// Fraction of a B-spline's parameter range it is continued past each end (see [`Surface::ders`]).
pub const NURBS_EXTEND: f64 = 1e-3;
#[derive(Clone, Debug)]
pub enum Surface {
    /// S = o + u x + v y.
    Plane(Frame),
    /// S = o + r (cos u x + sin u y) + v z.
    Cylinder {
        f: Frame,
        r: f64,
    },
    /// S = o + (r + v tan a)(cos u x + sin u y) + v z; `tan` = tan of the semi-angle.
    Cone {
        f: Frame,
        r: f64,
        tan: f64,
    },
    /// S = o + r cos v (cos u x + sin u y) + r sin v z.
    Sphere {
        f: Frame,
        r: f64,
    },
    /// S = o + (major + minor cos v)(cos u x + sin u y) + minor sin v z, the points where
    /// major + minor cos v >= 0. A negative major radius is the inner, lemon-shaped sheet of a
    /// spindle torus (a DEGENERATE_TOROIDAL_SURFACE with select_outer .F.).
    Torus {
        f: Frame,
        major: f64,
        minor: f64,
    },
    Nurbs(Arc<NurbsSurf>),
    /// S = C(u) + v d.
    Extrusion {
        curve: Arc<Curve3>,
        d: Vector3,
    },
    /// C(v) turned by angle u about the axis through `axis.o` along `axis.z`.
    Revolution {
        curve: Arc<Curve3>,
        axis: Frame,
    },
    /// S_base + distance * unit normal of the base.
    Offset {
        base: Arc<Surface>,
        distance: f64,
    },
}

/// Parameter domain of a surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Domain {
    pub u: (f64, f64),
    pub v: (f64, f64),
    pub u_period: Option<f64>,
    pub v_period: Option<f64>,
}

/// The parameter of a swept profile: past the ends of a closed one (see
/// [`Curve3::sweep_period`]) it goes round, so that the surface closes on itself; else as given.
fn swept_param(curve: &Curve3, t: f64) -> f64 {
    let (a, b) = curve.domain();
    if t >= a && t <= b {
        return t;
    }
    match curve.sweep_period() {
        Some(p) if !matches!(curve, Curve3::Circle { .. } | Curve3::Ellipse { .. }) => {
            a + (t - a).rem_euclid(p)
        }
        _ => t,
    }
}

/// Newton starts of an inverse without a hint ([`Surface::inverse`]).
const GRID_STARTS: usize = 16;

/// The representative of periodic parameter `x` nearest `near` (`x` itself if not periodic).
pub fn nearest_turn(x: f64, near: f64, period: Option<f64>) -> f64 {
    match period {
        Some(p) if p > 0.0 => x + ((near - x) / p).round() * p,
        _ => x,
    }
}

impl Surface {
    pub fn kind(&self) -> &'static str {
        match self {
            Surface::Plane(_) => "plane",
            Surface::Cylinder { .. } => "cylinder",
            Surface::Cone { .. } => "cone",
            Surface::Sphere { .. } => "sphere",
            Surface::Torus { .. } => "torus",
            Surface::Nurbs(n) => {
                if n.rational {
                    "rational b-spline"
                } else {
                    "b-spline"
                }
            }
            Surface::Extrusion { .. } => "linear extrusion",
            Surface::Revolution { .. } => "revolution",
            Surface::Offset { .. } => "offset",
        }
    }

    /// Point and first partial derivatives.
    pub fn ders(&self, u: f64, v: f64) -> (Point3, Vector3, Vector3) {
        match self {
            Surface::Plane(f) => (f.o + f.x * u + f.y * v, f.x, f.y),
            Surface::Cylinder { f, r } => {
                let (s, c) = u.sin_cos();
                let radial = f.x * c + f.y * s;
                (f.o + radial * *r + f.z * v, (f.y * c - f.x * s) * *r, f.z)
            }
            Surface::Cone { f, r, tan } => {
                let (s, c) = u.sin_cos();
                let radial = f.x * c + f.y * s;
                let rr = r + v * tan;
                (
                    f.o + radial * rr + f.z * v,
                    (f.y * c - f.x * s) * rr,
                    radial * *tan + f.z,
                )
            }
            Surface::Sphere { f, r } => {
                let (su, cu) = u.sin_cos();
                let (sv, cv) = v.sin_cos();
                let radial = f.x * cu + f.y * su;
                (
                    f.o + radial * (r * cv) + f.z * (r * sv),
                    (f.y * cu - f.x * su) * (r * cv),
                    radial * (-r * sv) + f.z * (r * cv),
                )
            }
            Surface::Torus { f, major, minor } => {
                let (su, cu) = u.sin_cos();
                let (sv, cv) = v.sin_cos();
                let radial = f.x * cu + f.y * su;
                let rr = major + minor * cv;
                (
                    f.o + radial * rr + f.z * (minor * sv),
                    (f.y * cu - f.x * su) * rr,
                    radial * (-minor * sv) + f.z * (minor * cv),
                )
            }
            Surface::Nurbs(n) => {
                let (u0, u1) = n.udomain();
                let (v0, v1) = n.vdomain();
                // A sliver past the knot range continues the end spans' polynomials, so a
                // point that inverts to just outside the domain (a crossing on the boundary
                // of a face that spans the whole patch) still has a tangent plane; further out
                // the surface is held at its edge.
                // A closed direction wraps instead.
                let (mu, mv) = (NURBS_EXTEND * (u1 - u0), NURBS_EXTEND * (v1 - v0));
                let u = if n.closed[0] {
                    u0 + (u - u0).rem_euclid(u1 - u0)
                } else {
                    u.clamp(u0 - mu, u1 + mu)
                };
                let v = if n.closed[1] {
                    v0 + (v - v0).rem_euclid(v1 - v0)
                } else {
                    v.clamp(v0 - mv, v1 + mv)
                };
                n.ders1(u, v)
            }
            Surface::Extrusion { curve, d } => {
                let (p, c1, _) = curve.eval2(swept_param(curve, u));
                (p + d * v, c1, *d)
            }
            Surface::Revolution { curve, axis } => {
                let (p, c1, _) = curve.eval2(swept_param(curve, v));
                let l = axis.local(p);
                let dl = Vector3::new(c1.dot(axis.x), c1.dot(axis.y), c1.dot(axis.z));
                let (s, c) = u.sin_cos();
                let rot = |w: Vector3| {
                    axis.x * (w.x * c - w.y * s) + axis.y * (w.x * s + w.y * c) + axis.z * w.z
                };
                let pt = axis.o + rot(l);
                let su = axis.x * (-l.x * s - l.y * c) + axis.y * (l.x * c - l.y * s);
                (pt, su, rot(dl))
            }
            Surface::Offset { base, distance } => {
                let n0 = |u: f64, v: f64| base.unit_normal(u, v);
                let (p, su, sv) = base.ders(u, v);
                let n = n0(u, v);
                let h = 1e-6;
                let nu = (n0(u + h, v) - n0(u - h, v)) / (2.0 * h);
                let nv = (n0(u, v + h) - n0(u, v - h)) / (2.0 * h);
                (p + n * *distance, su + nu * *distance, sv + nv * *distance)
            }
        }
    }

    pub fn eval(&self, u: f64, v: f64) -> Point3 {
        self.ders(u, v).0
    }

    /// Unit normal Su x Sv (zero at a singular point).
    /// The inner sheet of a spindle torus as the loader holds it (a negative major radius), or
    /// an offset of one: its Su x Sv is the reverse of the file's, whose parameters are u - pi
    /// and pi - v.
    pub fn is_lemon(&self) -> bool {
        match self {
            Surface::Torus { major, .. } => *major < 0.0,
            Surface::Offset { base, .. } => base.is_lemon(),
            _ => false,
        }
    }

    pub fn unit_normal(&self, u: f64, v: f64) -> Vector3 {
        let (_, su, sv) = self.ders(u, v);
        let n = su.cross(sv);
        let m = n.magnitude();
        if m > 1e-300 {
            n / m
        } else {
            Vector3::new(0.0, 0.0, 0.0)
        }
    }

    pub fn domain(&self) -> Domain {
        let inf = (f64::NEG_INFINITY, f64::INFINITY);
        match self {
            Surface::Plane(_) => Domain {
                u: inf,
                v: inf,
                u_period: None,
                v_period: None,
            },
            Surface::Cylinder { .. } | Surface::Cone { .. } => Domain {
                u: (0.0, TAU),
                v: inf,
                u_period: Some(TAU),
                v_period: None,
            },
            Surface::Sphere { .. } => Domain {
                u: (0.0, TAU),
                v: (-FRAC_PI_2, FRAC_PI_2),
                u_period: Some(TAU),
                v_period: None,
            },
            Surface::Torus { .. } => Domain {
                u: (0.0, TAU),
                v: (0.0, TAU),
                u_period: Some(TAU),
                v_period: Some(TAU),
            },
            Surface::Nurbs(n) => {
                let ((u0, u1), (v0, v1)) = (n.udomain(), n.vdomain());
                Domain {
                    u: (u0, u1),
                    v: (v0, v1),
                    u_period: n.closed[0].then_some(u1 - u0),
                    v_period: n.closed[1].then_some(v1 - v0),
                }
            }
            Surface::Extrusion { curve, .. } => Domain {
                u: curve.domain(),
                v: inf,
                u_period: curve.sweep_period(),
                v_period: None,
            },
            Surface::Revolution { curve, .. } => Domain {
                u: (0.0, TAU),
                v: curve.domain(),
                u_period: Some(TAU),
                v_period: curve.sweep_period(),
            },
            Surface::Offset { base, .. } => base.domain(),
        }
    }

    /// The (u, v) box in which [`Surface::ders`] follows the surface: a B-spline's domain
    /// widened by its [`NURBS_EXTEND`] sliver (past that it is held at its edge); unbounded for
    /// the others.
    pub fn eval_box(&self) -> ((f64, f64), (f64, f64)) {
        let inf = (f64::NEG_INFINITY, f64::INFINITY);
        match self {
            Surface::Nurbs(n) => {
                let ((u0, u1), (v0, v1)) = (n.udomain(), n.vdomain());
                let (mu, mv) = (NURBS_EXTEND * (u1 - u0), NURBS_EXTEND * (v1 - v0));
                let inf = (f64::NEG_INFINITY, f64::INFINITY);
                (
                    if n.closed[0] { inf } else { (u0 - mu, u1 + mu) },
                    if n.closed[1] { inf } else { (v0 - mv, v1 + mv) },
                )
            }
            Surface::Offset { base, .. } => base.eval_box(),
            _ => (inf, inf),
        }
    }

    /// Parameters of the surface point nearest to `p` (closed form for the elementary
    /// surfaces; Newton from `hint` or from a coarse grid otherwise). Periodic parameters are
    /// returned in [start, start + period) of the domain.
    pub fn inverse(&self, p: Point3, hint: Option<(f64, f64)>) -> (f64, f64) {
        let (u, v) = self.inverse_raw(p, hint);
        // Periodic parameters: the representative nearest the hint.
        match hint {
            Some((hu, hv)) => {
                let d = self.domain();
                (
                    nearest_turn(u, hu, d.u_period),
                    nearest_turn(v, hv, d.v_period),
                )
            }
            None => (u, v),
        }
    }

    fn inverse_raw(&self, p: Point3, hint: Option<(f64, f64)>) -> (f64, f64) {
        match self {
            Surface::Plane(f) => {
                let l = f.local(p);
                (l.x, l.y)
            }
            Surface::Cylinder { f, .. } => {
                let l = f.local(p);
                (wrap_from(l.y.atan2(l.x), 0.0), l.z)
            }
            Surface::Cone { f, r, tan } => {
                let l = f.local(p);
                let u = wrap_from(l.y.atan2(l.x), 0.0);
                // Nearest point on the generator line in the (rho, z) half plane.
                let rho = (l.x * l.x + l.y * l.y).sqrt();
                // generator: (r + v tan, v); minimise (r + v tan - rho)^2 + (v - z)^2
                let v = ((rho - r) * tan + l.z) / (1.0 + tan * tan);
                // The far nappe, beyond the apex (r + v tan < 0), is the generator in the
                // opposite half plane, u + pi, where the point's radius is -rho: a EUCLID
                // screw's countersink lies there. The nearer of the two feet.
                let v_far = ((-rho - r) * tan + l.z) / (1.0 + tan * tan);
                let off = |rr: f64, v: f64| (rr - rho).hypot(v - l.z);
                if off(-(r + v_far * tan), v_far) < off(r + v * tan, v) {
                    (wrap_from(u + PI, 0.0), v_far)
                } else {
                    (u, v)
                }
            }
            Surface::Sphere { f, .. } => {
                let l = f.local(p);
                let rho = (l.x * l.x + l.y * l.y).sqrt();
                let u = if rho > 1e-15 {
                    wrap_from(l.y.atan2(l.x), 0.0)
                } else {
                    hint.map(|h| h.0).unwrap_or(0.0)
                };
                (u, l.z.atan2(rho))
            }
            Surface::Torus { f, major, .. } => {
                let l = f.local(p);
                let rho = (l.x * l.x + l.y * l.y).sqrt();
                let u = if rho > 1e-15 {
                    wrap_from(l.y.atan2(l.x), 0.0)
                } else {
                    hint.map(|h| h.0).unwrap_or(0.0)
                };
                (u, wrap_from(l.z.atan2(rho - major), 0.0))
            }
            Surface::Revolution { curve, axis } => {
                let l = axis.local(p);
                // The half plane the profile lies in (a CAD system rotates the part, and its
                // profile with it, about the axis): the angle of its point farthest off it.
                let (a, b) = curve.domain();
                let (a, b) = if a.is_finite() && b.is_finite() {
                    (a, b)
                } else {
                    (-1.0, 1.0)
                };
                let phi = (0..=8)
                    .map(|k| axis.local(curve.eval(a + (b - a) * k as f64 / 8.0)))
                    .max_by(|m, n| m.x.hypot(m.y).total_cmp(&n.x.hypot(n.y)))
                    .map(|m| {
                        if m.x.hypot(m.y) > 0.0 {
                            m.y.atan2(m.x)
                        } else {
                            0.0
                        }
                    })
                    .unwrap_or(0.0);
                let u = wrap_from(l.y.atan2(l.x) - phi, 0.0);
                // Turn the point back into the profile's half plane and project on the profile.
                let rho = (l.x * l.x + l.y * l.y).sqrt();
                let q = axis.global(Vector3::new(rho * phi.cos(), rho * phi.sin(), l.z));
                let (a, b) = curve.domain();
                let v = curve.project(q, a, b);
                // The profile need not be planar: refine with Newton.
                self.newton_inverse(p, (u, v))
            }
            _ => match hint {
                Some(h) => self.newton_inverse(p, h),
                // Newton from the grid points nearest p, the best result: from the nearest alone
                // it can settle on a local minimum (a knurled encoder shaft's helical B-spline,
                // 68 mm per unit of u, whose grid points nearest in space lie on other turns:
                // a face boundary's first sample 0.65 mm off, every (u, v) of the boundary after
                // it wrong, and the face's trace could not start; 12 starts find it).
                None => self
                    .grid_guesses(p, GRID_STARTS)
                    .into_iter()
                    .map(|g| {
                        let (u, v) = self.newton_inverse(p, g);
                        ((u, v), (self.eval(u, v) - p).magnitude2())
                    })
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map_or((0.0, 0.0), |b| b.0),
            },
        }
    }

    /// The `k` points of a grid over the domain nearest to `p`, nearest first: 25 x 25, or two
    /// samples per control point of a B-spline with more (a thread's helicoid of 4.5 turns along
    /// one parameter had 5 grid points per turn, and no start found its crossing's turn), about
    /// 80 x 80 at most.
    fn grid_guesses(&self, p: Point3, k: usize) -> Vec<(f64, f64)> {
        let d = self.domain();
        let fin = |r: (f64, f64)| {
            if r.0.is_finite() && r.1.is_finite() {
                r
            } else {
                (-100.0, 100.0)
            }
        };
        let (u0, u1) = fin(d.u);
        let (v0, v1) = fin(d.v);
        let (nu, nv) = match self {
            Surface::Nurbs(n) => {
                let (a, b) = ((2 * n.nu).max(24) as f64, (2 * n.nv).max(24) as f64);
                // At most about 80 x 80 samples.
                let k = (a * b / 6400.0).sqrt().max(1.0);
                ((a / k).max(24.0) as usize, (b / k).max(24.0) as usize)
            }
            _ => (24, 24),
        };
        let mut all = Vec::with_capacity((nu + 1) * (nv + 1));
        for i in 0..=nu {
            for j in 0..=nv {
                let u = u0 + (u1 - u0) * i as f64 / nu as f64;
                let v = v0 + (v1 - v0) * j as f64 / nv as f64;
                all.push(((u, v), (self.eval(u, v) - p).magnitude2()));
            }
        }
        all.sort_by(|a, b| a.1.total_cmp(&b.1));
        all.into_iter().take(k.max(1)).map(|g| g.0).collect()
    }

    /// Newton on the two orthogonality conditions, with the Gauss-Newton (first-order) Hessian,
    /// damped: a step that moves away from the point is halved until it does not (near a closed
    /// B-spline's seam, or where a derivative nearly vanishes, a full step can jump far off).
    pub fn newton_inverse(&self, p: Point3, start: (f64, f64)) -> (f64, f64) {
        let d = self.domain();
        let (mut u, mut v) = start;
        let (mut q, mut su, mut sv) = self.ders(u, v);
        for _ in 0..50 {
            let r = p - q;
            let r2 = r.magnitude2();
            let a11 = su.dot(su);
            let a12 = su.dot(sv);
            let a22 = sv.dot(sv);
            let b1 = r.dot(su);
            let b2 = r.dot(sv);
            let det = a11 * a22 - a12 * a12;
            if det.abs() < 1e-300 {
                break;
            }
            let du = (b1 * a22 - b2 * a12) / det;
            let dv = (a11 * b2 - a12 * b1) / det;
            let mut t = 1.0;
            let (mut nu, mut nv, mut nq, mut nsu, mut nsv);
            loop {
                nu = u + du * t;
                nv = v + dv * t;
                if d.u_period.is_none() {
                    nu = nu.clamp(d.u.0, d.u.1);
                }
                if d.v_period.is_none() {
                    nv = nv.clamp(d.v.0, d.v.1);
                }
                (nq, nsu, nsv) = self.ders(nu, nv);
                if (p - nq).magnitude2() <= r2 * (1.0 + 1e-9) + 1e-30 {
                    break;
                }
                t *= 0.5;
                if t < 1e-4 {
                    // No step along the Newton direction gets closer: (u, v) is the nearest
                    // point to rounding (an off-surface point, whose steps stop shrinking).
                    return self.wrap_uv(u, v);
                }
            }
            // Converged when the parameters stop moving, or when the surface point does (by
            // under 1e-13 mm: off-surface points converge only linearly, and the last
            // parameter digits then take dozens of steps that move nothing).
            let done = ((nu - u).abs() < 1e-14 * (1.0 + u.abs())
                && (nv - v).abs() < 1e-14 * (1.0 + v.abs()))
                || (nq - q).magnitude2() < 1e-26;
            (u, v, q, su, sv) = (nu, nv, nq, nsu, nsv);
            if done {
                break;
            }
        }
        self.wrap_uv(u, v)
    }

    /// (u, v) with periodic parameters brought into the domain's first period.
    fn wrap_uv(&self, mut u: f64, mut v: f64) -> (f64, f64) {
        let d = self.domain();
        // By the surface's own period: a periodic B-spline, extrusion or profile of revolution
        // has its knot span as period, not 2 pi.
        let wrap = |x: f64, from: f64, p: f64| (from + (x - from).rem_euclid(p)).min(from + p);
        if let Some(pu) = d.u_period {
            u = wrap(u, d.u.0, pu);
        }
        if let Some(pv) = d.v_period {
            v = wrap(v, d.v.0, pv);
        }
        (u, v)
    }

    pub fn transformed(&self, t: &Transform) -> Surface {
        let s = t.scale();
        match self {
            Surface::Plane(f) => Surface::Plane(f.transformed(t)),
            Surface::Cylinder { f, r } => Surface::Cylinder {
                f: f.transformed(t),
                r: r * s,
            },
            Surface::Cone { f, r, tan } => Surface::Cone {
                f: f.transformed(t),
                r: r * s,
                tan: *tan,
            },
            Surface::Sphere { f, r } => Surface::Sphere {
                f: f.transformed(t),
                r: r * s,
            },
            Surface::Torus { f, major, minor } => Surface::Torus {
                f: f.transformed(t),
                major: major * s,
                minor: minor * s,
            },
            Surface::Nurbs(n) => {
                let mut m = (**n).clone();
                m.transform(|p| t.point(p));
                Surface::Nurbs(Arc::new(m))
            }
            Surface::Extrusion { curve, d } => Surface::Extrusion {
                curve: Arc::new(curve.transformed(t)),
                d: t.vector(*d),
            },
            Surface::Revolution { curve, axis } => Surface::Revolution {
                curve: Arc::new(curve.transformed(t)),
                axis: axis.transformed(t),
            },
            Surface::Offset { base, distance } => Surface::Offset {
                base: Arc::new(base.transformed(t)),
                distance: distance * s,
            },
        }
    }
}

#[cfg(test)]
impl Surface {
    /// The bilinear B-spline patch over [0, 1]^2 with the corner points `ctrl` (u-major:
    /// (0, 0), (0, 1), (1, 0), (1, 1)), homogeneous.
    pub fn bilinear(ctrl: Vec<[f64; 4]>) -> Surface {
        Surface::patch(1, (0.0, 1.0), (0.0, 1.0), ctrl)
    }

    /// The Bezier patch of degree `udeg` x 1 over `u` x `v` with the control points `ctrl`
    /// (u-major, two per row), homogeneous, non-rational.
    pub fn patch(udeg: usize, u: (f64, f64), v: (f64, f64), ctrl: Vec<[f64; 4]>) -> Surface {
        let mut uknots = vec![u.0; udeg + 1];
        uknots.extend(vec![u.1; udeg + 1]);
        Surface::Nurbs(Arc::new(crate::brep::nurbs::NurbsSurf {
            udeg,
            vdeg: 1,
            uknots,
            vknots: vec![v.0, v.0, v.1, v.1],
            nu: ctrl.len() / 2,
            nv: 2,
            ctrl,
            rational: false,
            closed: [false, false],
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tilted() -> Frame {
        Frame::from_axis_ref(
            Point3::new(1.0, 2.0, 3.0),
            Some(Vector3::new(0.2, -0.3, 1.0)),
            Some(Vector3::new(1.0, 0.5, 0.0)),
        )
        .unwrap()
    }

    #[test]
    fn derivatives_and_inverse_of_elementary_surfaces() {
        let f = tilted();
        let surfaces = [
            Surface::Plane(f),
            Surface::Cylinder { f, r: 3.0 },
            Surface::Cone {
                f,
                r: 3.0,
                tan: 0.4,
            },
            Surface::Sphere { f, r: 3.0 },
            Surface::Torus {
                f,
                major: 5.0,
                minor: 1.5,
            },
            Surface::Extrusion {
                curve: Arc::new(Curve3::Circle { f, r: 2.0 }),
                d: Vector3::new(0.0, 0.1, 1.0),
            },
            Surface::Revolution {
                curve: Arc::new(Curve3::Line {
                    o: Point3::new(3.0, 0.0, 0.0),
                    d: Vector3::new(0.3, 0.0, 1.0),
                }),
                axis: Frame::WORLD,
            },
        ];
        let h = 1e-6;
        for s in &surfaces {
            for &(u, v) in &[(0.3, 0.2), (2.0, -0.7), (4.5, 1.1)] {
                let (p, su, sv) = s.ders(u, v);
                let nu = (s.eval(u + h, v) - s.eval(u - h, v)) / (2.0 * h);
                let nv = (s.eval(u, v + h) - s.eval(u, v - h)) / (2.0 * h);
                assert!((nu - su).magnitude() < 1e-6, "{} su", s.kind());
                assert!((nv - sv).magnitude() < 1e-6, "{} sv", s.kind());
                let (iu, iv) = s.inverse(p, Some((u + 0.01, v - 0.01)));
                assert!(
                    (s.eval(iu, iv) - p).magnitude() < 1e-9,
                    "{} inverse",
                    s.kind()
                );
            }
        }
    }

    /// A cone is both nappes of its formula: a point beyond the apex (r + v tan < 0, a EUCLID
    /// screw's countersink) inverts to its own parameters, not to the foot on the near nappe
    /// (which was 14 mm off); a point off the surface goes to the nearer nappe.
    #[test]
    fn inverse_reaches_the_far_nappe_of_a_cone() {
        let f = tilted();
        let cone = Surface::Cone {
            f,
            r: 5.0,
            tan: 1.0,
        };
        for &(u, v) in &[
            (0.3, -10.0),
            (2.0, -15.0),
            (4.5, -7.5),
            (1.0, 3.0),
            (5.9, -4.0),
        ] {
            let p = cone.eval(u, v);
            let (iu, iv) = cone.inverse(p, None);
            assert!(
                (cone.eval(iu, iv) - p).magnitude() < 1e-9,
                "v {v}: ({iu}, {iv})"
            );
            assert!((iv - v).abs() < 1e-9, "v {v}: ({iu}, {iv})");
        }
        // 0.2 off the far nappe along its normal, at radius -(5 - 12) = 7 across the axis.
        let (u, v) = (1.0, -12.0);
        let q = cone.eval(u, v) + cone.unit_normal(u, v) * 0.2;
        let (iu, iv) = cone.inverse(q, None);
        assert!(((cone.eval(iu, iv) - q).magnitude() - 0.2).abs() < 1e-9);
    }

    #[test]
    fn inverse_without_a_hint_finds_the_turn_of_a_long_helicoid() {
        // A thread flank as one rational B-spline (a SolidWorks brass nozzle): degree 1 across
        // the flank (radius 2 to 2.7, 0.3 mm of rise), degree 2 along 4.5 turns of pitch 1 mm
        // in 18 quarter-turn arcs (37 control points). A 25 x 25 grid had 5 points per turn,
        // and from none of the 16 nearest did Newton reach the point's turn.
        let surf = Surface::Nurbs(Arc::new(
            crate::brep::nurbs::helix_band([(2.0, 0.0), (2.7, 0.3)], 1.0, 18).detect_closed(),
        ));
        for k in 0..40 {
            let (u, v) = (1.0, 0.37 + 0.43 * k as f64);
            let p = surf.eval(u, v);
            let (iu, iv) = surf.inverse(p, None);
            let off = (surf.eval(iu, iv) - p).magnitude();
            assert!(off < 1e-6, "v {v}: inverse ({iu}, {iv}) is {off} mm off");
        }
    }
}
