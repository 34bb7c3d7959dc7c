//! STEP topology entities -> solids with shared edges.

use super::access::Ent;
use super::error::{Result, StepError};
use super::geometry::GeomReader;
use crate::brep::curve::{CompositePart, Curve3};
use crate::brep::surface::Surface;
use crate::brep::topology::{Edge, Face, Loop, OrientedEdge, Shell, Solid};
use std::collections::HashMap;
use std::sync::Arc;
use truck_base::cgmath64::{InnerSpace, Point3};

/// ORIENTED_FACE / ORIENTED_CLOSED_SHELL wrappers followed before giving up (cycles in hostile
/// files would otherwise recurse until the stack overflows, which no catch_unwind can stop).
const MAX_WRAPPERS: usize = 16;
/// An EDGE_CURVE whose vertices lie farther than this from its curve is an error, not a warning:
/// real exports stay below 0.01 mm (the worst in models/real is 0.005), and a section through a
/// face whose edges miss their geometry by millimetres is meaningless (and slow to trace).
pub const MAX_VERTEX_GAP_MM: f64 = 1.0;

/// Reads the shells of one solid; edges are shared through the EDGE_CURVE ids.
pub struct TopoReader<'g, 'a> {
    pub g: &'g GeomReader<'a>,
    edges: Vec<Edge>,
    edge_of: HashMap<u64, usize>,
    poly_edge_of: HashMap<(u64, u64), usize>,
    /// Problems that do not stop the load, entity-named.
    pub warnings: Vec<String>,
    /// EDGE_CURVEs whose vertices lie off their curve: (id, gap mm).
    off_curve: Vec<(u64, f64)>,
    /// Edges whose vertices lie more than MAX_VERTEX_GAP_MM off their curve: index ->
    /// (EDGE_CURVE id, gap mm). Kept only where the curve's ends meet their loop neighbours'.
    far_vertices: HashMap<usize, (u64, f64)>,
    /// Face surfaces written as a TOROIDAL_SURFACE with a negative major radius.
    negative_tori: Vec<u64>,
    /// Edges already taken the other way round between their vertices (loader fixes).
    turned: Vec<usize>,
}

impl<'g, 'a> TopoReader<'g, 'a> {
    pub fn new(g: &'g GeomReader<'a>) -> Self {
        TopoReader {
            g,
            edges: Vec::new(),
            edge_of: HashMap::new(),
            poly_edge_of: HashMap::new(),
            warnings: Vec::new(),
            off_curve: Vec::new(),
            far_vertices: HashMap::new(),
            negative_tori: Vec::new(),
            turned: Vec::new(),
        }
    }

    /// A MANIFOLD_SOLID_BREP, BREP_WITH_VOIDS, FACETED_BREP or a bare (ORIENTED_)CLOSED_SHELL.
    pub fn solid(mut self, id: u64) -> Result<(Solid, Vec<String>)> {
        let e = self.g.acc.ent(id, None)?;
        let name = e.string(0);
        let mut shells = Vec::new();
        match e.name() {
            "MANIFOLD_SOLID_BREP" | "FACETED_BREP" => {
                shells.push(self.shell(e.refr(1, "outer shell")?, Some(&e), false, false, 0)?);
            }
            "BREP_WITH_VOIDS" | "FACETED_BREP_AND_BREP_WITH_VOIDS" => {
                shells.push(self.shell(e.refr(1, "outer shell")?, Some(&e), false, false, 0)?);
                for v in e.refs(2, "voids")? {
                    shells.push(self.shell(v, Some(&e), false, true, 0)?);
                }
            }
            "CLOSED_SHELL" | "ORIENTED_CLOSED_SHELL" | "OPEN_SHELL" => {
                shells.push(self.shell(id, None, false, false, 0)?);
            }
            other => return Err(e.err(format!("{other} is not a solid"))),
        }
        if !self.off_curve.is_empty() {
            let worst = self.off_curve.iter().map(|x| x.1).fold(0.0, f64::max);
            let list: Vec<String> = self
                .off_curve
                .iter()
                .take(6)
                .map(|(i, g)| format!("#{i} ({g:.1e})"))
                .collect();
            self.warnings.push(format!(
                "entity #{id}: {} EDGE_CURVEs have vertices up to {worst:.1e} mm off their curve (the curve is used): {}{}",
                self.off_curve.len(),
                list.join(", "),
                if self.off_curve.len() > 6 { ", ..." } else { "" }
            ));
        }
        let mut tori = std::mem::take(&mut self.negative_tori);
        tori.sort_unstable();
        tori.dedup();
        if !tori.is_empty() {
            let list: Vec<String> = tori.iter().take(6).map(|i| format!("#{i}")).collect();
            self.warnings.push(format!(
                "{} face surfaces are TOROIDAL_SURFACEs with a negative major radius (held as written; OCCT reads its magnitude, the same points): {}{}",
                tori.len(),
                list.join(", "),
                if tori.len() > 6 { ", ..." } else { "" }
            ));
        }
        self.turn_backward_arcs(shells.iter().flat_map(|s| &s.faces));
        let solid = Solid {
            id,
            name,
            shells,
            edges: self.edges,
        };
        Ok((solid, self.warnings))
    }

