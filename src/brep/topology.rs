//! Topology of a loaded model: parts, instances, solids, shells, faces, loops, edges.

use super::curve::Curve3;
use super::frame::Transform;
use super::surface::Surface;
use truck_base::cgmath64::Point3;

/// An edge: `curve` from parameter `t0` (at `start`) to `t1` (at `end`); t1 < t0 runs the curve
/// backwards.
#[derive(Clone, Debug)]
pub struct Edge {
    /// STEP entity id of the EDGE_CURVE (0 for edges made by the loader, e.g. POLY_LOOP sides).
    pub id: u64,
    pub curve: Curve3,
    pub t0: f64,
    pub t1: f64,
    pub start: Point3,
    pub end: Point3,
    /// The VERTEX_POINTs at the start and the end: writers leave them off the curve by their
    /// modelling tolerance, so they need not equal `start` and `end`.
    pub vertices: [Point3; 2],
}

impl Edge {
    /// Point at s in [0, 1] along the edge.
    pub fn at(&self, s: f64) -> Point3 {
        self.curve.eval(self.t0 + s * (self.t1 - self.t0))
    }
}

/// An edge used by a loop, in the loop's direction when `forward`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OrientedEdge {
    /// Index into the solid's `edges`.
    pub edge: usize,
    pub forward: bool,
}

impl OrientedEdge {
    /// The edge's curve ends (`Edge::start`, `Edge::end`) in the loop's direction.
    pub fn ends(&self, edges: &[Edge]) -> (Point3, Point3) {
        let e = &edges[self.edge];
        if self.forward {
            (e.start, e.end)
        } else {
            (e.end, e.start)
        }
    }
}

/// A boundary loop of a face, oriented so that the face lies to its left seen from the side the
/// face's outward normal points to.
#[derive(Clone, Debug)]
pub struct Loop {
    pub id: u64,
    pub edges: Vec<OrientedEdge>,
    /// A VERTEX_LOOP (a pole of a sphere or cone apex): a point and no edges.
    pub vertex: Option<Point3>,
}

impl Loop {
    /// The same loop run the other way: edges in reverse order, each used in the other sense.
    pub fn reverse(&mut self) {
        self.edges.reverse();
        for oe in self.edges.iter_mut() {
            oe.forward = !oe.forward;
        }
    }
}

#[derive(Clone, Debug)]
pub struct Face {
    /// STEP entity id of the ADVANCED_FACE / FACE_SURFACE.
    pub id: u64,
    pub surface: Surface,
    /// Outward normal = (Su x Sv) when true, -(Su x Sv) when false (face and shell orientation
    /// both applied).
    pub same_sense: bool,
    pub loops: Vec<Loop>,
}

#[derive(Clone, Debug)]
pub struct Shell {
    pub id: u64,
    pub faces: Vec<Face>,
    /// A void of a BREP_WITH_VOIDS (its faces already turned to point out of the material).
    pub void: bool,
}

#[derive(Clone, Debug)]
pub struct Solid {
    /// STEP entity id of the MANIFOLD_SOLID_BREP / BREP_WITH_VOIDS / closed shell.
    pub id: u64,
    pub name: String,
    pub shells: Vec<Shell>,
    pub edges: Vec<Edge>,
}

impl Solid {
    pub fn faces(&self) -> impl Iterator<Item = &Face> {
        self.shells.iter().flat_map(|s| s.faces.iter())
    }
    pub fn face_count(&self) -> usize {
        self.shells.iter().map(|s| s.faces.len()).sum()
    }
    /// Every geometric item moved by `t`.
    pub fn transformed(&self, t: &Transform) -> Solid {
        Solid {
            id: self.id,
            name: self.name.clone(),
            shells: self
                .shells
                .iter()
                .map(|s| Shell {
                    id: s.id,
                    void: s.void,
                    faces: s
                        .faces
                        .iter()
                        .map(|f| Face {
                            id: f.id,
                            surface: f.surface.transformed(t),
                            same_sense: f.same_sense,
                            loops: f
                                .loops
                                .iter()
                                .map(|l| Loop {
                                    id: l.id,
                                    edges: l.edges.clone(),
                                    vertex: l.vertex.map(|p| t.point(p)),
                                })
                                .collect(),
                        })
                        .collect(),
                })
                .collect(),
            edges: self
                .edges
                .iter()
                .map(|e| Edge {
                    id: e.id,
                    curve: e.curve.transformed(t),
                    t0: e.t0,
                    t1: e.t1,
                    start: t.point(e.start),
                    end: t.point(e.end),
                    vertices: [t.point(e.vertices[0]), t.point(e.vertices[1])],
                })
                .collect(),
        }
    }
}

/// A distinct part: its solids in its own coordinates (mm).
#[derive(Clone, Debug)]
pub struct Part {
    pub name: String,
    /// Entity id of the representation holding the solids.
    pub rep_id: u64,
    pub solids: Vec<Solid>,
}

