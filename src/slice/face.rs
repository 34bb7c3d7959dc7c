//! Per-face preparation: which exact form a horizontal section of the face takes, its z range,
//! and the heights where a section of it degenerates.

use super::uvtest::UvBoundary;
use crate::brep::curve::Curve3;
use crate::brep::surface::Surface;
use crate::brep::topology::{Face, Solid};
use std::sync::OnceLock;
use truck_base::cgmath64::{InnerSpace, Point3, Vector3};

/// |axis . z| above this: the axis is vertical (sections are circles).
pub const VERTICAL: f64 = 1.0 - 1e-12;
/// |axis . z| below this: the axis is horizontal.
pub const HORIZONTAL: f64 = 1e-12;
/// |axis . z| at least this (and not vertical): a cylinder's sections are ellipses written
/// directly (below it, closer to horizontal, they are traced: the ellipse gets long and thin).
pub const TILTED: f64 = 0.01;

/// The exact shape of the face's sections.
#[derive(Clone, Debug)]
pub enum FaceKind {
    /// A horizontal plane: no section except exactly at its height (handled by perturbation).
    HorizontalPlane { z: f64 },
    /// A non-horizontal plane: straight lines.
    Plane,
    /// Revolution about a vertical axis: circles about its point at the section's height
    /// ([`FaceKind::axis_at`]). The axis passes through (cx, cy, oz) and moves (sx, sy) in x and
    /// y per unit of z: within [`VERTICAL`] of vertical it may lean 1.4e-6 (an assembly's
    /// rotation written to 16 digits), which moves the centre 14 nm over 10 mm.
    VerticalRevolution {
        cx: f64,
        cy: f64,
        oz: f64,
        sx: f64,
        sy: f64,
    },
    /// A sphere (any axis): one circle.
    Sphere { c: Point3, r: f64 },
    /// A cylinder with a horizontal axis: 0, 1 or 2 lines.
    HorizontalCylinder,
    /// A cylinder whose axis is neither vertical nor within [`TILTED`] of horizontal: one
    /// ellipse, as cubics within a bound of it.
    TiltedCylinder,
    /// A cone with a tilted axis that every horizontal plane cuts in an ellipse (its axis
    /// steeper than its generators): the ellipse, fitted.
    TiltedCone,
    /// A linear extrusion along z (or a B-spline surface that is one): the profile curve, run
    /// forwards (increasing parameter) by the section when `forward`.
    VerticalExtrusion { profile: Curve3, forward: bool },
    /// Everything else: traced.
    Generic,
}

pub struct PreparedFace {
    pub index: usize,
    pub kind: FaceKind,
    pub zmin: f64,
    pub zmax: f64,
    /// +1 when the outward normal is Su x Sv.
    pub sign: f64,
    uv: OnceLock<UvBoundary>,
    /// Heights of the surface on the seed grid over the uv box (the same at every layer).
    grid: OnceLock<Vec<f64>>,
    /// (u, v) of the interior z extremes found when the solid was prepared (the bottom of a
    /// dome that a tilted surface of revolution turns down): seeds for closed sections too
    /// small for the grid.
    pub extremes: Vec<(f64, f64)>,
}

impl FaceKind {
    /// A revolution about the (nearly vertical) axis through `o` along `dir`.
    fn vertical_revolution(o: Point3, dir: Vector3) -> FaceKind {
        FaceKind::VerticalRevolution {
            cx: o.x,
            cy: o.y,
            oz: o.z,
            sx: dir.x / dir.z,
            sy: dir.y / dir.z,
        }
    }

    /// Where the axis of a [`FaceKind::VerticalRevolution`] meets the plane z = h (None for the
    /// other kinds).
    pub fn axis_at(&self, h: f64) -> Option<(f64, f64)> {
        match *self {
            FaceKind::VerticalRevolution { cx, cy, oz, sx, sy } => {
                Some((cx + sx * (h - oz), cy + sy * (h - oz)))
            }
            _ => None,
        }
    }
}

fn axis_dot(f: &crate::brep::frame::Frame) -> f64 {
    f.z.z
}