    /// The OPEN_SHELLs `shells` of the surface model `id` (KiCad, FreeCAD), read with their
    /// edges shared as in a solid and sewn (see [`super::sew`]) into one solid per closed
    /// component.
    pub fn surface_model(
        mut self,
        id: u64,
        shells: &[u64],
    ) -> Result<(super::sew::Sewn, Vec<String>)> {
        let name = self.g.acc.ent(id, None)?.string(0);
        let mut faces = Vec::new();
        for &sh in shells {
            let s = self.shell(sh, None, false, false, 0)?;
            faces.extend(s.faces.into_iter().map(|f| (sh, f)));
        }
        self.turn_backward_arcs(faces.iter().map(|(_, f)| f));
        let sewn = super::sew::sew(&name, faces, self.edges);
        Ok((sewn, self.warnings))
    }

    fn shell(
        &mut self,
        id: u64,
        from: Option<&Ent>,
        flip: bool,
        void: bool,
        depth: usize,
    ) -> Result<Shell> {
        let e = self.g.acc.ent(id, from)?;
        match e.name() {
            "ORIENTED_CLOSED_SHELL" | "ORIENTED_OPEN_SHELL" => {
                if depth >= MAX_WRAPPERS {
                    return Err(e.err(format!(
                        "oriented shells nest more than {MAX_WRAPPERS} deep (a reference cycle?)"
                    )));
                }
                let inner = e.refr(2, "shell element")?;
                let orient = e.boolean(3, "orientation")?;
                let mut s = self.shell(inner, Some(&e), flip ^ !orient, void, depth + 1)?;
                s.id = id;
                Ok(s)
            }
            "CLOSED_SHELL" | "OPEN_SHELL" => {
                let mut faces = Vec::new();
                for f in e.refs(1, "faces")? {
                    faces.push(self.face(f, &e, flip, 0)?);
                }
                if faces.is_empty() {
                    return Err(e.err("shell without faces"));
                }
                Ok(Shell { id, faces, void })
            }
            other => Err(e.err(format!("{other} is not a shell"))),
        }
    }

    fn face(&mut self, id: u64, shell: &Ent, flip: bool, depth: usize) -> Result<Face> {
        let e = self.g.acc.ent(id, Some(shell))?;
        match e.name() {
            "ADVANCED_FACE" | "FACE_SURFACE" => {}
            "ORIENTED_FACE" => {
                if depth >= MAX_WRAPPERS {
                    return Err(e.err(format!(
                        "oriented faces nest more than {MAX_WRAPPERS} deep (a reference cycle?)"
                    )));
                }
                let inner = e.refr(2, "face element")?;
                let orient = e.boolean(3, "orientation")?;
                let mut f = self.face(inner, &e, flip ^ !orient, depth + 1)?;
                f.id = id;
                return Ok(f);
            }
            "FACE" => return Err(e.err("a FACE without surface geometry cannot be sliced")),
            other => return Err(e.err(format!("{other} is not a face"))),
        }
        let sid = e.refr(2, "face geometry")?;
        let surface = self.g.surface(sid, Some(&e))?;
        let same_sense = e.boolean(3, "same sense")? ^ self.g.turned_parameters(sid, &surface);
        if surface.is_lemon() && !self.g.turned_parameters(sid, &surface) {
            self.negative_tori.push(sid);
        }
        let mut loops = Vec::new();
        for b in e.refs(1, "bounds")? {
            let be = self.g.acc.ent(b, Some(&e))?;
            if be.name() != "FACE_BOUND" && be.name() != "FACE_OUTER_BOUND" {
                return Err(be.err("is not a FACE_BOUND"));
            }
            let orient = be.boolean(2, "orientation")?;
            let mut l = self.loop_(be.refr(1, "bound")?, &be)?;
            if !orient {
                l.reverse();
            }
            loops.push(l);
        }
        if flip {
            for l in loops.iter_mut() {
                l.reverse();
            }
        }
        self.turn_overlapping_arcs(&loops);
        self.check_far_vertices(&loops)?;
        let (surface, same_sense) = match self.off_surface(&surface, &loops) {
            None => (surface, same_sense),
            Some(off) => match inner_sheet(&surface) {
                // Loader fix: a TOROIDAL_SURFACE whose major radius is below its minor one
                // is a spindle torus, and the file's formula covers both its sheets. A face
                // on the inner, lemon-shaped one (its boundary across the axis: a EUCLID
                // screw's domed head) is held as that sheet alone, as the inner sheet of a
                // DEGENERATE_TOROIDAL_SURFACE is: parameters u + pi, pi - v, whose Su x Sv is
                // the reverse of the file's.
                Some(lemon) if self.off_surface(&lemon, &loops).is_none() => (lemon, !same_sense),
                _ => return Err(e.err(off)),
            },
        };
        Ok(Face {
            id,
            surface,
            same_sense: same_sense ^ flip,
            loops,
        })
    }