/// One placement of a part in the model.
#[derive(Clone, Debug)]
pub struct Instance {
    pub part: usize,
    /// Part coordinates -> model coordinates.
    pub transform: Transform,
    /// Occurrence path from the root, e.g. "asm/sub/bolt".
    pub path: String,
}

/// Surface types counted for `inspect`.
pub fn surface_kind_counts<'a>(
    faces: impl Iterator<Item = &'a Face>,
) -> Vec<(&'static str, usize)> {
    let mut v: Vec<(&'static str, usize)> = Vec::new();
    for f in faces {
        let k = f.surface.kind();
        match v.iter_mut().find(|(n, _)| *n == k) {
            Some(e) => e.1 += 1,
            None => v.push((k, 1)),
        }
    }
    v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
    v
}

impl Edge {
    /// The straight edge from `a` to `b` (t in [0, 1]) with its vertices at `va` and `vb`; id 0
    /// (made by the loader or a test).
    pub fn line(a: Point3, b: Point3, va: Point3, vb: Point3) -> Edge {
        Edge {
            id: 0,
            curve: Curve3::Line { o: a, d: b - a },
            t0: 0.0,
            t1: 1.0,
            start: a,
            end: b,
            vertices: [va, vb],
        }
    }
}

#[cfg(test)]
impl Loop {
    /// The loop `id` of the solid's edges 0..n, each forward.
    pub fn of_edges(id: u64, n: usize) -> Loop {
        Loop {
            id,
            edges: (0..n)
                .map(|edge| OrientedEdge {
                    edge,
                    forward: true,
                })
                .collect(),
            vertex: None,
        }
    }
}

/// The six plane faces (ids 10..15) of the box `lo`..`hi` over edges appended to `edges`, each
/// loop counter-clockwise about its outward normal; turned into the box with `inward` (a
/// cavity's faces). With `shared`, the faces share their twelve edges; else each face has edges
/// of its own.
#[cfg(test)]
pub fn cuboid_faces(
    lo: [f64; 3],
    hi: [f64; 3],
    inward: bool,
    shared: bool,
    edges: &mut Vec<Edge>,
) -> Vec<Face> {
    use super::frame::Frame;
    use truck_base::cgmath64::{InnerSpace, Vector3};
    let v = |i: usize| {
        Point3::new(
            if i & 1 != 0 { hi[0] } else { lo[0] },
            if i & 2 != 0 { hi[1] } else { lo[1] },
            if i & 4 != 0 { hi[2] } else { lo[2] },
        )
    };
    // Corners counter-clockwise seen from outside, and the outward normal.
    let quads: [([usize; 4], [f64; 3]); 6] = [
        ([0, 2, 3, 1], [0.0, 0.0, -1.0]),
        ([4, 5, 7, 6], [0.0, 0.0, 1.0]),
        ([0, 1, 5, 4], [0.0, -1.0, 0.0]),
        ([2, 6, 7, 3], [0.0, 1.0, 0.0]),
        ([0, 4, 6, 2], [-1.0, 0.0, 0.0]),
        ([1, 3, 7, 5], [1.0, 0.0, 0.0]),
    ];
    let mut index = std::collections::HashMap::new();
    let mut faces = Vec::new();
    for (k, (q, n)) in quads.iter().enumerate() {
        let mut oes = Vec::new();
        for i in 0..4 {
            let (a, b) = (q[i], q[(i + 1) % 4]);
            let key = (a.min(b), a.max(b));
            let e = match index.get(&key) {
                Some(&e) if shared => e,
                _ => {
                    let (p, r) = (v(key.0), v(key.1));
                    edges.push(Edge::line(p, r, p, r));
                    index.insert(key, edges.len() - 1);
                    edges.len() - 1
                }
            };
            oes.push(OrientedEdge {
                edge: e,
                forward: a == key.0,
            });
        }
        let z = Vector3::new(n[0], n[1], n[2]);
        let x = (v(q[1]) - v(q[0])).normalize();
        let mut l = Loop {
            id: 0,
            edges: oes,
            vertex: None,
        };
        if inward {
            l.reverse();
        }
        faces.push(Face {
            id: 10 + k as u64,
            surface: Surface::Plane(Frame {
                o: v(q[0]),
                x,
                y: z.cross(x),
                z,
            }),
            same_sense: !inward,
            loops: vec![l],
        });
    }
    faces
}

#[cfg(test)]
impl Solid {
    /// The solid 1 of the faces `faces` (in one shell 1) over `edges`.
    pub fn of_faces(faces: Vec<Face>, edges: Vec<Edge>) -> Solid {
        Solid {
            id: 1,
            name: String::new(),
            shells: vec![Shell {
                id: 1,
                faces,
                void: false,
            }],
            edges,
        }
    }

    /// A solid of the one face `face` (in one shell) over `edges`.
    pub fn of_face(face: Face, edges: Vec<Edge>) -> Solid {
        Solid {
            id: 0,
            name: String::new(),
            shells: vec![Shell {
                id: 0,
                faces: vec![face],
                void: false,
            }],
            edges,
        }
    }
}