/// A B-spline surface that is a vertical ruled extrusion of a curve: degree 1 with two rows in one
/// direction, rows equal up to one vertical translation, same weights. Returns the profile curve
/// (the first row).
fn ruled_vertical(n: &crate::brep::nurbs::NurbsSurf) -> Option<(Curve3, bool)> {
    use crate::brep::nurbs::Nurbs3;
    let tol = 1e-9;
    // v direction ruled (rows along u, two columns)
    if n.vdeg == 1 && n.nv == 2 {
        let dz = n.cp(0, 1)[2] / n.cp(0, 1)[3] - n.cp(0, 0)[2] / n.cp(0, 0)[3];
        if dz.abs() > tol
            && (0..n.nu).all(|i| {
                let (a, b) = (n.cp(i, 0), n.cp(i, 1));
                (a[3] - b[3]).abs() < 1e-12
                    && (a[0] / a[3] - b[0] / b[3]).abs() < tol
                    && (a[1] / a[3] - b[1] / b[3]).abs() < tol
                    && ((b[2] / b[3] - a[2] / a[3]) - dz).abs() < tol
            })
        {
            return Some((
                Curve3::Nurbs(std::sync::Arc::new(Nurbs3 {
                    degree: n.udeg,
                    knots: n.uknots.clone(),
                    ctrl: (0..n.nu).map(|i| *n.cp(i, 0)).collect(),
                    rational: n.rational,
                })),
                true,
            ));
        }
    }
    if n.udeg == 1 && n.nu == 2 {
        let dz = n.cp(1, 0)[2] / n.cp(1, 0)[3] - n.cp(0, 0)[2] / n.cp(0, 0)[3];
        if dz.abs() > tol
            && (0..n.nv).all(|j| {
                let (a, b) = (n.cp(0, j), n.cp(1, j));
                (a[3] - b[3]).abs() < 1e-12
                    && (a[0] / a[3] - b[0] / b[3]).abs() < tol
                    && (a[1] / a[3] - b[1] / b[3]).abs() < tol
                    && ((b[2] / b[3] - a[2] / a[3]) - dz).abs() < tol
            })
        {
            return Some((
                Curve3::Nurbs(std::sync::Arc::new(Nurbs3 {
                    degree: n.vdeg,
                    knots: n.vknots.clone(),
                    ctrl: (0..n.nv).map(|j| *n.cp(0, j)).collect(),
                    rational: n.rational,
                })),
                false,
            ));
        }
    }
    None
}