    /// Loader fix: an arc of a circle or ellipse that runs over another arc of its own loop on
    /// the same curve goes the other way round between its vertices, where that way runs over
    /// none. A FreeCAD gear (OCCT 7.5) wrote a set-screw hole's end as five arcs of one circle,
    /// one of them 0.12 rad long from its start vertex back to its end (same sense .T.): read
    /// as written it is 6.17 rad long, the loop runs twice round part of the circle, and every
    /// layer through the hole had open section chains. (OCCT's own reader drops that edge and
    /// calls the shape invalid.)
    fn turn_overlapping_arcs(&mut self, loops: &[Loop]) {
        for l in loops {
            let arcs: Vec<usize> = l
                .edges
                .iter()
                .map(|oe| oe.edge)
                .filter(|&k| {
                    let e = &self.edges[k];
                    e.curve
                        .period()
                        .is_some_and(|p| (e.t1 - e.t0).abs() < p - 1e-9)
                })
                .collect();
            if arcs.len() < 2 {
                continue;
            }
            for &k in &arcs {
                let e = &self.edges[k];
                let Some(p) = e.curve.period() else { continue };
                let (lo, hi) = (e.t0.min(e.t1), e.t0.max(e.t1));
                // Does another arc of the loop have its middle on this curve within (a, b)?
                let runs_over = |a: f64, b: f64| {
                    arcs.iter().filter(|&&j| j != k).any(|&j| {
                        let f = &self.edges[j];
                        let m = f.curve.eval(0.5 * (f.t0 + f.t1));
                        let t = e.curve.project(m, a, a + p);
                        let on = (e.curve.eval(t) - m).magnitude() <= 1e-7 * (1.0 + m.to_vec_len());
                        on && t > a + 1e-9 && t < b - 1e-9
                    })
                };
                if runs_over(lo, hi) && !runs_over(hi, lo + p) {
                    let id = e.id;
                    self.turned.push(k);
                    let e = &mut self.edges[k];
                    e.t1 -= (e.t1 - e.t0).signum() * p;
                    self.warnings.push(format!(
                        "entity #{id}: the arc runs over other edges of its loop on the same curve; taken the other way round between its vertices"
                    ));
                }
            }
        }
    }