/// Is a vertical extrusion's profile level (its z range within 1e-6 mm)? The section of a face
/// swept up from a level profile is the profile's plan between the crossings, found by projecting
/// them onto it in x, y. A profile that climbs (a thread's crest: a B-spline band on a cylinder,
/// its rows a helix of 9 turns) overlaps itself in plan, the projection lands on any turn, and
/// the piece ran the wrong way round (build123d M6 screw: "open section chains"). Such a face
/// is traced instead.
fn level_profile(c: &Curve3) -> bool {
    const LEVEL: f64 = 1e-6;
    let (a, b) = c.domain();
    if !(a.is_finite() && b.is_finite()) {
        return match c {
            Curve3::Line { d, .. } => d.z.abs() <= 1e-12 * d.magnitude(),
            _ => true,
        };
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut add = |z: f64| {
        lo = lo.min(z);
        hi = hi.max(z);
    };
    if let Curve3::Nurbs(n) = c {
        for q in &n.ctrl {
            add(q[2] / q[3]);
        }
    }
    for i in 0..=64 {
        add(c.eval(a + (b - a) * i as f64 / 64.0).z);
    }
    hi - lo <= LEVEL
}

/// `sign`: +1 when the face's outward normal is Su x Sv.
pub fn classify(s: &Surface, sign: f64) -> FaceKind {
    let z = Vector3::new(0.0, 0.0, 1.0);
    match s {
        Surface::Plane(f) => {
            if f.z.z.abs() > VERTICAL {
                FaceKind::HorizontalPlane { z: f.o.z }
            } else {
                FaceKind::Plane
            }
        }
        Surface::Cylinder { f, .. } => {
            let d = axis_dot(f).abs();
            if d > VERTICAL {
                FaceKind::vertical_revolution(f.o, f.z)
            } else if d < HORIZONTAL {
                FaceKind::HorizontalCylinder
            } else if d >= TILTED {
                FaceKind::TiltedCylinder
            } else {
                FaceKind::Generic
            }
        }
        Surface::Cone { f, tan, .. }
            if axis_dot(f).abs() <= VERTICAL && {
                let hz = (f.z.x * f.z.x + f.z.y * f.z.y).sqrt();
                f.z.z.abs() - tan.abs() * hz >= TILTED
            } =>
        {
            FaceKind::TiltedCone
        }
        Surface::Cone { f, .. } | Surface::Torus { f, .. } => {
            if axis_dot(f).abs() > VERTICAL {
                FaceKind::vertical_revolution(f.o, f.z)
            } else {
                FaceKind::Generic
            }
        }
        Surface::Sphere { f, r } => FaceKind::Sphere { c: f.o, r: *r },
        Surface::Revolution { axis, .. } => {
            if axis.z.z.abs() > VERTICAL {
                FaceKind::vertical_revolution(axis.o, axis.z)
            } else {
                FaceKind::Generic
            }
        }
        Surface::Extrusion { curve, d } => {
            let dn = d.normalize();
            if dn.z.abs() > VERTICAL && level_profile(curve) {
                let (a, b) = curve.domain();
                let um = if a.is_finite() && b.is_finite() {
                    0.5 * (a + b)
                } else {
                    0.0
                };
                let t = z.cross(s.unit_normal(um, 0.0) * sign);
                let forward = t.dot(curve.deriv(um)) > 0.0;
                FaceKind::VerticalExtrusion {
                    profile: (**curve).clone(),
                    forward,
                }
            } else {
                FaceKind::Generic
            }
        }
        Surface::Nurbs(n) => match ruled_vertical(n) {
            Some((profile, along_u)) if level_profile(&profile) => {
                let (u0, u1) = n.udomain();
                let (v0, v1) = n.vdomain();
                let (u, v) = if along_u {
                    (0.5 * (u0 + u1), v0)
                } else {
                    (u0, 0.5 * (v0 + v1))
                };
                let (_, su, sv) = s.ders(u, v);
                let t = z.cross(s.unit_normal(u, v) * sign);
                let forward = t.dot(if along_u { su } else { sv }) > 0.0;
                FaceKind::VerticalExtrusion { profile, forward }
            }
            _ => FaceKind::Generic,
        },
        Surface::Offset { .. } => FaceKind::Generic,
    }
}

impl PreparedFace {
    pub fn new(
        solid: &Solid,
        index: usize,
        face: &Face,
        edge_ranges: &[(f64, f64)],
    ) -> PreparedFace {
        let sign = if face.same_sense { 1.0 } else { -1.0 };
        let kind = classify(&face.surface, sign);
        let (mut zmin, mut zmax) = (f64::INFINITY, f64::NEG_INFINITY);
        let uv = OnceLock::new();
        for l in &face.loops {
            for oe in &l.edges {
                // The curve's range and its vertices (a writer's vertex can lie off the curve:
                // the plane between them crosses the loop in that gap).
                let (a, b) = edge_ranges[oe.edge];
                let [v0, v1] = solid.edges[oe.edge].vertices;
                zmin = zmin.min(a).min(v0.z).min(v1.z);
                zmax = zmax.max(b).max(v0.z).max(v1.z);
            }
            if let Some(p) = l.vertex {
                zmin = zmin.min(p.z);
                zmax = zmax.max(p.z);
            }
        }
        // Interior extremes the boundary does not show.
        match &face.surface {
            Surface::Sphere { f, r } => {
                zmin = zmin.min(f.o.z - r);
                zmax = zmax.max(f.o.z + r);
            }
            Surface::Torus { f, major, minor } => {
                let h = (f.x.z.abs() + f.y.z.abs()) * (major + minor) + f.z.z.abs() * minor;
                zmin = zmin.min(f.o.z - h);
                zmax = zmax.max(f.o.z + h);
            }
            Surface::Nurbs(n) => {
                for c in &n.ctrl {
                    let z = c[2] / c[3];
                    zmin = zmin.min(z);
                    zmax = zmax.max(z);
                }
            }
            Surface::Plane(_) | Surface::Cylinder { .. } | Surface::Cone { .. } => {
                // Extremes of planes, cylinders and cones lie on the boundary, except a cone's
                // apex inside its face and the curved silhouettes of tilted cylinders/cones
                // between boundary samples: pad.
                if let Some(z) = apex_z(face, zmin, zmax, || {
                    uv.get_or_init(|| UvBoundary::new(solid, face))
                }) {
                    zmin = zmin.min(z);
                    zmax = zmax.max(z);
                }
                if !matches!(
                    kind,
                    FaceKind::VerticalRevolution { .. }
                        | FaceKind::Plane
                        | FaceKind::HorizontalPlane { .. }
                ) {
                    let pad = (zmax - zmin).abs() * 0.05 + 1e-6;
                    zmin -= pad;
                    zmax += pad;
                }
            }
            _ => {
                // Extrusions, revolutions, offsets: sample the face's uv box (kept for slicing).
                let uvb = uv.get_or_init(|| UvBoundary::new(solid, face));
                let (u0, v0, u1, v1) = uvb.bbox;
                if u0.is_finite() && v0.is_finite() {
                    for i in 0..=16 {
                        for j in 0..=16 {
                            let p = face.surface.eval(
                                u0 + (u1 - u0) * i as f64 / 16.0,
                                v0 + (v1 - v0) * j as f64 / 16.0,
                            );
                            zmin = zmin.min(p.z);
                            zmax = zmax.max(p.z);
                        }
                    }
                }
                let pad = (zmax - zmin).abs() * 0.05 + 1e-6;
                zmin -= pad;
                zmax += pad;
            }
        }
        PreparedFace {
            index,
            kind,
            zmin,
            zmax,
            sign,
            uv,
            grid: OnceLock::new(),
            extremes: Vec::new(),
        }
    }

    /// This face with its parameter-space boundary already built (from the same face loops).
    pub fn with_uv(self, uvb: UvBoundary) -> PreparedFace {
        let _ = self.uv.set(uvb);
        self
    }

    pub fn uv<'a>(&'a self, solid: &Solid, face: &Face) -> &'a UvBoundary {
        self.uv.get_or_init(|| UvBoundary::new(solid, face))
    }

    /// z of the surface at the (n + 1) x (n + 1) grid points (u0 + i du, v0 + j dv) of the box
    /// (u0, v0, u1, v1), index i (n + 1) + j; computed once per face (the box and n must be the
    /// same at every call: the uv box of the face and the tracer's grid size).
    pub fn grid_z(&self, face: &Face, bbox: (f64, f64, f64, f64), n: usize) -> &[f64] {
        self.grid.get_or_init(|| {
            let (u0, v0, u1, v1) = bbox;
            let (du, dv) = ((u1 - u0) / n as f64, (v1 - v0) / n as f64);
            (0..=n)
                .flat_map(|i| (0..=n).map(move |j| (i, j)))
                .map(|(i, j)| face.surface.eval(u0 + du * i as f64, v0 + dv * j as f64).z)
                .collect()
        })
    }

    /// Outward unit normal of the face at (u, v).
    pub fn normal(&self, face: &Face, u: f64, v: f64) -> Vector3 {
        face.surface.unit_normal(u, v) * self.sign
    }
}