    /// Loader fix: an arc of a circle or ellipse whose vertices run against every loop that
    /// uses it (in each, the loop is continuous through it only when it is run from its end
    /// vertex to its start) was written with its vertices swapped: it runs from its end vertex
    /// to its start, in the curve's sense, the other way round the curve. A FreeCAD encoder
    /// (OCCT 7.5) wrote its pins' bends so: an arc of 0.59 rad written as the 5.69 rad
    /// between its vertices, against both faces' loops; the bend's cylinder, read as written,
    /// cut a line through the pin's straight part, and every layer there had open chains (OCCT
    /// reads it as written and its section has loose lines too). One swap explains both
    /// loops; turning the loops would leave the long arc. Loops of fewer than three edges say
    /// nothing (either edge could be the one turned), nor do edges a loop does not reach
    /// continuously on both sides.
    fn turn_backward_arcs<'f>(&mut self, faces: impl Iterator<Item = &'f Face>) {
        let near = |a: Point3, b: Point3| (a - b).magnitude() <= 1e-7 * (1.0 + a.to_vec_len());
        // Per edge: (uses, uses run against it).
        let mut uses: HashMap<usize, (usize, usize)> = HashMap::new();
        for f in faces {
            for l in &f.loops {
                let n = l.edges.len();
                let ends = |oe: &OrientedEdge| {
                    let v = self.edges[oe.edge].vertices;
                    if oe.forward {
                        (v[0], v[1])
                    } else {
                        (v[1], v[0])
                    }
                };
                for (i, oe) in l.edges.iter().enumerate() {
                    let u = uses.entry(oe.edge).or_default();
                    u.0 += 1;
                    if n < 3 {
                        continue;
                    }
                    let (s, t) = ends(oe);
                    let prev = ends(&l.edges[(i + n - 1) % n]).1;
                    let next = ends(&l.edges[(i + 1) % n]).0;
                    if !(near(prev, s) && near(next, t)) && near(prev, t) && near(next, s) {
                        u.1 += 1;
                    }
                }
            }
        }
        let mut backward: Vec<usize> = uses
            .into_iter()
            .filter(|&(k, (n, b))| n > 0 && b == n && !self.turned.contains(&k))
            .map(|(k, _)| k)
            .collect();
        backward.sort_unstable();
        let mut ids = Vec::new();
        for k in backward {
            let e = &self.edges[k];
            let Some(p) = e.curve.period() else { continue };
            if (e.t1 - e.t0).abs() >= p - 1e-9 {
                continue;
            }
            let [vs, ve] = e.vertices;
            let (curve, t0, t1) = edge_range(e.curve.clone(), ve, vs, e.t1 > e.t0);
            let id = e.id;
            ids.push(format!("#{id}"));
            self.edges[k] = Edge {
                id,
                start: curve.eval(t0),
                end: curve.eval(t1),
                curve,
                t0,
                t1,
                vertices: [ve, vs],
            };
            self.turned.push(k);
        }
        if !ids.is_empty() {
            self.warnings.push(format!(
                "{} arcs (EDGE_CURVE) have vertices that run against every loop using them; each is taken from its end vertex to its start, the other way round: {}{}",
                ids.len(),
                ids[..ids.len().min(6)].join(", "),
                if ids.len() > 6 { ", ..." } else { "" }
            ));
        }
    }

    /// An edge whose vertex lies more than MAX_VERTEX_GAP_MM off its curve is kept where, in
    /// each of `loops`, its curve's ends meet the curve ends of the edges before and after it
    /// (within MAX_VERTEX_GAP_MM / 1000): the loop closes on the geometry and the vertex is the
    /// writer's slip. A Fusion 360 export put a vertex at the centre of the circle its two
    /// half-circle edges run round (1.25 mm off both, and off the seam line ending there);
    /// OCCT reads the part. Otherwise the edge and its geometry disagree: an error.
    fn check_far_vertices(&self, loops: &[Loop]) -> Result<()> {
        if self.far_vertices.is_empty() {
            return Ok(());
        }
        let ends = |oe: &OrientedEdge| oe.ends(&self.edges);
        let meet = MAX_VERTEX_GAP_MM * 1e-3;
        for l in loops {
            let n = l.edges.len();
            for (k, oe) in l.edges.iter().enumerate() {
                let Some(&(id, gap)) = self.far_vertices.get(&oe.edge) else {
                    continue;
                };
                let (s, t) = ends(oe);
                let before = ends(&l.edges[(k + n - 1) % n]).1;
                let after = ends(&l.edges[(k + 1) % n]).0;
                if (s - before).magnitude() > meet || (t - after).magnitude() > meet {
                    let e = self.g.acc.ent(id, None)?;
                    return Err(e.err(format!(
                        "its vertices lie up to {gap:.3} mm off its curve (more than {MAX_VERTEX_GAP_MM} mm: the edge and its geometry disagree)"
                    )));
                }
            }
        }
        Ok(())
    }

    /// The boundary of a face on an analytic surface must lie on it: ends and middle of every
    /// edge, and loop vertices, within MAX_VERTEX_GAP_MM. (The distance is exact there; for
    /// free-form surfaces it would need an iterative projection, and is not checked.) A face
    /// whose surface was moved off its boundary otherwise slices to nothing, silently.
    /// Returns the first point off the surface, described, or None when all lie on it.
    fn off_surface(&self, surface: &Surface, loops: &[Loop]) -> Option<String> {
        if !matches!(
            surface,
            Surface::Plane(_)
                | Surface::Cylinder { .. }
                | Surface::Cone { .. }
                | Surface::Sphere { .. }
                | Surface::Torus { .. }
        ) {
            return None;
        }
        let off = |p: Point3| {
            let (u, v) = surface.inverse(p, None);
            (surface.eval(u, v) - p).magnitude()
        };
        for l in loops {
            for oe in &l.edges {
                let edge = &self.edges[oe.edge];
                for (what, p) in [
                    ("start", edge.start),
                    ("middle", edge.at(0.5)),
                    ("end", edge.end),
                ] {
                    let d = off(p);
                    if d.is_nan() || d > MAX_VERTEX_GAP_MM {
                        let eid = if edge.id == 0 {
                            format!("of loop #{}", l.id)
                        } else {
                            format!("#{}", edge.id)
                        };
                        return Some(format!(
                            "the {what} of edge {eid} lies {d:.3} mm off the face's surface (more than {MAX_VERTEX_GAP_MM} mm: the face and its boundary disagree)"
                        ));
                    }
                }
            }
            if let Some(v) = l.vertex {
                let d = off(v);
                if d.is_nan() || d > MAX_VERTEX_GAP_MM {
                    return Some(format!(
                        "the vertex of loop #{} lies {d:.3} mm off the face's surface (more than {MAX_VERTEX_GAP_MM} mm)",
                        l.id
                    ));
                }
            }
        }
        None
    }

    fn loop_(&mut self, id: u64, bound: &Ent) -> Result<Loop> {
        let e = self.g.acc.ent(id, Some(bound))?;
        match e.name() {
            "EDGE_LOOP" => {
                let mut edges = Vec::new();
                for oe in e.refs(1, "edge list")? {
                    let oee = self.g.acc.ent_named(oe, "ORIENTED_EDGE", Some(&e))?;
                    let orient = oee.boolean(4, "orientation")?;
                    let ec = oee.refr(3, "edge element")?;
                    let idx = self.edge(ec, &oee)?;
                    edges.push(OrientedEdge {
                        edge: idx,
                        forward: orient,
                    });
                }
                if edges.is_empty() {
                    return Err(e.err("edge loop without edges"));
                }
                Ok(Loop {
                    id,
                    edges,
                    vertex: None,
                })
            }
            "VERTEX_LOOP" => {
                let v = self.vertex(e.refr(1, "loop vertex")?, &e)?;
                Ok(Loop {
                    id,
                    edges: Vec::new(),
                    vertex: Some(v),
                })
            }
            "POLY_LOOP" => {
                let pids = e.refs(1, "polygon")?;
                if pids.len() < 3 {
                    return Err(e.err("a polygon loop needs at least 3 points"));
                }
                let mut edges = Vec::new();
                for i in 0..pids.len() {
                    let (a, b) = (pids[i], pids[(i + 1) % pids.len()]);
                    let key = (a.min(b), a.max(b));
                    let idx = match self.poly_edge_of.get(&key) {
                        Some(&k) => k,
                        None => {
                            let pa = self.g.point(key.0, Some(&e))?;
                            let pb = self.g.point(key.1, Some(&e))?;
                            if (pb - pa).magnitude() < 1e-12 {
                                continue;
                            }
                            self.edges.push(Edge::line(pa, pb, pa, pb));
                            self.poly_edge_of.insert(key, self.edges.len() - 1);
                            self.edges.len() - 1
                        }
                    };
                    edges.push(OrientedEdge {
                        edge: idx,
                        forward: a == key.0,
                    });
                }
                Ok(Loop {
                    id,
                    edges,
                    vertex: None,
                })
            }
            other => Err(e.err(format!("{other} is not a loop"))),
        }
    }

    fn vertex(&self, id: u64, from: &Ent) -> Result<Point3> {
        let e = self.g.acc.ent_named(id, "VERTEX_POINT", Some(from))?;
        self.g.point(e.refr(1, "vertex geometry")?, Some(&e))
    }

    fn edge(&mut self, id: u64, from: &Ent) -> Result<usize> {
        if let Some(&i) = self.edge_of.get(&id) {
            return Ok(i);
        }
        let e = self.g.acc.ent_named(id, "EDGE_CURVE", Some(from))?;
        let vs = self.vertex(e.refr(1, "edge start")?, &e)?;
        let ve = self.vertex(e.refr(2, "edge end")?, &e)?;
        let curve = self.g.curve(e.refr(3, "edge geometry")?, Some(&e))?;
        let same_sense = e.boolean(4, "same sense")?;
        let (curve, t0, t1) = edge_range(curve, vs, ve, same_sense);
        // Vertices far from the curve: the file is inconsistent; the curve wins, say so.
        let (ps, pe) = (curve.eval(t0), curve.eval(t1));
        let gap = (ps - vs).magnitude().max((pe - ve).magnitude());
        if !(t0.is_finite() && t1.is_finite() && gap.is_finite()) {
            return Err(e.err("edge parameters could not be found on its curve"));
        }
        if gap > MAX_VERTEX_GAP_MM {
            // Kept only if its curve's ends meet the neighbouring edges' in every loop (see
            // `check_far_vertices`): then the vertex, not the geometry, is wrong.
            self.far_vertices.insert(self.edges.len(), (id, gap));
        }
        if gap > 1e-3 {
            self.off_curve.push((id, gap));
        }
        self.edges.push(Edge {
            id,
            curve,
            t0,
            t1,
            start: ps,
            end: pe,
            vertices: [vs, ve],
        });
        self.edge_of.insert(id, self.edges.len() - 1);
        Ok(self.edges.len() - 1)
    }
}

/// Parameter range of an edge from its vertices: (curve, t at start vertex, t at end vertex).
fn edge_range(curve: Curve3, vs: Point3, ve: Point3, same_sense: bool) -> (Curve3, f64, f64) {
    let closed_edge = (vs - ve).magnitude() < 1e-7 * (1.0 + vs.to_vec_len());
    match curve.period() {
        Some(p) => {
            let ts = curve.project(vs, 0.0, p);
            let mut te = curve.project(ve, ts, ts + p);
            if same_sense {
                while te <= ts + 1e-12 {
                    te += p;
                }
                if closed_edge {
                    te = ts + p;
                }
            } else {
                while te >= ts - 1e-12 {
                    te -= p;
                }
                if closed_edge {
                    te = ts - p;
                }
            }
            (curve, ts, te)
        }
        None => {
            let (a, b) = curve.domain();
            if closed_edge && curve.is_closed(1e-7) && a.is_finite() && b.is_finite() {
                // The whole closed curve, from its vertex: where that is not the curve's start
                // (a 2015 Fusion 360 file closes a B-spline loop at a vertex 17.7 mm round it),
                // in two pieces across the curve's own start.
                let ts = curve.project(vs, a, b);
                let at_end = |t: f64| (curve.eval(t) - vs).magnitude();
                if at_end(a).min(at_end(b)) <= at_end(ts) + 1e-9 || ts <= a || ts >= b {
                    return if same_sense {
                        (curve, a, b)
                    } else {
                        (curve, b, a)
                    };
                }
                let (first, second) = if same_sense {
                    ((ts, b), (a, ts))
                } else {
                    ((ts, a), (b, ts))
                };
                let parts = vec![
                    CompositePart {
                        curve: curve.clone(),
                        t0: first.0,
                        t1: first.1,
                    },
                    CompositePart {
                        curve: curve.clone(),
                        t0: second.0,
                        t1: second.1,
                    },
                ];
                return (Curve3::Composite(Arc::new(parts)), 0.0, 2.0);
            }
            let ts = curve.project(vs, a, b);
            let te = curve.project(ve, a, b);
            let backwards = te < ts;
            if backwards == same_sense && curve.is_closed(1e-7) && a.is_finite() && b.is_finite() {
                // The edge runs across the seam of a closed curve: two pieces.
                let parts = if same_sense {
                    vec![
                        CompositePart {
                            curve: curve.clone(),
                            t0: ts,
                            t1: b,
                        },
                        CompositePart {
                            curve: curve.clone(),
                            t0: a,
                            t1: te,
                        },
                    ]
                } else {
                    vec![
                        CompositePart {
                            curve: curve.clone(),
                            t0: ts,
                            t1: a,
                        },
                        CompositePart {
                            curve: curve.clone(),
                            t0: b,
                            t1: te,
                        },
                    ]
                };
                return (Curve3::Composite(Arc::new(parts)), 0.0, 2.0);
            }
            (curve, ts, te)
        }
    }
}