/// Heights at which the faces' sections degenerate: vertices, horizontal planes, the tops and
/// bottoms of spheres, tori and horizontal cylinders, cone apexes.
pub fn critical_heights(solid: &Solid) -> Vec<f64> {
    let mut z = Vec::new();
    for e in &solid.edges {
        z.push(e.start.z);
        z.push(e.end.z);
    }
    for f in solid.faces() {
        for l in &f.loops {
            if let Some(p) = l.vertex {
                z.push(p.z);
            }
        }
        match &f.surface {
            Surface::Plane(fr) if fr.z.z.abs() > VERTICAL => z.push(fr.o.z),
            Surface::Sphere { f: fr, r } => {
                z.push(fr.o.z + r);
                z.push(fr.o.z - r);
            }
            Surface::Torus {
                f: fr,
                major,
                minor,
            } if fr.z.z.abs() > VERTICAL => {
                z.push(fr.o.z + minor);
                z.push(fr.o.z - minor);
                let _ = major;
            }
            Surface::Cylinder { f: fr, r } if fr.z.z.abs() < HORIZONTAL => {
                z.push(fr.o.z + r);
                z.push(fr.o.z - r);
            }
            Surface::Cone { f: fr, r, tan } => {
                z.push((fr.o + fr.z * (-r / tan)).z);
            }
            _ => {}
        }
    }
    z.sort_by(f64::total_cmp);
    z.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    z
}