trait Len {
    fn to_vec_len(&self) -> f64;
}
impl Len for Point3 {
    fn to_vec_len(&self) -> f64 {
        (self.x * self.x + self.y * self.y + self.z * self.z).sqrt()
    }
}

/// Edges used other than once forward and once backward within `solid`: (edge index, uses).
pub fn unmatched_edges(solid: &Solid) -> Vec<(usize, i32, i32)> {
    let mut fw = vec![0i32; solid.edges.len()];
    let mut bw = vec![0i32; solid.edges.len()];
    for f in solid.faces() {
        for l in &f.loops {
            for oe in &l.edges {
                if oe.forward {
                    fw[oe.edge] += 1;
                } else {
                    bw[oe.edge] += 1;
                }
            }
        }
    }
    (0..solid.edges.len())
        .filter(|&i| !(fw[i] == 1 && bw[i] == 1))
        .map(|i| (i, fw[i], bw[i]))
        .collect()
}

pub fn err_at(id: u64, msg: impl Into<String>) -> StepError {
    StepError::new(Some(id), None, msg)
}

/// The inner, lemon-shaped sheet of a spindle torus held as its outer sheet (major radius
/// between 0 and the minor radius), or None for any other surface.
fn inner_sheet(s: &Surface) -> Option<Surface> {
    match s {
        Surface::Torus { f, major, minor } if 0.0 < *major && major < minor => {
            Some(Surface::Torus {
                f: *f,
                major: -major,
                minor: *minor,
            })
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brep::nurbs::Nurbs3;

    /// The unit circle as a closed rational quadratic B-spline (9 control points) from (1, 0).
    fn nurbs_circle() -> Curve3 {
        let w = std::f64::consts::FRAC_1_SQRT_2;
        let pts = [
            (1.0, 0.0, 1.0),
            (1.0, 1.0, w),
            (0.0, 1.0, 1.0),
            (-1.0, 1.0, w),
            (-1.0, 0.0, 1.0),
            (-1.0, -1.0, w),
            (0.0, -1.0, 1.0),
            (1.0, -1.0, w),
            (1.0, 0.0, 1.0),
        ];
        Curve3::Nurbs(Arc::new(Nurbs3 {
            degree: 2,
            knots: vec![0.0, 0.0, 0.0, 1.0, 1.0, 2.0, 2.0, 3.0, 3.0, 4.0, 4.0, 4.0],
            ctrl: pts
                .iter()
                .map(|&(x, y, w)| [x * w, y * w, 0.0, w])
                .collect(),
            rational: true,
        }))
    }

    /// A closed edge on a closed B-spline whose vertex is not the curve's start (a 2015 Fusion
    /// 360 file closes a loop at a vertex 17.7 mm round it: the load failed, "vertices lie
    /// 17.702 mm off its curve") is the whole curve from its vertex, in two pieces across the
    /// curve's start; either way round. At the curve's start it is the curve as it is.
    #[test]
    fn a_closed_edge_runs_round_its_curve_from_its_vertex() {
        let v = Point3::new(-1.0, 0.0, 0.0);
        for same_sense in [true, false] {
            let (c, t0, t1) = edge_range(nurbs_circle(), v, v, same_sense);
            assert!(matches!(c, Curve3::Composite(_)), "{c:?}");
            assert!((c.eval(t0) - v).magnitude() < 1e-12);
            assert!((c.eval(t1) - v).magnitude() < 1e-12);
            // Half way, the curve's own start; a quarter of the way, the top or the bottom.
            let mid = c.eval(0.5 * (t0 + t1));
            assert!(
                (mid - Point3::new(1.0, 0.0, 0.0)).magnitude() < 1e-9,
                "{mid:?}"
            );
            let q = c.eval(t0 + 0.25 * (t1 - t0));
            let y = if same_sense { -1.0 } else { 1.0 };
            assert!(q.y * y > 0.0, "{same_sense}: {q:?}");
        }
        let s = Point3::new(1.0, 0.0, 0.0);
        let (c, t0, t1) = edge_range(nurbs_circle(), s, s, true);
        assert!(matches!(c, Curve3::Nurbs(_)));
        assert_eq!((t0, t1), (0.0, 4.0));
    }
}