/// The z of a cone's apex where its face reaches it beyond the boundary's z range
/// [`lo`, `hi`], else None. An Inventor drill point is one face bounded by a single circle
/// round a tilted cone's apex, with no vertex at the apex: a plane between the apex and the
/// circle cuts a closed ellipse inside the face that no edge crosses.
pub fn apex_z<'a>(
    face: &Face,
    lo: f64,
    hi: f64,
    uv: impl FnOnce() -> &'a UvBoundary,
) -> Option<f64> {
    let Surface::Cone { f, r, tan } = &face.surface else {
        return None;
    };
    let va = -r / tan;
    let z = (f.o + f.z * va).z;
    if !z.is_finite() || (lo - 1e-12..=hi + 1e-12).contains(&z) {
        return None;
    }
    let uvb = uv();
    let dv = 1e-7 * (1.0 + va.abs());
    let reaches = (0..8).any(|k| {
        let u = std::f64::consts::TAU * (k as f64 + 0.5) / 8.0;
        [va + dv, va - dv]
            .iter()
            .any(|&v| uvb.contains(u, v) == Some(true))
    });
    reaches.then_some(z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brep::frame::Frame;
    use crate::brep::topology::{Edge, Loop};
    use truck_base::cgmath64::Vector3;

    /// A cylinder of radius 11 whose axis leans 1e-6 from vertical (an assembly rotation written
    /// to 16 digits: a FreeCAD pole clamp's arc centres were 69 pm off OCCT's) is cut into
    /// circles about where the axis meets each plane: 10 mm up, 1e-5 mm from the axis's
    /// origin, every point of the circle on the surface.
    #[test]
    fn a_barely_leaning_axis_centres_each_circle_where_it_meets_the_plane() {
        let f = Frame::from_axis_ref(
            Point3::new(1.0, 2.0, 0.0),
            Some(Vector3::new(1e-6, 0.0, 1.0)),
            Some(Vector3::new(1.0, 0.0, 0.0)),
        )
        .unwrap();
        let s = Surface::Cylinder { f, r: 11.0 };
        let kind = classify(&s, 1.0);
        let (x, y) = kind.axis_at(10.0).expect("a vertical revolution");
        assert!(
            (x - (1.0 + 1e-5)).abs() < 1e-15 && (y - 2.0).abs() < 1e-15,
            "{x} {y}"
        );
        for k in 0..8 {
            let a = k as f64 * std::f64::consts::FRAC_PI_4;
            let p = Point3::new(x + 11.0 * a.cos(), y + 11.0 * a.sin(), 10.0);
            let (u, v) = s.inverse(p, None);
            assert!((s.eval(u, v) - p).magnitude() < 1e-10, "{a}");
        }
    }

    /// A triangle of lines on the plane y = 0 whose curves all lie at z >= 0 while the writer
    /// left the vertex at the origin 5.7 um below them (a Creo corner): a plane between the
    /// vertex and the curves' ends crosses the loop in the vertex's gaps, so the face's z range
    /// must reach the vertex (the face was skipped and its two gap crossings left unmatched).
    #[test]
    fn a_face_z_range_reaches_a_vertex_below_its_curves() {
        let p = |x: f64, z: f64| Point3::new(x, 0.0, z);
        let line = Edge::line;
        let low = p(0.0, -0.0057);
        let edges = vec![
            line(p(0.0, 0.0), p(1.0, 0.0), low, p(1.0, 0.0)),
            line(p(1.0, 0.0), p(0.0, 1.0), p(1.0, 0.0), p(0.0, 1.0)),
            line(p(0.0, 1.0), p(0.0, 0.0), p(0.0, 1.0), low),
        ];
        let face = Face {
            id: 1,
            surface: Surface::Plane(Frame {
                o: p(0.0, 0.0),
                x: Vector3::new(1.0, 0.0, 0.0),
                y: Vector3::new(0.0, 0.0, 1.0),
                z: Vector3::new(0.0, -1.0, 0.0),
            }),
            same_sense: true,
            loops: vec![Loop::of_edges(2, 3)],
        };
        let solid = Solid::of_face(face.clone(), edges);
        let ranges = [(0.0, 0.0), (0.0, 1.0), (0.0, 1.0)];
        let pf = PreparedFace::new(&solid, 0, &face, &ranges);
        assert!(pf.zmin <= -0.0057, "{}", pf.zmin);
        assert!(pf.zmax >= 1.0, "{}", pf.zmax);
    }

    /// A thread's crest as one rational B-spline band on a cylinder of radius 3: degree 1
    /// across (0.3 mm straight up), 4.5 turns of pitch 1 mm along. It is ruled vertically, but
    /// its profile climbs and overlaps itself in plan (a build123d M6 screw: the crest's section
    /// ran the wrong way round, "open section chains"): it is traced. The same band on a level
    /// circle is still a vertical extrusion.
    #[test]
    fn a_band_swept_up_from_a_climbing_profile_is_traced() {
        let band = |pitch: f64| {
            Surface::Nurbs(std::sync::Arc::new(crate::brep::nurbs::helix_band(
                [(3.0, 0.0), (3.0, 0.3)],
                pitch,
                18,
            )))
        };
        assert!(matches!(classify(&band(1.0), 1.0), FaceKind::Generic));
        assert!(matches!(
            classify(&band(0.0), 1.0),
            FaceKind::VerticalExtrusion { .. }
        ));
    }
}
