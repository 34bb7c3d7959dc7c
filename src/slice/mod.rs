//! Plane sections of B-rep solids: exact contours per layer.
//!
//! For each layer height the edges of a solid are cut first ([`crossing`]); every face then
//! contributes directed pieces between the crossings on its boundary — exact lines, arcs and
//! profile curves where the face's section has an exact form ([`pieces`]), cubics fitted within
//! the tolerance to a traced intersection otherwise ([`trace`]) — and the pieces are chained into
//! closed contours at the shared crossings ([`stitch`]). Heights that hit a vertex, a horizontal
//! face or the top of a sphere are moved off it by 2 [`Z_EPS`] to the side with more material,
//! then to [`Z_OFF`] where that gives the same contours.

pub mod corner;
pub mod crossing;
pub mod face;
pub mod fit;
pub mod pieces;
pub mod profile;
pub mod stitch;
pub mod trace;
pub mod uvtest;

use crate::brep::model::Model;
use crate::brep::topology::{Face, Solid};
use crate::geom2d::{Contour, Region, nest_contours};
use corner::{CORNER_FAR, corner, edge_face_pairs};
use crossing::{Crossing, ZProfile, edge_crossings};
use face::{FaceKind, PreparedFace, critical_heights};
use pieces::{FaceCrossing, FaceCtx, Piece};
use std::fmt;
use std::sync::OnceLock;
use truck_base::cgmath64::{InnerSpace, Point3};

/// How far apart (mm) the free ends of a layer's pieces may be joined where every cut near it
/// left open chains: the writers' largest gap between an edge and its faces (see the trace's
/// EDGE_GAP).
const LOOSE_GAP: f64 = 0.07;

/// A layer closer than this to a degenerate height (mm) is moved to 2 Z_EPS from it, then to
/// Z_OFF where that gives the same contours.
pub const Z_EPS: f64 = 1e-6;
/// How close to a degenerate height (mm) a layer there is cut where the section is the same as
/// 2 Z_EPS off it.
pub const Z_OFF: f64 = 2e-9;
/// Mean width (mm) by which two cuts' contours may differ and still be the same contours
/// (see `same_contours`): the default tolerance.
const SAME_WIDTH: f64 = 1e-3;
/// Mean width (mm) within which a cut Z_OFF off a degenerate height is on the side of the cut
/// 2 Z_EPS off it, whatever the other side's area (see `PreparedSolid::section`).
const SIDE_WIDTH: f64 = 1e-4;
/// How far outside a face's exact z range a plane is still checked against it (see
/// `PreparedSolid::misses_face`); farther out, the face's bounding range and the inside test
/// decide.
const FACE_BAND: f64 = 1e-3;
/// How far from a vertex's or horizontal face's height (mm) a layer whose cut fails is cut as
/// at that height: a writer's edges can stand microns off the faces they bound (an NX module's
/// pad: its top face at z = 0.5, two of its edges at 0.505, and every plane between them left
/// open section chains).
const RESCUE_BAND: f64 = 1e-2;
/// At a vertex height (sliced `2 Z_EPS` off it), contours whose extent is below this (mm) are
/// specks made by the move (see [`PreparedSolid::section`]), not material.
pub const SPECK_AT_VERTEX: f64 = 0.1;

#[derive(Clone, Copy, Debug)]
pub struct SliceOptions {
    /// Geometric tolerance for curves that are fitted (mm); lines and arcs are exact.
    pub tolerance: f64,
}

impl Default for SliceOptions {
    fn default() -> Self {
        SliceOptions {
            tolerance: crate::DEFAULT_TOLERANCE,
        }
    }
}

#[derive(Debug, Clone)]
pub struct SliceError {
    pub z: f64,
    pub solid: u64,
    pub message: String,
}

impl fmt::Display for SliceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "section at z = {:.6} of solid #{}: {}",
            self.z, self.solid, self.message
        )
    }
}
impl std::error::Error for SliceError {}

/// A solid prepared for slicing at many heights.
pub struct PreparedSolid {
    pub instance: usize,
    pub solid: Solid,
    faces: Vec<PreparedFace>,
    profiles: Vec<ZProfile>,
    /// The two faces (indices into `faces`) along each edge; None for a seam, a free edge or a
    /// non-manifold one.
    edge_faces: Vec<Option<[usize; 2]>>,
    critical: Vec<f64>,
    /// The heights of the solid's vertices, horizontal faces and surface tops
    /// ([`critical_heights`]; `critical` adds the edges' own extremes), sorted.
    levels: Vec<f64>,
    /// Per face, the exact z range of its boundary (edges and VERTEX_LOOPs).
    face_edge_z: Vec<(f64, f64)>,
    /// Per face, its exact z range (boundary and interior extremes), made when first needed.
    face_z: Vec<OnceLock<(f64, f64)>>,
    pub zmin: f64,
    pub zmax: f64,
}

impl PreparedSolid {
    pub fn new(instance: usize, solid: Solid) -> PreparedSolid {
        let (solid, built) = orient_seam_loops(orient_voids(solid));
        let (solid, mut built) = orient_face_loops(solid, built);
        let profiles: Vec<ZProfile> = solid.edges.iter().map(ZProfile::new).collect();
        let ranges: Vec<(f64, f64)> = profiles.iter().map(|p| (p.zmin, p.zmax)).collect();
        let faces: Vec<PreparedFace> = solid
            .faces()
            .enumerate()
            .map(|(i, f)| {
                let pf = PreparedFace::new(&solid, i, f, &ranges);
                match built[i].take() {
                    Some(uvb) => pf.with_uv(uvb),
                    None => pf,
                }
            })
            .collect();
        let zmin = faces.iter().map(|f| f.zmin).fold(f64::INFINITY, f64::min);
        let zmax = faces
            .iter()
            .map(|f| f.zmax)
            .fold(f64::NEG_INFINITY, f64::max);
        let levels = critical_heights(&solid);
        let mut critical = levels.clone();
        // An edge's own z extremes (the top of a tilted circle or of a curved trimming edge): a
        // plane there touches the edge at a point and the section of the faces beside it is
        // decided off it, like at a vertex.
        let edge_z: Vec<(f64, f64)> = solid
            .edges
            .iter()
            .zip(&profiles)
            .map(|(e, p)| edge_z_range(e, p))
            .collect();
        for (&(a, b), p) in edge_z.iter().zip(&profiles) {
            critical.extend([a, b]);
            critical.extend(&p.extremes);
        }
        critical.sort_by(f64::total_cmp);
        critical.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        let face_edge_z: Vec<(f64, f64)> = solid
            .faces()
            .map(|f| {
                f.loops
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |r, l| {
                        let r = l.edges.iter().fold(r, |r, oe| {
                            let (a, b) = edge_z[oe.edge];
                            let [v0, v1] = solid.edges[oe.edge].vertices;
                            (
                                r.0.min(a).min(v0.z).min(v1.z),
                                r.1.max(b).max(v0.z).max(v1.z),
                            )
                        });
                        match l.vertex {
                            Some(p) => (r.0.min(p.z), r.1.max(p.z)),
                            None => r,
                        }
                    })
            })
            .collect();
        let face_z = (0..faces.len()).map(|_| OnceLock::new()).collect();
        let edge_faces = edge_face_pairs(&solid);
        // Tight z range from the edges, vertices and the faces' interior extremes.
        let mut faces = faces;
        let (zlo, zhi) = tight_z_range(&solid, &mut faces, &edge_z);
        let (zlo, zhi) = if zlo <= zhi {
            (zlo.max(zmin), zhi.min(zmax))
        } else {
            (zmin, zmax)
        };
        PreparedSolid {
            instance,
            solid,
            faces,
            profiles,
            edge_faces,
            critical,
            levels,
            face_edge_z,
            face_z,
            zmin: zlo,
            zmax: zhi,
        }
    }

    /// Does the plane at `h` pass within [`FACE_BAND`] outside face `k`'s exact z range? There
    /// (a layer moved 2 Z_EPS off a horizontal face, which the face's walls end on) the face's
    /// level curve hugs its boundary edge closer than the boundary polyline of the inside test
    /// is exact, and only the exact range says it is outside the face.
    fn misses_face(&self, k: usize, h: f64) -> bool {
        let (a, b) = self.face_edge_z[k];
        if !((h < a && a - h < FACE_BAND) || (h > b && h - b < FACE_BAND)) {
            return false;
        }
        let (lo, hi) = *self.face_z[k].get_or_init(|| {
            let f = self.solid.faces().nth(k).expect("face index");
            let (c, d) = interior_z_extremes(&self.solid, &self.faces[k], f, a, b, &mut Vec::new());
            (a.min(c), b.max(d))
        });
        h < lo || h > hi
    }

    /// The level (a vertex's or a horizontal face's height) nearest to `h` within `band`, else
    /// the nearest critical height there (an edge's own top: a Fusion 360 case's B-spline edge
    /// peaks 1 um over a layer, and its face's level curve, within the writer's gap of the
    /// edge, runs off the face's domain there and never reaches the edge's second crossing).
    fn level_within(&self, h: f64, band: f64) -> Option<f64> {
        let nearest = |list: &[f64]| {
            let i = list.partition_point(|z| *z < h);
            [i.checked_sub(1), Some(i)]
                .into_iter()
                .flatten()
                .filter_map(|k| list.get(k).copied())
                .filter(|z| (z - h).abs() <= band)
                .min_by(|a, b| (a - h).abs().total_cmp(&(b - h).abs()))
        };
        nearest(&self.levels).or_else(|| nearest(&self.critical))
    }

    fn near_critical(&self, h: f64) -> Option<f64> {
        let i = self.critical.partition_point(|z| *z < h - Z_EPS);
        self.critical
            .get(i)
            .copied()
            .filter(|z| (z - h).abs() < Z_EPS)
    }

    /// Closed contours of the solid at height `z` (unnested, oriented with material on the left).
    pub fn section(&self, z: f64, opts: &SliceOptions) -> Result<Vec<Contour>, SliceError> {
        let err = |m: String| SliceError {
            z,
            solid: self.solid.id,
            message: m,
        };
        if z < self.zmin - Z_EPS || z > self.zmax + Z_EPS {
            return Ok(Vec::new());
        }
        let run_with = |h: f64, gap: f64| -> Result<Vec<Contour>, SliceError> {
            match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                self.section_at(h, opts, gap)
            })) {
                Ok(r) => r.map_err(err),
                Err(p) => {
                    let msg = p
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| p.downcast_ref::<String>().cloned())
                        .unwrap_or_default();
                    Err(err(format!("internal failure ({msg})")))
                }
            }
        };
        let run = |h: f64| run_with(h, stitch::MAX_GAP);
        // The cut with more material of those at `hs` that succeed (area, height, contours),
        // and the net areas of all that succeed.
        let fuller = |hs: [f64; 2]| {
            let mut best: Option<(f64, f64, Vec<Contour>)> = None;
            let mut areas = Vec::new();
            for h in hs {
                if let Ok(c) = run(h) {
                    let area: f64 = c.iter().map(|c| c.signed_area()).sum();
                    areas.push(area);
                    if best.as_ref().is_none_or(|b| area > b.0 + 1e-12) {
                        best = Some((area, h, c));
                    }
                }
            }
            (best, areas)
        };
        let at_critical = |zc: f64| -> Result<Vec<Contour>, SliceError> {
            {
                // Both sides; keep the one with more material (the closure of the solid there).
                let (best, areas) = fuller([zc - 2.0 * Z_EPS, zc + 2.0 * Z_EPS]);
                // A dome's top (a sphere's pole, a cone's tip) at this vertex height is a point; moved
                // off it by 2 Z_EPS the plane cuts a cap of radius sqrt(2 R 2 Z_EPS), 7 um for
                // R = 12 mm, 63 um for R = 1 m. Such specks exist only because of the move: drop
                // contours smaller than SPECK_AT_VERTEX there.
                // Likewise a sliver along a horizontal edge between two nearly horizontal faces
                // (a tilted box whose top is an edge): its mean width 2 A / L is below the
                // tolerance, where the plane on the edge itself has a line, no area.
                let tol = opts.tolerance;
                let keep = |c: Vec<Contour>| -> Vec<Contour> {
                    c.into_iter()
                        .filter(|c| {
                            let b = c.bbox();
                            b.width().max(b.height()) >= SPECK_AT_VERTEX && !is_sliver(c, tol)
                        })
                        .collect()
                };
                // 2 Z_EPS off the height, a fillet tangent to a horizontal face there is
                // sqrt(2 r 2 Z_EPS) off the face's outline: 2.9 um for r = 2.1 mm (a Fusion phone
                // case's bottom). The same side Z_OFF off is within 0.1 um of it; it is kept
                // where it has the same contours (count, areas, boxes; see `same_contours`) and
                // its area is nearer to this side's than to the other side's (a face a writer
                // put nanometres off its vertices' height is on the other side of it).
                // Where it does not, the plane that close is inside the file's own gaps (a
                // vertex's section lost, walls' level curves outside their face, a sliver at a
                // tangent top): 2 Z_EPS is the robust cut.
                match best {
                    Some((area, h, c)) => {
                        let c = keep(c);
                        let near = zc + (h - zc).signum() * Z_OFF;
                        // Nearer this side than the other within a factor 2 (where the area
                        // runs on smoothly through the height, the cut just off it lies midway
                        // and the nearer side is a coin toss), or within a mean width of
                        // SIDE_WIDTH of this side: a SolidWorks knob's chamfer cone starts at a
                        // face's height over a cylinder below it; the cut just above it is
                        // 4.9e-5 mm2 (1.2 nm over its 41 mm) from the cut 2 Z_EPS above and
                        // 3e-7 mm2 from the one below, and the layer was cut 2 um off the face.
                        let this_side = |f: &[Contour]| {
                            let a: f64 = f.iter().map(|c| c.signed_area()).sum();
                            let len: f64 = f.iter().map(|c| c.length()).sum();
                            (a - area).abs() <= len * SIDE_WIDTH
                                || areas
                                    .iter()
                                    .all(|o| (a - area).abs() <= 2.0 * (a - o).abs())
                        };
                        let f = run(near).map(keep);
                        if debug_level() >= 1 {
                            match &f {
                                Ok(f) => eprintln!(
                                    "z = {zc}: cut {h}; at {near}: same contours {}, this side {} ({} / {} contours, areas {:?} / {:?}; net areas both sides {areas:?})",
                                    same_contours(&c, f),
                                    this_side(f),
                                    c.len(),
                                    f.len(),
                                    c.iter().map(|c| c.signed_area()).collect::<Vec<_>>(),
                                    f.iter().map(|c| c.signed_area()).collect::<Vec<_>>()
                                ),
                                Err(e) => eprintln!("z = {zc}: cut {h}; at {near}: {}", e.message),
                            }
                        }
                        Ok(match f {
                            Ok(f) if same_contours(&c, &f) && this_side(&f) => f,
                            _ => c,
                        })
                    }
                    None => run(zc + 2.0 * Z_EPS).map(keep),
                }
            }
        };
        // Where that fails too (a nearly flat B-spline face within a micrometre of the plane
        // over millimetres, whose level set there is the file's noise: nist_ctc_02 at its
        // z = -330; edges 5 um off their face), the plane is moved off the level by up to
        // RESCUE_BAND, each distance on both sides, keeping the side with more material.
        // A cut with no material is kept only where no distance gives one: the layer failed
        // on pieces of a section, so there is material there (the NX module's pad, cut 1.2 um
        // below its wall tops: 2 Z_EPS below them open again, above them nothing).
        let off_level = |zc: f64, e: SliceError| -> Result<Vec<Contour>, SliceError> {
            let mut empty: Option<Vec<Contour>> = None;
            for k in [0.25, 0.5, 1.0, 2.5, 5.0, 10.0] {
                if let (Some((area, _, c)), _) = fuller([zc - k * FACE_BAND, zc + k * FACE_BAND]) {
                    if c.is_empty() || area <= 0.0 {
                        empty.get_or_insert(c);
                        continue;
                    }
                    if debug_level() >= 1 {
                        eprintln!(
                            "z = {z}: {}; cut {} mm off z = {zc}",
                            e.message,
                            k * FACE_BAND
                        );
                    }
                    return Ok(c);
                }
            }
            empty.ok_or(e)
        };
        // Last, where every cut left open chains: the layer itself, its pieces' free ends
        // joined up to LOOSE_GAP apart (a Fusion 360 trackball body: two faces' pieces end
        // 21 um apart at a vertex the writer left off both, and every cut near it was open).
        let loose = |e: SliceError| -> Result<Vec<Contour>, SliceError> {
            if !e.message.contains("open section chain") {
                return Err(e);
            }
            match run_with(z, LOOSE_GAP) {
                Ok(c) => {
                    if debug_level() >= 1 {
                        eprintln!(
                            "z = {z}: {}; closed with gaps up to {LOOSE_GAP} mm",
                            e.message
                        );
                    }
                    Ok(c)
                }
                Err(_) => Err(e),
            }
        };
        match self.near_critical(z) {
            Some(zc) => at_critical(zc).or_else(|e| off_level(zc, e)).or_else(loose),
            // A layer that fails within RESCUE_BAND of a vertex's or horizontal face's height
            // is cut as at that height: there the file's own fitting can leave a sliver (a
            // B-spline edge fitted to 0.3 um pokes above the top face it bounds) that no face
            // closes.
            None => run(z)
                .or_else(|e| match self.level_within(z, RESCUE_BAND) {
                    Some(zc) => {
                        if debug_level() >= 1 {
                            eprintln!("z = {z}: {}; cut as at z = {zc}", e.message);
                        }
                        // The cut at that height without material (the pad's wall tops 2.5 um
                        // above, open below them and empty above) is the last resort too.
                        match at_critical(zc) {
                            Ok(c) if c.iter().map(|c| c.signed_area()).sum::<f64>() > 0.0 => Ok(c),
                            Ok(c) => off_level(zc, e).or(Ok(c)),
                            Err(_) => off_level(zc, e),
                        }
                    }
                    None => Err(e),
                })
                .or_else(loose),
        }
    }

    /// The section at `h`, pieces without a shared crossing joined up to `gap` apart.
    fn section_at(&self, h: f64, opts: &SliceOptions, gap: f64) -> Result<Vec<Contour>, String> {
        // 1. Edge crossings, shared by the faces.
        let mut crossings: Vec<Crossing> = Vec::new();
        let mut first_of_edge: Vec<(usize, usize)> = vec![(0, 0); self.solid.edges.len()];
        for (i, e) in self.solid.edges.iter().enumerate() {
            let start = crossings.len();
            edge_crossings(i, e, &self.profiles[i], h, &mut crossings);
            first_of_edge[i] = (start, crossings.len());
        }
        let faces: Vec<&Face> = self.solid.faces().collect();
        let room = corner_room(&crossings, &self.edge_faces, faces.len());
        for (c, room) in crossings.iter_mut().zip(room) {
            if let Some([a, b]) = self.edge_faces[c.edge] {
                let pa = (&self.faces[a], faces[a]);
                let pb = (&self.faces[b], faces[b]);
                // A crossing in a vertex gap moves no further than the gap is long: the faces'
                // common point lies between the vertex and the curve's end (past them both
                // surfaces are extrapolated; a Creo corner 5.7 um tall moved 50 um).
                let reach = c
                    .gap_ends(&self.solid.edges[c.edge])
                    .map_or(CORNER_FAR, |(v, q)| (v - q).magnitude())
                    .min(room);
                if let Some(p) = corner(&self.solid, pa, pb, c.p, reach) {
                    c.p = p;
                }
            }
        }
        if debug_level() == 2 {
            for (k, c) in crossings.iter().enumerate() {
                let e = &self.solid.edges[c.edge];
                eprintln!(
                    "crossing {k}: edge #{} s {:.6} at ({:.5}, {:.5}, {:.6})",
                    e.id, c.s, c.p.x, c.p.y, c.p.z
                );
            }
        }
        // 2. Pieces per face.
        let mut pieces: Vec<Piece> = Vec::new();
        for (k, (pf, face)) in self.faces.iter().zip(self.solid.faces()).enumerate() {
            if h < pf.zmin || h > pf.zmax || self.misses_face(k, h) {
                continue;
            }
            let fc = face_crossings(&self.solid, face, &crossings, &first_of_edge);
            let cx = FaceCtx {
                solid: &self.solid,
                face,
                pf,
                h,
                tol: opts.tolerance,
            };
            let dbg_t = std::time::Instant::now();
            let dbg_n = pieces.len();
            match &pf.kind {
                FaceKind::HorizontalPlane { .. } => {}
                FaceKind::Plane => pieces::plane_pieces(&cx, &fc, &mut pieces),
                FaceKind::VerticalRevolution { .. } => {
                    let (x, y) = pf.kind.axis_at(h).expect("a revolution");
                    pieces::revolution_pieces(
                        &cx,
                        crate::geom2d::Point::new(x, y),
                        &fc,
                        &mut pieces,
                    )
                }
                FaceKind::Sphere { c, r } => pieces::sphere_pieces(&cx, *c, *r, &fc, &mut pieces),
                FaceKind::HorizontalCylinder => {
                    pieces::horizontal_cylinder_pieces(&cx, &fc, &mut pieces)
                }
                FaceKind::TiltedCylinder => pieces::tilted_cylinder_pieces(&cx, &fc, &mut pieces),
                FaceKind::TiltedCone => pieces::tilted_cone_pieces(&cx, &fc, &mut pieces)?,
                FaceKind::VerticalExtrusion { profile, forward } => {
                    pieces::extrusion_pieces(&cx, profile, *forward, &fc, &mut pieces)?
                }
                FaceKind::Generic => trace::traced_pieces(&cx, &fc, &mut pieces)?,
            }
            if debug_level() >= 1 {
                let segs: usize = pieces[dbg_n..].iter().map(|p| p.segs.len()).sum();
                eprintln!(
                    "face #{} {} {:?}: {} crossings ({} entering), {} pieces, {} segs, {:?}",
                    face.id,
                    face.surface.kind(),
                    std::mem::discriminant(&pf.kind),
                    fc.len(),
                    fc.iter().filter(|c| c.entering).count(),
                    pieces.len() - dbg_n,
                    segs,
                    dbg_t.elapsed()
                );
            }
        }
        // 3. Stitch.
        if debug_level() == 2 {
            for p in &pieces {
                let (a, b) = (p.segs[0].start(), p.segs.last().unwrap().end());
                eprintln!(
                    "piece face #{} {:?} -> {:?}  ({:.5},{:.5}) -> ({:.5},{:.5}) {} segs",
                    p.face,
                    p.start,
                    p.end,
                    a.x,
                    a.y,
                    b.x,
                    b.y,
                    p.segs.len()
                );
                if std::env::var("NURBSLICE_SEGS").is_ok() {
                    for g in &p.segs {
                        eprintln!("    {g:?}");
                    }
                }
            }
        }
        let (contours, open) = stitch::stitch(pieces, opts.tolerance, gap);
        if debug_level() >= 1 {
            for o in &open {
                eprintln!(
                    "open chain through {:?} from ({:.5}, {:.5}) to ({:.5}, {:.5})",
                    o.faces, o.start.x, o.start.y, o.end.x, o.end.y
                );
            }
        }
        if let Some(o) = open.first() {
            let faces: Vec<String> = o.faces.iter().take(6).map(|f| format!("#{f}")).collect();
            return Err(format!(
                "{} open section chain(s); the first runs through faces {} from ({:.4}, {:.4}) to ({:.4}, {:.4})",
                open.len(),
                faces.join(", "),
                o.start.x,
                o.start.y,
                o.end.x,
                o.end.y
            ));
        }
        // Degenerate specks (a plane grazing a sphere's top) carry no material.
        let tol = opts.tolerance;
        Ok(contours
            .into_iter()
            .filter(|c| {
                c.area() > tol * tol || c.bbox().width().max(c.bbox().height()) > 10.0 * tol
            })
            .collect())
    }
}

/// The crossings on a face's boundary with their entering flags: a crossing enters the face
/// where the loop runs downward (see [`pieces`]).
/// How far (mm) each crossing may move onto its faces' common point ([`corner`]): half the
/// distance to the nearest crossing of another edge of either of its two faces, where both lie
/// inside their edges (crossings at edge ends meet at a vertex and do not count), else
/// [`CORNER_FAR`] (the most [`corner`] moves). A move further could carry the crossing past the other, and the face's
/// section between them would run the other way round.
///
/// A SolidWorks idler tensioner has a cylinder sliver 21 um wide between a plane and a fillet;
/// its edge with the plane lies 0.5 um off both, which meet at a shallow angle (2 degrees), so
/// their common point is 21 um along, past the sliver's other edge: the sliver's section became
/// a full circle of radius 7.79 mm stitched into the outline.
fn corner_room(
    crossings: &[Crossing],
    edge_faces: &[Option<[usize; 2]>],
    nfaces: usize,
) -> Vec<f64> {
    let inner = |c: &Crossing| c.s > 0.0 && c.s < 1.0 && !c.in_gap();
    let mut of_face: Vec<Vec<usize>> = vec![Vec::new(); nfaces];
    for (k, c) in crossings.iter().enumerate() {
        if let Some(fs) = edge_faces[c.edge]
            && inner(c)
        {
            for f in fs {
                of_face[f].push(k);
            }
        }
    }
    let mut room = vec![CORNER_FAR; crossings.len()];
    for list in of_face.iter_mut() {
        list.sort_by(|&a, &b| crossings[a].p.x.total_cmp(&crossings[b].p.x));
        for (i, &a) in list.iter().enumerate() {
            for &b in &list[i + 1..] {
                let (ca, cb) = (&crossings[a], &crossings[b]);
                if cb.p.x - ca.p.x >= 2.0 * CORNER_FAR {
                    break;
                }
                let d = (ca.p - cb.p).magnitude();
                if ca.edge != cb.edge && d < 2.0 * CORNER_FAR {
                    room[a] = room[a].min(0.5 * d);
                    room[b] = room[b].min(0.5 * d);
                }
            }
        }
    }
    room
}

fn face_crossings(
    solid: &Solid,
    face: &Face,
    crossings: &[Crossing],
    first_of_edge: &[(usize, usize)],
) -> Vec<FaceCrossing> {
    let mut out = Vec::new();
    for l in &face.loops {
        for oe in &l.edges {
            let (a, b) = first_of_edge[oe.edge];
            for (k, c) in crossings[a..b].iter().enumerate() {
                let dz = if oe.forward { c.dir.z } else { -c.dir.z };
                out.push(FaceCrossing {
                    id: a + k,
                    p: c.p,
                    entering: dz < 0.0,
                    dir: c.dir,
                    gap: c.gap_ends(&solid.edges[oe.edge]).map(|(v, _)| v),
                });
            }
        }
    }
    out
}

/// Void shells (BREP_WITH_VOIDS) must have their normals pointing into the void, away from the
/// material. Writers disagree on whether the void's CLOSED_SHELL or the ORIENTED_CLOSED_SHELL
/// .F. around it carries that turn (some turn twice), so decide it geometrically: at the point of
/// the shell with the largest x (sampled inside its faces), the direction into the void is -x;
/// a shell whose normal points +x there is turned around.
/// Reverse the face loops that leave both sides of their seam outside the face (see
/// [`uvtest::UvBoundary::inverted_seam_loops`]), so that the trimming, the entering crossings
/// and the z range all see the face OCCT reads.
///
/// Returns the solid and, per face (in [`Solid::faces`] order), the parameter-space boundary
/// built for the check where it still holds (its loops were not reversed), for slicing to reuse.
fn orient_seam_loops(mut solid: Solid) -> (Solid, Vec<Option<uvtest::UvBoundary>>) {
    let mut fixes: Vec<(usize, usize, Vec<usize>)> = Vec::new();
    let mut built = Vec::with_capacity(solid.face_count());
    for (i, sh) in solid.shells.iter().enumerate() {
        for (k, f) in sh.faces.iter().enumerate() {
            let mut seen = std::collections::HashSet::new();
            let has_seam = f
                .loops
                .iter()
                .flat_map(|l| &l.edges)
                .any(|oe| !seen.insert(oe.edge));
            let mut kept = None;
            if has_seam {
                let uvb = uvtest::UvBoundary::new(&solid, f);
                let bad = uvb.inverted_seam_loops();
                if bad.is_empty() {
                    kept = Some(uvb);
                } else {
                    fixes.push((i, k, bad));
                }
            }
            built.push(kept);
        }
    }
    for (i, k, bad) in fixes {
        let f = &mut solid.shells[i].faces[k];
        if debug_level() >= 1 {
            eprintln!(
                "face #{}: loops {bad:?} reversed (seam outside the face)",
                f.id
            );
        }
        for l in bad {
            f.loops[l].reverse();
        }
    }
    (solid, built)
}

/// Is a face on this surface checked for a turned normal or turned loops? On planes, cylinders
/// and cones: their (u, v) of a boundary point is exact, and no face on them can lie outside
/// all its loops (it would run off to infinity). On B-spline faces too: a mirrored SolidWorks
/// keyboard case wrote B-spline walls with their normals turned, and two of its solids failed
/// at nearly every layer. Their boundary mapped into (u, v) can collapse onto one side of the
/// domain (switchwire_pinion's three-sided patches, all at u = 0), which encloses nothing to
/// judge by and is not judged ([`uvtest::UvBoundary::turned_against_loops`]). Not on spheres
/// and tori, where a face can be the surface minus a cap.
fn loops_checked(s: &crate::brep::surface::Surface) -> bool {
    use crate::brep::surface::Surface;
    matches!(
        s,
        Surface::Plane(_) | Surface::Cylinder { .. } | Surface::Cone { .. } | Surface::Nurbs(_)
    )
}

/// A face's loops closing in (u, v) must hold it on their left when its normal is Su x Sv (on
/// their right otherwise): their signed areas add up to a positive area times the sign. Writers
/// break that two ways, both seen in electronic-part exports: a face whose normal is turned
/// (a C3D pad mirrored by its writer: planes facing into the material, their loops right), and
/// a face whose loops are turned (an Altium gull-wing pin: each face with edges of its own, the
/// bend cylinders' loops clockwise about their outward normal). Both left the face with no
/// section ("open section chains"). Decided by the face's neighbours: where most of its edges
/// are used the other way by the neighbouring face (a consistent shell), its loops are right
/// and its normal is turned; otherwise (no shared edges, or used the same way) its loops are
/// reversed. Only faces on planes, cylinders, cones and B-splines ([`loops_checked`]) whose
/// loops all close in (u, v) are checked.
///
/// `built`: per face, a parameter-space boundary already made; those of faces that change are
/// dropped, the ones made here for faces that do not are kept for slicing to reuse.
fn orient_face_loops(
    mut solid: Solid,
    mut built: Vec<Option<uvtest::UvBoundary>>,
) -> (Solid, Vec<Option<uvtest::UvBoundary>>) {
    use rayon::prelude::*;
    let faces: Vec<&Face> = solid.faces().collect();
    // Per face: (a boundary made here, is the face turned against its loops?).
    let verdicts: Vec<(Option<uvtest::UvBoundary>, bool)> = faces
        .par_iter()
        .enumerate()
        .map(|(k, f)| {
            if !loops_checked(&f.surface) || f.loops.iter().all(|l| l.edges.is_empty()) {
                return (None, false);
            }
            let made = match built[k] {
                Some(_) => None,
                None => Some(uvtest::UvBoundary::new(&solid, f)),
            };
            let uvb = built[k].as_ref().or(made.as_ref()).expect("a boundary");
            let turned = uvb.turned_against_loops();
            (made, turned)
        })
        .collect();
    let turned: Vec<usize> = verdicts
        .iter()
        .enumerate()
        .filter(|(_, v)| v.1)
        .map(|(k, _)| k)
        .collect();
    for (k, (made, t)) in verdicts.into_iter().enumerate() {
        if !t && made.is_some() {
            built[k] = made;
        }
    }
    if turned.is_empty() {
        return (solid, built);
    }
    // Every use of every edge: (face, forward).
    let mut uses: std::collections::HashMap<usize, Vec<(usize, bool)>> = Default::default();
    for (k, f) in faces.iter().enumerate() {
        for oe in f.loops.iter().flat_map(|l| &l.edges) {
            uses.entry(oe.edge).or_default().push((k, oe.forward));
        }
    }
    let flip_normal: Vec<bool> = turned
        .iter()
        .map(|&k| {
            let (mut against, mut along) = (0usize, 0usize);
            for oe in faces[k].loops.iter().flat_map(|l| &l.edges) {
                for &(j, fw) in &uses[&oe.edge] {
                    if j != k {
                        if fw != oe.forward {
                            against += 1;
                        } else {
                            along += 1;
                        }
                    }
                }
            }
            against > along
        })
        .collect();
    let mut index = 0usize;
    let mut todo = turned.iter().zip(&flip_normal).peekable();
    for sh in solid.shells.iter_mut() {
        for f in sh.faces.iter_mut() {
            if let Some(&(&k, &flip)) = todo.peek()
                && k == index
            {
                if debug_level() >= 1 {
                    eprintln!(
                        "face #{}: its loops and its normal disagree: {} turned",
                        f.id,
                        if flip { "normal" } else { "loops" }
                    );
                }
                if flip {
                    f.same_sense = !f.same_sense;
                } else {
                    for l in f.loops.iter_mut() {
                        l.reverse();
                    }
                }
                built[k] = None;
                todo.next();
            }
            index += 1;
        }
    }
    (solid, built)
}

fn orient_voids(mut solid: Solid) -> Solid {
    let mut flip = vec![false; solid.shells.len()];
    for (k, sh) in solid.shells.iter().enumerate() {
        if !sh.void {
            continue;
        }
        let mut best: Option<(f64, f64)> = None; // (x, outward normal x)
        for f in &sh.faces {
            let uvb = uvtest::UvBoundary::new(&solid, f);
            let (u0, v0, u1, v1) = uvb.bbox;
            if !(u0.is_finite() && v0.is_finite() && u1.is_finite() && v1.is_finite()) {
                continue;
            }
            let sign = if f.same_sense { 1.0 } else { -1.0 };
            let n = 10;
            for i in 0..=n {
                for j in 0..=n {
                    // Slightly inside the uv box: boundary samples are ambiguous at edges.
                    let (a, b) = (
                        (i as f64 + 0.05) / (n as f64 + 0.1),
                        (j as f64 + 0.05) / (n as f64 + 0.1),
                    );
                    let (u, v) = (u0 + (u1 - u0) * a, v0 + (v1 - v0) * b);
                    if uvb.contains(u, v) != Some(true) {
                        continue;
                    }
                    let p = f.surface.eval(u, v);
                    let nx = f.surface.unit_normal(u, v).x * sign;
                    if best.is_none_or(|b| p.x > b.0) {
                        best = Some((p.x, nx));
                    }
                }
            }
        }
        if let Some((_, nx)) = best {
            flip[k] = nx > 0.0;
        }
    }
    for (k, sh) in solid.shells.iter_mut().enumerate() {
        if flip[k] {
            for f in sh.faces.iter_mut() {
                f.same_sense = !f.same_sense;
                for l in f.loops.iter_mut() {
                    l.edges.reverse();
                    for oe in l.edges.iter_mut() {
                        oe.forward = !oe.forward;
                    }
                }
            }
        }
    }
    solid
}

/// Do two cuts of one solid on one side of a degenerate height, 2 Z_EPS and Z_OFF off it, have
/// the same contours: as many, the same net area within 1 % (a torus's tangent top: a ring
/// whose width goes with the root of the distance), and paired each with one within 1 % of its
/// area and 0.1 mm of its box (a fillet tangent there moves the section by
/// sqrt(2 r 2 Z_EPS), 63 um for r = 1 m)?
fn same_contours(a: &[Contour], b: &[Contour]) -> bool {
    let net = |c: &[Contour]| c.iter().map(|c| c.signed_area()).sum::<f64>();
    // Areas also agree within their length times SAME_WIDTH: a 0.04 mm wide pin of a Solid
    // Edge switch, tangent to a face's height, is 0.5 um wider 2 Z_EPS off it, 1.2 % of its
    // area.
    let slack = |c: &[Contour]| c.iter().map(|c| c.length()).sum::<f64>() * SAME_WIDTH;
    let (na, nb) = (net(a), net(b));
    if a.len() != b.len() || (na - nb).abs() > 1e-2 * na.abs().max(nb.abs()) + slack(a) {
        return false;
    }
    // Each contour of `a` pairs with one of `b` of nearly its area and box. (Paired by box,
    // not by the order of their areas: the four equal bosses of a symmetric bracket sort in
    // another order 2 nm higher, and their boxes were compared across the part.)
    let mut used = vec![false; b.len()];
    a.iter().all(|x| {
        let (xa, xb) = (x.signed_area(), x.bbox());
        let hit = b.iter().enumerate().position(|(j, y)| {
            let yb = y.bbox();
            let d = [
                xb.min.x - yb.min.x,
                xb.min.y - yb.min.y,
                xb.max.x - yb.max.x,
                xb.max.y - yb.max.y,
            ];
            let ya = y.signed_area();
            !used[j]
                && (xa - ya).abs() <= 1e-2 * xa.abs().max(ya.abs()) + x.length() * SAME_WIDTH
                && d.iter().all(|d| d.abs() <= 0.1)
        });
        hit.map(|j| used[j] = true).is_some()
    })
}

/// Exact z range of one edge: conics in closed form, lines at their ends, other curves from their
/// z samples, which hold every interior extreme refined onto the curve.
fn edge_z_range(e: &crate::brep::topology::Edge, prof: &ZProfile) -> (f64, f64) {
    use crate::brep::curve::Curve3;
    let (mut lo, mut hi) = (e.start.z.min(e.end.z), e.start.z.max(e.end.z));
    match &e.curve {
        Curve3::Line { .. } => {}
        Curve3::Circle { .. } | Curve3::Ellipse { .. } => {
            let (f, a, b) = match &e.curve {
                Curve3::Circle { f, r } => (f, *r, *r),
                Curve3::Ellipse { f, a, b } => (f, *a, *b),
                _ => unreachable!(),
            };
            // z(t) = oz + ca cos t + cb sin t: extremes at phi and phi + pi, where on the edge.
            let (ca, cb) = (a * f.x.z, b * f.y.z);
            let amp = ca.hypot(cb);
            let phi = cb.atan2(ca);
            let (t0, t1) = if e.t1 >= e.t0 {
                (e.t0, e.t1)
            } else {
                (e.t1, e.t0)
            };
            let tau = std::f64::consts::TAU;
            for (base, z) in [
                (phi, f.o.z + amp),
                (phi + std::f64::consts::PI, f.o.z - amp),
            ] {
                let t = base + ((t0 - base) / tau).ceil() * tau;
                if t <= t1 {
                    lo = lo.min(z);
                    hi = hi.max(z);
                }
            }
        }
        _ => {
            // The samples hold the curve's refined interior extremes (ZProfile::new).
            for z in &prof.zs {
                lo = lo.min(*z);
                hi = hi.max(*z);
            }
        }
    }
    (lo, hi)
}

/// Exact z range of a solid: the z extremes of its edges and vertices and, only for the faces
/// whose bounding range reaches past those, the face's interior extremes (a sphere's pole, the
/// top of a torus or of a free-form dome), searched in its (u, v) domain. The faces' uv boundaries
/// are built only for those faces (and kept for slicing). `edge_z`: each edge's exact z range.
fn tight_z_range(solid: &Solid, faces: &mut [PreparedFace], edge_z: &[(f64, f64)]) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for &(a, b) in edge_z {
        lo = lo.min(a);
        hi = hi.max(b);
    }
    for f in solid.faces() {
        for l in &f.loops {
            if let Some(p) = l.vertex {
                lo = lo.min(p.z);
                hi = hi.max(p.z);
            }
        }
    }
    let (elo, ehi) = (lo, hi);
    for (pf, f) in faces.iter_mut().zip(solid.faces()) {
        let mut found = Vec::new();
        let (a, b) = interior_z_extremes(solid, pf, f, elo, ehi, &mut found);
        pf.extremes = found;
        if debug_level() >= 1 && (a < lo || b > hi) {
            eprintln!("z range: face #{} reaches {a:.9}..{b:.9} inside", f.id);
        }
        lo = lo.min(a);
        hi = hi.max(b);
    }
    if debug_level() >= 1 {
        let k = (0..edge_z.len()).min_by(|&i, &j| edge_z[i].0.total_cmp(&edge_z[j].0));
        if let Some(k) = k {
            eprintln!(
                "z range: lowest edge #{} at {:.9}",
                solid.edges[k].id, edge_z[k].0
            );
        }
    }
    (lo, hi)
}

/// The lowest and highest z of face `f` inside it, where its bounding range `pf` goes past
/// `elo` below or `ehi` above (the z range of the boundary it is compared with): a point where
/// the normal is vertical, found by a grid and a pattern search. (INFINITY, -INFINITY) where
/// there is none past them.
fn interior_z_extremes(
    solid: &Solid,
    pf: &PreparedFace,
    f: &Face,
    elo: f64,
    ehi: f64,
    found: &mut Vec<(f64, f64)>,
) -> (f64, f64) {
    use crate::brep::surface::Surface;
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let below = pf.zmin < elo - 1e-12;
    let above = pf.zmax > ehi + 1e-12;
    if !below && !above {
        return (lo, hi);
    }
    // Planes, cones and non-horizontal cylinders have no interior z extremes but a cone's
    // apex inside its face.
    match (&f.surface, &pf.kind) {
        (Surface::Cone { .. }, _) => {
            if let Some(z) = face::apex_z(f, elo, ehi, || pf.uv(solid, f)) {
                lo = z;
                hi = z;
            }
            return (lo, hi);
        }
        (Surface::Plane(_), _) => return (lo, hi),
        (Surface::Cylinder { .. }, k) if !matches!(k, FaceKind::HorizontalCylinder) => {
            return (lo, hi);
        }
        _ => {}
    }
    let uvb = pf.uv(solid, f);
    let inside = |u: f64, v: f64| uvb.contains(u, v) == Some(true);
    if let Surface::Sphere { f: fr, r } = &f.surface {
        for s in [1.0, -1.0] {
            let pole = Point3::new(fr.o.x, fr.o.y, fr.o.z + s * r);
            let (u, v) = f.surface.inverse(pole, None);
            if uvb.loops.is_empty() || inside(u, v) {
                lo = lo.min(pole.z);
                hi = hi.max(pole.z);
            }
        }
        return (lo, hi);
    }
    let (u0, v0, u1, v1) = uvb.bbox;
    if !(u0.is_finite() && v0.is_finite() && u1.is_finite() && v1.is_finite()) {
        // No usable boundary: the face's bounding range.
        lo = lo.min(pf.zmin);
        hi = hi.max(pf.zmax);
        return (lo, hi);
    }
    let z = |u: f64, v: f64| f.surface.eval(u, v).z;
    let dom = f.surface.domain();
    for (want, sign) in [(below, -1.0), (above, 1.0)] {
        if !want {
            continue;
        }
        // A grid over the uv box, then a pattern search from the best sample inside the face.
        let n = 16;
        let mut best: Option<(f64, f64, f64)> = None;
        for i in 0..=n {
            for j in 0..=n {
                let (u, v) = (
                    u0 + (u1 - u0) * i as f64 / n as f64,
                    v0 + (v1 - v0) * j as f64 / n as f64,
                );
                let val = sign * z(u, v);
                if best.is_none_or(|b| val > b.2) && inside(u, v) {
                    best = Some((u, v, val));
                }
            }
        }
        let Some((mut u, mut v, mut val)) = best else {
            continue;
        };
        let (mut du, mut dv) = ((u1 - u0) / n as f64, (v1 - v0) / n as f64);
        for _ in 0..400 {
            let mut moved = false;
            for (a, b) in [(du, 0.0), (-du, 0.0), (0.0, dv), (0.0, -dv)] {
                // Periodic parameters go round (the top of a torus may sit on its seam).
                let wrap = |x: f64, lo: f64, hi: f64, p: Option<f64>| match p {
                    Some(p) if x < lo || x > hi => lo + (x - lo).rem_euclid(p),
                    _ => x,
                };
                let uu = wrap(u + a, u0, u1, dom.u_period);
                let vv = wrap(v + b, v0, v1, dom.v_period);
                if uu < u0 || uu > u1 || vv < v0 || vv > v1 {
                    continue;
                }
                // The inside test (a scan of the boundary) only for a step that gains.
                let w = sign * z(uu, vv);
                if w > val && inside(uu, vv) {
                    (u, v, val, moved) = (uu, vv, w, true);
                }
            }
            if !moved {
                du *= 0.5;
                dv *= 0.5;
                if du.abs() < 1e-13 * (1.0 + u.abs()) && dv.abs() < 1e-13 * (1.0 + v.abs()) {
                    break;
                }
            }
        }
        // The extreme of z over a face lies on its boundary (the edges, done above) or at an
        // interior point where the normal is vertical. A search that ended against the uv
        // boundary (where the polyline inside test is only approximate) found the former.
        let (_, su, sv) = f.surface.ders(u, v);
        let nrm = su.cross(sv);
        let nz = nrm.z.abs() / nrm.magnitude().max(1e-300);
        if nz < 0.9999 {
            continue;
        }
        if debug_level() >= 1 {
            eprintln!(
                "face #{} ({}) reaches z = {:.9} inside, at (u, v) = ({u:.6}, {v:.6})",
                f.id,
                f.surface.kind(),
                sign * val
            );
        }
        found.push((u, v));
        if sign > 0.0 {
            hi = hi.max(val);
        } else {
            lo = lo.min(-val);
        }
    }
    (lo, hi)
}

/// NURBSLICE_DEBUG: 0 when unset, its number when set (1 when not a number). Read once: the
/// environment's lock, taken per face and layer, was shared by the layer threads.
pub(crate) fn debug_level() -> u8 {
    static LEVEL: OnceLock<u8> = OnceLock::new();
    *LEVEL.get_or_init(|| match std::env::var("NURBSLICE_DEBUG") {
        Ok(v) => v.trim().parse().unwrap_or(1),
        Err(_) => 0,
    })
}

/// Contours of one layer, per solid.
#[derive(Clone, Debug)]
pub struct SolidSection {
    pub instance: usize,
    pub solid: u64,
    pub contours: Vec<Contour>,
}

/// All solids of a model, placed, ready to slice.
pub struct Slicer {
    pub solids: Vec<PreparedSolid>,
}

impl Slicer {
    /// Every placed solid of `model`.
    pub fn new(model: &Model) -> Slicer {
        Slicer::from_solids(model.placed_solids())
    }
    /// The given (instance, solid) pairs, prepared in parallel.
    pub fn from_solids(solids: Vec<(usize, Solid)>) -> Slicer {
        use rayon::prelude::*;
        Slicer {
            solids: solids
                .into_par_iter()
                .map(|(i, s)| PreparedSolid::new(i, s))
                .collect(),
        }
    }
    /// Build every face's parameter-space boundary (and a traced face's seed grid) now, all
    /// faces in parallel (a one-off per face that slicing otherwise does lazily, inside the
    /// layer loop, where a face's first layers wait on it). For callers that cut many layers.
    pub fn prepare_faces(&self) {
        use rayon::prelude::*;
        let jobs: Vec<(&PreparedSolid, usize, &Face)> = self
            .solids
            .iter()
            .flat_map(|s| s.solid.faces().enumerate().map(move |(i, f)| (s, i, f)))
            .collect();
        jobs.par_iter().for_each(|(s, i, f)| {
            let pf = &s.faces[*i];
            let uvb = pf.uv(&s.solid, f);
            if matches!(pf.kind, FaceKind::Generic) {
                pf.grid_z(f, uvb.bbox, trace::SEED_GRID);
            }
        });
    }
    pub fn z_range(&self) -> (f64, f64) {
        self.solids
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
                (a.min(s.zmin), b.max(s.zmax))
            })
    }
    /// The section of every solid at `z`.
    pub fn section(&self, z: f64, opts: &SliceOptions) -> Result<Vec<SolidSection>, SliceError> {
        let mut out = Vec::new();
        for s in &self.solids {
            let contours = s.section(z, opts)?;
            if !contours.is_empty() {
                out.push(SolidSection {
                    instance: s.instance,
                    solid: s.solid.id,
                    contours,
                });
            }
        }
        Ok(out)
    }
}

/// Spikes shorter than this many tolerances are cut out of the material's contours
/// ([`Contour::despiked`]).
const SPIKE_TOLS: f64 = 20.0;

/// A contour no wider than the tolerance on average (twice its area over its length): a plane
/// a hair off tangent to a horizontal hole cuts it in a loop 3.3 mm long and 6 nm wide (a
/// SolidWorks extruder body 1e-11 mm below its layer's middle). It carries no material to
/// print or leave out, and the wall offsets cannot take it (cavalier_contours stitched a wall
/// 4 mm across the part).
fn is_sliver(c: &Contour, tol: f64) -> bool {
    2.0 * c.area() < tol * c.length()
}

/// One solid's section contours as the boundaries of its material, for nesting: segments that
/// two contours run along both ways are cut out and the contours spliced there (within 1e-6
/// `tol`, [`crate::geom2d::cancel_reversed`]), lenses traced twice are cut (within 1e-6 `tol`,
/// [`crate::geom2d::drop_retraced_lenses`]), contours that are figures of eight are split
/// into their lobes (within 0.1 `tol`, [`crate::geom2d::split_figure_eights`]), lobes twisted
/// off where a contour crosses itself are cut out (up to 2 [`SPIKE_TOLS`] `tol` long,
/// [`crate::geom2d::drop_twisted_lobes`]), spikes are cut out ([`Contour::despiked`]), then
/// hairpins of longer segments within `tol` ([`crate::geom2d::cut_hairpins`]), and contours
/// no wider than `tol` on average ([`is_sliver`]) are left out.
fn boundaries(contours: &[Contour], tol: f64) -> Vec<Contour> {
    crate::geom2d::cancel_reversed(contours.to_vec(), 1e-6 * tol)
        .iter()
        .map(|c| crate::geom2d::drop_retraced_lenses(c, 1e-6 * tol))
        .flat_map(|c| crate::geom2d::split_figure_eights(&c, 0.1 * tol))
        .map(|c| crate::geom2d::drop_twisted_lobes(&c, 2.0 * SPIKE_TOLS * tol))
        .map(|c| c.despiked(SPIKE_TOLS * tol))
        .map(|c| crate::geom2d::cut_hairpins(&c, tol, SPIKE_TOLS * tol))
        .filter(|c| !is_sliver(c, tol))
        .collect()
}

/// The material of one layer: each solid's contours nested into regions (outer CCW, holes CW),
/// and regions of different solids that overlap (interpenetrating or touching parts of an
/// assembly) merged into their exact union, so every point is printed once.
///
/// `merge_gap` (mm, the profile's `merge_gap`; 0 = off): where the boundaries of two different
/// solids face each other across empty space narrower than this, the space between them is
/// material too ([`crate::geom2d::gap_fills`]), so parts that touch up to modelling slop print
/// as one region with one set of walls. The fill is bounded by exact pieces of the two
/// boundaries and straight connectors shorter than the gap; elsewhere nothing changes. If the
/// union with the fills cannot be cut consistently, the plain union is returned. First, each
/// solid's contours are made boundaries ([`boundaries`]).
pub fn material(sections: &[SolidSection], tol: f64, merge_gap: f64) -> Vec<Region> {
    let mut regions: Vec<Region> = Vec::new();
    let mut solid_of: Vec<usize> = Vec::new();
    for (i, s) in sections.iter().enumerate() {
        for r in nest_contours(boundaries(&s.contours, tol), tol.max(1e-4)) {
            regions.push(r);
            solid_of.push(i);
        }
    }
    if sections.len() < 2 {
        return regions;
    }
    // Boundaries within 4 tol are two fits of one shared face: they touch, no gap between.
    let fills = crate::geom2d::gap_fills(&regions, &solid_of, merge_gap, 4.0 * tol);
    if fills.is_empty() {
        return crate::geom2d::union_regions(regions, tol);
    }
    let mut all = regions.clone();
    all.extend(fills);
    match crate::geom2d::union_regions_checked(all, tol) {
        (u, true) => crate::geom2d::close_thin_holes(u, &regions, merge_gap, tol),
        (_, false) => crate::geom2d::union_regions(regions, tol),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brep::curve::Curve3;
    use crate::brep::frame::Frame;
    use crate::brep::surface::Surface;
    use crate::brep::topology::{Edge, Loop, OrientedEdge};
    use crate::geom2d::{Point, Segment};
    use truck_base::cgmath64::Vector3;

    /// A 2 x 3 x 1 mm box of six planes, each loop counter-clockwise about its outward normal.
    /// With `shared`, the faces share their twelve edges; else each face has edges of its own.
    fn box_solid(shared: bool) -> Solid {
        let mut edges = Vec::new();
        let faces = crate::brep::topology::cuboid_faces(
            [0.0, 0.0, 0.0],
            [2.0, 3.0, 1.0],
            false,
            shared,
            &mut edges,
        );
        Solid::of_faces(faces, edges)
    }

    fn area_at_half(solid: Solid) -> Result<(usize, f64), SliceError> {
        let s = Slicer::from_solids(vec![(0, solid)]);
        let secs = s.section(0.5, &SliceOptions::default())?;
        let cs: Vec<&Contour> = secs.iter().flat_map(|x| &x.contours).collect();
        Ok((cs.len(), cs.iter().map(|c| c.signed_area()).sum()))
    }

    /// The box, its top edges along y = `y` (0 or 3) written as curves that rise by `dz` over
    /// the top face for 0.2 mm in their middle (a B-spline edge its writer fitted to 0.3 um).
    fn box_with_wavy_top(waves: &[(f64, f64)]) -> Slicer {
        let mut s = box_solid(true);
        for &(y, dz) in waves {
            let k = s
                .edges
                .iter()
                .position(|e| e.start.y == y && e.end.y == y && e.start.z == 1.0 && e.end.z == 1.0)
                .unwrap();
            let (a, b) = (s.edges[k].start, s.edges[k].end);
            let p = |x: f64, dz: f64| Point3::new(x, y, 1.0 + dz);
            let pts = vec![a, p(0.9, 0.0), p(1.0, dz), p(1.1, 0.0), b];
            s.edges[k] = Edge {
                id: 0,
                curve: Curve3::Polyline(std::sync::Arc::new(pts)),
                t0: 0.0,
                t1: 4.0,
                start: a,
                end: b,
                vertices: [a, b],
            };
        }
        Slicer::from_solids(vec![(0, s)])
    }

    /// (contours, net area) of the slicer's section at `z`.
    fn count_area(sl: &Slicer, z: f64) -> (usize, f64) {
        let secs = sl.section(z, &SliceOptions::default()).unwrap();
        let cs: Vec<&Contour> = secs.iter().flat_map(|x| &x.contours).collect();
        (cs.len(), cs.iter().map(|c| c.signed_area()).sum())
    }

    /// A drill point as Inventor writes it: a cone face bounded by one circle round its apex,
    /// no vertex at the apex, here with the axis 10 degrees off vertical and a half angle of
    /// 59 degrees, closed by a disc. A plane between the apex and the circle's lowest point
    /// cuts a closed loop inside the cone face that no edge crosses; the face's z range from
    /// its edges alone missed it (a fan duct lost two 1.9 mm holes a layer). The area is
    /// checked against the section integrated in polar form about the axis point in the plane:
    /// rays from it meet the cone where the angle to the axis is the half angle.
    #[test]
    fn a_plane_between_a_drill_points_apex_and_its_rim_cuts_the_cone() {
        let (tilt, half) = (10f64.to_radians(), 59f64.to_radians());
        let axis = Vector3::new(0.0, -tilt.sin(), tilt.cos());
        let o = Point3::new(16.0, -15.0, -7.2);
        let f = Frame::from_axis_ref(o, Some(axis), Some(Vector3::new(1.0, 0.0, 0.0))).unwrap();
        let (r, tan) = (0.75, half.tan());
        let v1 = 0.45;
        let rim = Frame {
            o: o + axis * v1,
            ..f
        };
        let rr = r + v1 * tan;
        let circle = Edge {
            id: 7,
            curve: Curve3::Circle { f: rim, r: rr },
            t0: 0.0,
            t1: std::f64::consts::TAU,
            start: rim.o + rim.x * rr,
            end: rim.o + rim.x * rr,
            vertices: [rim.o + rim.x * rr; 2],
        };
        let lp = |forward| Loop {
            id: 0,
            edges: vec![OrientedEdge { edge: 0, forward }],
            vertex: None,
        };
        let faces = vec![
            Face {
                id: 1,
                surface: Surface::Cone { f, r, tan },
                same_sense: true,
                loops: vec![lp(false)],
            },
            Face {
                id: 2,
                surface: Surface::Plane(rim),
                same_sense: true,
                loops: vec![lp(true)],
            },
        ];
        let sl = Slicer::from_solids(vec![(0, Solid::of_faces(faces, vec![circle]))]);
        let apex = o + axis * (-r / tan);
        let rim_low = rim.o.z - rr * tilt.sin();
        assert!(apex.z < -7.5 && rim_low > -7.05, "{apex:?} {rim_low}");
        let h = -7.1;
        let (n, area) = count_area(&sl, h);
        // The reference: the axis meets the plane at c; a point p = c + t (cos w, sin w, 0)
        // is on the cone where (p - apex) . axis = |p - apex| cos(half).
        let c = apex + axis * ((h - apex.z) / axis.z);
        let cos2 = half.cos().powi(2);
        let m = 20000;
        let want: f64 = (0..m)
            .map(|k| {
                let w = std::f64::consts::TAU * (k as f64 + 0.5) / m as f64;
                let d = Vector3::new(w.cos(), w.sin(), 0.0);
                let q = c - apex;
                // (q + t d) . a = |q + t d| cos: square it, a quadratic in t
                let (qa, da) = (q.dot(axis), d.dot(axis));
                let qa2 = qa * qa - cos2 * q.dot(q);
                let b = 2.0 * (qa * da - cos2 * q.dot(d));
                let a2 = da * da - cos2;
                let t = (-b - (b * b - 4.0 * a2 * qa2).sqrt()) / (2.0 * a2);
                0.5 * t * t * std::f64::consts::TAU / m as f64
            })
            .sum();
        assert_eq!(n, 1);
        // Within the default tolerance (1 um) all round: the area to its length times it,
        // every sample of the loop on the cone.
        let tol = SliceOptions::default().tolerance;
        let secs = sl.section(h, &SliceOptions::default()).unwrap();
        let loop_ = &secs[0].contours[0];
        assert!(
            (area.abs() - want).abs() < loop_.length() * tol,
            "{area} against {want}"
        );
        let cone = Surface::Cone { f, r, tan };
        for s in &loop_.segments {
            for q in s.sample(16) {
                let p = Point3::new(q.x, q.y, h);
                let (u, v) = cone.inverse(p, None);
                let off = (cone.eval(u, v) - p).magnitude();
                assert!(off < tol, "{q:?} is {off} mm off the cone");
            }
        }
        // Below the apex, nothing.
        assert_eq!(count_area(&sl, apex.z - 0.01).0, 0);
    }

    /// The box's top edge along y = 0 rises 0.3 um above the top (Onshape's gear teeth at
    /// z = 3.9). A plane 0.1 um above the top cuts that edge twice and no other face: an open
    /// chain, the whole layer an error. Within FACE_BAND of a degenerate height, a layer that
    /// fails is cut as at that height: the box's square. 2 um above, nothing.
    #[test]
    fn a_layer_a_hair_above_a_top_face_whose_edge_bulges_is_the_top() {
        let sl = box_with_wavy_top(&[(0.0, 3e-4)]);
        let (n, area) = count_area(&sl, 1.0 + 1e-4);
        assert_eq!(n, 1);
        assert!((area - 6.0).abs() < 1e-6, "{area}");
        assert_eq!(count_area(&sl, 1.0 + 2e-3).0, 0);
    }

    /// The box's top edge along y = 0 rising 5 um above the top (an NX module's pad: two of its
    /// top face's edges 5 um above it): planes 1.5 to 2.5 um above the top cut the edge twice
    /// and leave an open chain. Within RESCUE_BAND of the top, such a layer is cut as at the
    /// top: the square (it was an error). 20 um above, nothing.
    #[test]
    fn a_layer_microns_above_a_top_face_whose_edges_stand_off_it_is_the_top() {
        let sl = box_with_wavy_top(&[(0.0, 5e-3)]);
        for z in [1.0015, 1.002, 1.0025] {
            let (n, area) = count_area(&sl, z);
            assert_eq!(n, 1, "z = {z}");
            assert!((area - 6.0).abs() < 1e-6, "z = {z}: {area}");
        }
        assert_eq!(count_area(&sl, 1.0 + 2e-2).0, 0);
    }

    /// A cylinder (radius 4.015, z 0 to 1.5) under a 45 degree chamfer cone widening to the top
    /// at z = 2, as a SolidWorks knob has it, every face bounded by whole circles. The layer
    /// exactly at the joint is cut Z_OFF above it, not 2 Z_EPS (where the circle is 2 um
    /// wider): that cut is far nearer the cylinder's side below than the 2 Z_EPS cut's area,
    /// yet within a mean width of SIDE_WIDTH of it, so it is this side. A thin pin tangent to
    /// such a height differs by 1.2 % of its area and is the same contours within SAME_WIDTH.
    #[test]
    fn a_layer_at_a_chamfers_foot_is_cut_at_the_foot() {
        let (r, tau) = (4.015, std::f64::consts::TAU);
        let frame = |z: f64, up: bool| {
            let axis = Vector3::new(0.0, 0.0, if up { 1.0 } else { -1.0 });
            Frame::from_axis_ref(
                Point3::new(0.0, 0.0, z),
                Some(axis),
                Some(Vector3::new(1.0, 0.0, 0.0)),
            )
            .unwrap()
        };
        let circle = |z: f64, rr: f64| {
            let f = frame(z, true);
            let p = f.o + f.x * rr;
            Edge {
                id: 0,
                curve: Curve3::Circle { f, r: rr },
                t0: 0.0,
                t1: tau,
                start: p,
                end: p,
                vertices: [p, p],
            }
        };
        let lp = |edge: usize, forward: bool| Loop {
            id: 0,
            edges: vec![OrientedEdge { edge, forward }],
            vertex: None,
        };
        let face = |id: u64, surface: Surface, loops: Vec<Loop>| Face {
            id,
            surface,
            same_sense: true,
            loops,
        };
        let edges = vec![circle(0.0, r), circle(1.5, r), circle(2.0, r + 0.5)];
        let faces = vec![
            face(1, Surface::Plane(frame(0.0, false)), vec![lp(0, false)]),
            face(
                2,
                Surface::Cylinder {
                    f: frame(0.0, true),
                    r,
                },
                vec![lp(0, true), lp(1, false)],
            ),
            face(
                3,
                Surface::Cone {
                    f: frame(1.5, true),
                    r,
                    tan: 1.0,
                },
                vec![lp(1, true), lp(2, false)],
            ),
            face(4, Surface::Plane(frame(2.0, true)), vec![lp(2, true)]),
        ];
        let sl = Slicer::from_solids(vec![(0, Solid::of_faces(faces, edges))]);
        let secs = sl.section(1.5, &SliceOptions::default()).unwrap();
        let cs: Vec<&Contour> = secs.iter().flat_map(|x| &x.contours).collect();
        assert_eq!(cs.len(), 1);
        let Segment::Arc(a) = &cs[0].segments[0] else {
            panic!("{:?}", cs[0].segments)
        };
        assert!((a.radius - r).abs() < 1e-8, "radius {}", a.radius);
        // Inside either part, the part's circle.
        assert!((count_area(&sl, 1.0).1 - std::f64::consts::PI * r * r).abs() < 1e-9);
        // A 0.04 x 0.9 mm pin and the same pin 0.5 um wider all round: the same contours
        // (1.2 % of its area, within its length times SAME_WIDTH); 10 um wider: not.
        let rect = |w: f64, h: f64| {
            let p = |a: f64, b: f64| Point::new(a, b);
            Contour::new(vec![
                Segment::line(p(0.0, 0.0), p(w, 0.0)),
                Segment::line(p(w, 0.0), p(w, h)),
                Segment::line(p(w, h), p(0.0, h)),
                Segment::line(p(0.0, h), p(0.0, 0.0)),
            ])
        };
        let pin = [rect(0.04, 0.9)];
        assert!(same_contours(&pin, &[rect(0.0405, 0.9)]));
        assert!(!same_contours(&pin, &[rect(0.05, 0.9)]));
    }

    /// Cuts 2 Z_EPS and Z_OFF off a face of a symmetric part are the same where the equal
    /// bosses' areas sort in another order (an Onshape bracket's four bosses differ in the
    /// 13th digit): contours pair by box, not by the order of their areas. A boss moved by
    /// 1 mm is not the same.
    #[test]
    fn same_contours_pairs_equal_bosses_by_their_boxes() {
        let sq = |x: f64, y: f64, grow: f64| {
            let p = |a: f64, b: f64| Point::new(a, b);
            let e = 1.0 + grow;
            Contour::new(vec![
                Segment::line(p(x, y), p(x + e, y)),
                Segment::line(p(x + e, y), p(x + e, y + 1.0)),
                Segment::line(p(x + e, y + 1.0), p(x, y + 1.0)),
                Segment::line(p(x, y + 1.0), p(x, y)),
            ])
        };
        let at = [(0.0, 0.0), (10.0, 0.0), (0.0, 10.0), (10.0, 10.0)];
        let a: Vec<Contour> = at
            .iter()
            .enumerate()
            .map(|(k, &(x, y))| sq(x, y, 1e-12 * k as f64))
            .collect();
        let b: Vec<Contour> = at
            .iter()
            .enumerate()
            .map(|(k, &(x, y))| sq(x, y, 1e-12 * (3 - k) as f64))
            .collect();
        assert!(same_contours(&a, &b));
        let mut c = b.clone();
        c[1] = sq(11.0, 0.0, 0.0);
        assert!(!same_contours(&a, &c));
    }

    /// The box's top edge along y = 0 split at a vertex 5 um above the top, in its middle (an
    /// NX module's pad: its walls' top edges 5 um above its top face). A plane 4 um above the
    /// top cuts only the two halves: an open chain. The nearest level is the vertex's; 2 Z_EPS
    /// below it the chain is open again and above it there is nothing. That empty cut lost the
    /// pad at the layer; the plane is moved off the level instead, to the top: the square.
    #[test]
    fn a_layer_under_a_vertex_that_stands_off_a_top_face_is_not_lost() {
        let mut s = box_solid(true);
        let k = s
            .edges
            .iter()
            .position(|e| e.start.y == 0.0 && e.end.y == 0.0 && e.start.z == 1.0 && e.end.z == 1.0)
            .unwrap();
        let (a, b) = (s.edges[k].start, s.edges[k].end);
        let m = Point3::new(0.5 * (a.x + b.x), 0.0, 1.0 + 5e-3);
        s.edges[k] = Edge::line(a, m, a, m);
        s.edges.push(Edge::line(m, b, m, b));
        let second = s.edges.len() - 1;
        for f in s.shells[0].faces.iter_mut() {
            for l in f.loops.iter_mut() {
                if let Some(i) = l.edges.iter().position(|oe| oe.edge == k) {
                    let forward = l.edges[i].forward;
                    let (e0, e1) = if forward { (k, second) } else { (second, k) };
                    l.edges[i] = OrientedEdge { edge: e0, forward };
                    l.edges.insert(i + 1, OrientedEdge { edge: e1, forward });
                }
            }
        }
        let sl = Slicer::from_solids(vec![(0, s)]);
        let (n, area) = count_area(&sl, 1.0 + 4e-3);
        assert_eq!(n, 1);
        assert!((area - 6.0).abs() < 1e-6, "{area}");
        assert_eq!(count_area(&sl, 1.0 + 2e-2).0, 0);
    }

    /// The box with faces of their own edges (no shared crossings) and its +x side moved
    /// 21 um out, edges and all (a Fusion 360 trackball body: two faces' pieces end 21 um
    /// apart at a vertex the writer left off both). The pieces' ends at the side's corners lie
    /// 21 um apart, over MAX_GAP: open chains at every cut, the layer an error. Joined up to
    /// LOOSE_GAP where every cut fails: the box's rectangle, 21 um wider.
    #[test]
    fn a_layer_whose_pieces_end_microns_apart_everywhere_is_closed_across_the_gaps() {
        let mut s = box_solid(false);
        let dx = Vector3::new(0.021, 0.0, 0.0);
        let side: Vec<usize> = s.shells[0].faces[5].loops[0]
            .edges
            .iter()
            .map(|oe| oe.edge)
            .collect();
        for k in side {
            let e = &s.edges[k];
            s.edges[k] = Edge::line(e.start + dx, e.end + dx, e.start + dx, e.end + dx);
        }
        if let Surface::Plane(f) = &mut s.shells[0].faces[5].surface {
            f.o += dx;
        }
        let sl = Slicer::from_solids(vec![(0, s)]);
        let secs = sl.section(0.5, &SliceOptions::default()).unwrap();
        let cs: Vec<&Contour> = secs.iter().flat_map(|x| &x.contours).collect();
        assert_eq!(cs.len(), 1);
        let a = cs[0].signed_area();
        assert!((a - 3.0 * 2.021).abs() < 1e-6, "{a}");
        // Within MAX_GAP alone, the pieces stay apart.
        let e = sl.solids[0].section_at(0.5, &SliceOptions::default(), stitch::MAX_GAP);
        assert!(e.is_err_and(|m| m.contains("open section chain")));
    }

    /// A prism 1 mm tall over the outline A (0, 0), B (2, 0), B', D (2, 3), E (0, 3): planes
    /// but for a vertical cylinder sliver (r = 5 mm) from B to B', 21 um along, which leaves
    /// the side AB at 2 degrees. That side's plane runs through A and (2, 0.9 um), so the
    /// edge at B lies 0.9 um off it, and the plane meets the cylinder 25.8 um along, past B'
    /// (a SolidWorks idler tensioner). Moved there, the crossing at B passed the one at B' and
    /// the sliver's section became the circle's other 2 pi, stitched into the outline. The
    /// crossing moves at most half way to B': the outline's area.
    #[test]
    fn a_crossing_is_not_moved_past_another_of_its_face() {
        use crate::geom2d::Point;
        use std::f64::consts::FRAC_PI_2;
        let (r, th, w, eps) = (5.0, 2f64.to_radians(), 0.021, 9e-4);
        let o = Point::new(2.0 - r * th.sin(), r * th.cos());
        let (phi_b, phi_b2) = (-(FRAC_PI_2 - th), -(FRAC_PI_2 - th) + w / r);
        let on_circle = |phi: f64| Point::new(o.x + r * phi.cos(), o.y + r * phi.sin());
        let outline = [
            Point::new(0.0, 0.0),
            Point::new(2.0, 0.0),
            on_circle(phi_b2),
            Point::new(2.0, 3.0),
            Point::new(0.0, 3.0),
        ];
        let at = |p: Point, z: f64| Point3::new(p.x, p.y, z);
        let n = outline.len();
        let mut edges: Vec<Edge> = (0..n)
            .map(|i| {
                let (a, b) = (at(outline[i], 0.0), at(outline[i], 1.0));
                Edge::line(a, b, a, b)
            })
            .collect();
        let plane = |p: Point, q: Point| {
            let d = (q - p) * (1.0 / (q - p).hypot());
            let x = Vector3::new(d.x, d.y, 0.0);
            let z = Vector3::new(d.y, -d.x, 0.0);
            Surface::Plane(Frame {
                o: at(p, 0.0),
                x,
                y: z.cross(x),
                z,
            })
        };
        let mut faces = Vec::new();
        for i in 0..n {
            let j = (i + 1) % n;
            let (surface, bottom_top) = if i == 1 {
                let f = Frame {
                    o: at(o, 0.0),
                    ..Frame::WORLD
                };
                let arc = |z: f64| Edge {
                    id: 0,
                    curve: Curve3::Circle {
                        f: Frame {
                            o: at(o, z),
                            ..Frame::WORLD
                        },
                        r,
                    },
                    t0: phi_b,
                    t1: phi_b2,
                    start: at(outline[1], z),
                    end: at(outline[2], z),
                    vertices: [at(outline[1], z), at(outline[2], z)],
                };
                (Surface::Cylinder { f, r }, [arc(0.0), arc(1.0)])
            } else {
                let q = if i == 0 {
                    Point::new(2.0, eps)
                } else {
                    outline[j]
                };
                let line = |z: f64| {
                    let (a, b) = (at(outline[i], z), at(outline[j], z));
                    Edge::line(a, b, a, b)
                };
                (plane(outline[i], q), [line(0.0), line(1.0)])
            };
            let [bottom, top] = bottom_top;
            edges.push(bottom);
            edges.push(top);
            let (eb, et) = (edges.len() - 2, edges.len() - 1);
            let oe = |edge: usize, forward: bool| OrientedEdge { edge, forward };
            faces.push(Face {
                id: 10 + i as u64,
                surface,
                same_sense: true,
                loops: vec![Loop {
                    id: 0,
                    edges: vec![oe(eb, true), oe(j, true), oe(et, false), oe(i, false)],
                    vertex: None,
                }],
            });
        }
        let solid = Solid::of_faces(faces, edges);
        let (count, area) = area_at_half(solid).unwrap();
        let poly = Contour::new(
            (0..n)
                .map(|i| crate::geom2d::Segment::line(outline[i], outline[(i + 1) % n]))
                .collect(),
        );
        assert_eq!(count, 1);
        assert!(
            (area - poly.signed_area()).abs() < 1e-5,
            "{area} {}",
            poly.signed_area()
        );
    }

    /// The top edge along y = 3 dipping 0.3 um below the top as well: the top's height fails
    /// on both sides (an open chain either way), and the layer is cut FACE_BAND / 2 below it,
    /// under the dip: the square.
    #[test]
    fn a_layer_whose_level_fails_both_ways_is_cut_off_it() {
        let sl = box_with_wavy_top(&[(0.0, 3e-4), (3.0, -3e-4)]);
        for z in [1.0, 1.0 + 1e-4] {
            let (n, area) = count_area(&sl, z);
            assert_eq!(n, 1, "z = {z}");
            assert!((area - 6.0).abs() < 1e-6, "z = {z}: {area}");
        }
    }

    /// A face whose normal the writer turned while its loops stay right (a C3D pad mirrored by
    /// its writer: its planes face into the material) has its normal turned back, by its
    /// neighbours' use of the shared edges; one whose loops were turned, against its
    /// neighbours' (or, with edges of its own, against its normal: an Altium pin's bend
    /// cylinders), has its loops reversed. Each left the side with no section: an open chain.
    #[test]
    fn a_face_whose_normal_or_loops_the_writer_turned_is_turned_back() {
        let (n, a) = area_at_half(box_solid(true)).unwrap();
        assert_eq!(n, 1);
        assert!((a - 6.0).abs() < 1e-12, "{a}");
        // The +x side's normal turned.
        let mut s = box_solid(true);
        s.shells[0].faces[5].same_sense = false;
        let (n, a) = area_at_half(s).unwrap();
        assert_eq!(n, 1);
        assert!((a - 6.0).abs() < 1e-12, "{a}");
        // The +x side's loop turned, edges shared and not.
        for shared in [true, false] {
            let mut s = box_solid(shared);
            s.shells[0].faces[5].loops[0].reverse();
            let (n, a) = area_at_half(s).unwrap();
            assert_eq!(n, 1, "shared {shared}");
            assert!((a - 6.0).abs() < 1e-12, "shared {shared}: {a}");
        }
        // The loops turned and so is the normal: consistent again, nothing to do.
        let mut s = box_solid(true);
        s.shells[0].faces[5].loops[0].reverse();
        s.shells[0].faces[5].same_sense = false;
        let p = PreparedSolid::new(0, s);
        assert!(!p.solid.shells[0].faces[5].same_sense);
    }

    /// A 10 x 10 mm square (counter-clockwise) or, with `hole`, the rectangle x0..x1, y0..y1
    /// clockwise.
    fn rect(x0: f64, y0: f64, x1: f64, y1: f64, hole: bool) -> Contour {
        use crate::geom2d::Point;
        let mut p = [
            Point::new(x0, y0),
            Point::new(x1, y0),
            Point::new(x1, y1),
            Point::new(x0, y1),
        ];
        if hole {
            p.reverse();
        }
        Contour::new(
            (0..4)
                .map(|i| crate::geom2d::Segment::line(p[i], p[(i + 1) % 4]))
                .collect(),
        )
    }

    /// A plane 1e-11 mm off tangent to a horizontal hole cuts it in a loop 3.3 mm long and a
    /// few nanometres wide: the material has no such hole (the walls' offset stitched a wall
    /// 4 mm across the part around one). A hole 2 um wide, twice the tolerance, stays; so does
    /// a part's own thin outline only where it is wider than the tolerance.
    #[test]
    fn holes_and_parts_thinner_than_the_tolerance_are_no_material_boundary() {
        let tol = 0.001;
        let section = |contours: Vec<Contour>| SolidSection {
            instance: 0,
            solid: 1,
            contours,
        };
        let outer = rect(0.0, 0.0, 10.0, 10.0, false);
        let sliver = rect(2.0, 5.0, 5.3, 5.0 + 6e-6, true);
        let r = material(&[section(vec![outer.clone(), sliver])], tol, 0.0);
        assert_eq!(r.len(), 1);
        assert!(r[0].holes.is_empty(), "{} holes", r[0].holes.len());
        let slot = rect(2.0, 5.0, 5.3, 5.002, true);
        let r = material(&[section(vec![outer.clone(), slot])], tol, 0.0);
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].holes.len(), 1);
        assert!((r[0].holes[0].area() - 3.3 * 0.002).abs() < 1e-12);
        // A part 0.5 um thin next to the square is no material; 1.5 um thin it is.
        let thin = |w: f64| rect(20.0, 0.0, 25.0, w, false);
        let r = material(&[section(vec![outer.clone(), thin(0.0005)])], tol, 0.0);
        assert_eq!(r.len(), 1);
        let r = material(&[section(vec![outer, thin(0.0015)])], tol, 0.0);
        assert_eq!(r.len(), 2);
    }

    fn cubic(a: [(f64, f64); 4]) -> crate::geom2d::Segment {
        crate::geom2d::Segment::Cubic(crate::geom2d::Cubic {
            p: a.map(|(x, y)| crate::geom2d::Point::new(x, y)),
        })
    }

    /// The walls of `contours` (one solid's section) at `d` in: their area, after checking that
    /// every sample of them is `d` from the boundary (within 0.3 um, the walls' fitting budget;
    /// along 8 mm of free-form boundary their area may be 1e-3 mm2 off the exact offset's).
    fn wall_area(contours: Vec<Contour>, d: f64) -> f64 {
        let tol = 1e-3;
        let kept = boundaries(&contours, tol);
        let regions = nest_contours(kept.clone(), tol);
        assert_eq!(regions.len(), 1);
        let out = crate::toolpath::offset::Source::new(&regions[0], tol)
            .offset(d, true)
            .unwrap();
        for s in out.iter().flat_map(|c| &c.segments) {
            for k in 0..=8 {
                let p = s.eval(k as f64 / 8.0);
                let dist = kept
                    .iter()
                    .map(|c| c.distance(p))
                    .fold(f64::INFINITY, f64::min);
                assert!((dist - d).abs() < 3e-4, "{p:?} is {dist} from the boundary");
            }
        }
        out.iter().map(|c| c.signed_area()).sum()
    }

    /// A round hole of a Ploopy button's section at z = 9.0033 (ST-Developer), stitched as one
    /// contour with a slit nanometres wide through the point where they meet (18 nm apart), in
    /// a 15 mm square. cavalier_contours' offset of the square with that hole has no hole (the
    /// part's wall ran through it, 225 um off). Split there, the slit is a sliver and goes; the
    /// walls go round the hole: 206.86640 mm2 without it (211.70), GEOS's buffer of the square less the hole, in
    /// 4000 chords per cubic.
    #[test]
    fn a_hole_that_is_a_figure_of_eight_is_offset_as_its_lobes() {
        use crate::geom2d::{Arc, Point, Segment};
        let hole = Contour::new(vec![
            cubic([
                (11.818610020622469, -37.57092458333972),
                (11.68335358581173, -37.6445525486709),
                (11.548372190228049, -37.71830616118622),
                (11.413677446346085, -37.7921866059788),
            ]),
            Segment::Arc(Arc {
                center: Point::new(81.68255400145478, -165.90550755735325),
                radius: 146.11891738411896,
                start_angle: -4.210705810748367,
                sweep: -0.0031580909723150086,
            }),
            cubic([
                (11.818620710522808, -37.57091034121987),
                (12.081108160723959, -37.22120569263138),
                (12.536928216599684, -37.08885971134146),
                (12.947685274259333, -37.24308984341237),
            ]),
            cubic([
                (12.947685274259333, -37.24308984341237),
                (13.358442331918985, -37.39731997548328),
                (13.630707200830436, -37.80304563951969),
                (13.622084330369164, -38.248070787004764),
            ]),
            cubic([
                (13.622084330369164, -38.248070787004764),
                (13.613461459907894, -38.693095934489826),
                (13.325912174395032, -39.07619688947962),
                (12.909825831833318, -39.197010411396484),
            ]),
            cubic([
                (12.909825831833318, -39.197010411396484),
                (12.493739489271604, -39.317823933313335),
                (12.043757458451493, -39.14887025194367),
                (11.795222034197698, -38.778512778200025),
            ]),
            cubic([
                (11.795222034197698, -38.778512778200025),
                (11.546686609943903, -38.40815530445638),
                (11.556128685819239, -37.920634097844385),
                (11.818610020622469, -37.57092458333972),
            ]),
        ]);
        let kept = boundaries(std::slice::from_ref(&hole), 1e-3);
        assert_eq!(kept.len(), 1, "the round hole alone");
        assert!((kept[0].signed_area() - hole.signed_area()).abs() < 2e-6);
        let area = wall_area(vec![rect(5.0, -45.0, 20.0, -30.0, false), hole], 0.225);
        assert!((area - 206.86640).abs() < 1e-3, "{area}");
    }

    /// A Ploopy button's section at z = 9.0033 (ST-Developer) stitched a lens 11 um wide as a
    /// hole whose tip meets the outline, with a 31 nm edge that the outline runs along the other
    /// way; here in a box. cavalier_contours' offset left the lens out (the part's outer wall
    /// ran 220 um into it). Spliced, the lens is a notch of the outline and the walls go round
    /// it: 25.75673 mm2 (GEOS's buffer of the notched outline, 4000 chords per cubic; 27.32
    /// without the lens).
    #[test]
    fn a_hole_sharing_an_edge_with_the_outline_is_offset_as_its_notch() {
        use crate::geom2d::{Point, Segment};
        let a = Point::new(34.95681777116646, -28.50125232264373);
        let b = Point::new(34.956839315769656, -28.501275148063925);
        let c = Point::new(31.840408301436522, -30.43363497862075);
        let p = Point::new;
        let outer = Contour::new(vec![
            cubic([
                (36.99482255316043, -28.348690384243703),
                (36.31572683521818, -28.418048151585808),
                (35.63527218611421, -28.470946937173597),
                (a.x, a.y),
            ]),
            Segment::line(a, b),
            Segment::line(b, p(33.12051961487503, -28.58327263532808)),
            Segment::line(p(33.12051961487503, -28.58327263532808), p(30.0, -28.6)),
            Segment::line(p(30.0, -28.6), p(30.0, -33.0)),
            Segment::line(p(30.0, -33.0), p(37.5, -33.0)),
            Segment::line(p(37.5, -33.0), p(36.99482255316043, -28.348690384243703)),
        ]);
        let lens = Contour::new(vec![
            cubic([
                (a.x, a.y),
                (33.92857932830046, -29.165772359557906),
                (32.89011156679153, -29.808897087006667),
                (c.x, c.y),
            ]),
            Segment::line(c, b),
            Segment::line(b, a),
        ]);
        let whole = outer.signed_area() + lens.signed_area();
        let kept = boundaries(&[outer.clone(), lens.clone()], 1e-3);
        assert_eq!(kept.len(), 1, "one notched outline");
        assert_eq!(kept[0].segments.len(), 8);
        assert!((kept[0].signed_area() - whole).abs() < 1e-12);
        let area = wall_area(vec![outer, lens], 0.225);
        assert!((area - 25.75673).abs() < 1e-3, "{area}");
    }

    /// Part of a SolidWorks 2024 shell's hole (engicad part58 at z = -25.6828, walldev DUMPV),
    /// as bulge vertices, closed above by two lines: where an edge's B-spline ends 0.27 mm from
    /// its vertex, the loop crosses itself in a lobe 6 um across.
    const TWISTED_HOLE: [(f64, f64, f64); 54] = [
        (21.2944037136549, 9.003642660180326, 0.00073434421743954),
        (21.118429084683726, 6.957893664722469, 0.00082074650929782),
        (20.948818144678057, 4.9116096503075894, 0.00099350492043409),
        (20.78663335190106, 2.864724957433919, -0.02892101749233073),
        (20.75922862036199, 2.662789242026058, -0.02852760250393231),
        (20.708857700155676, 2.46531626297595, -0.02765374543857316),
        (20.637696244634384, 2.2774486051091225, -0.02649920885763771),
        (20.54663768641737, 2.0983490716052624, -0.02590624372080095),
        (20.437084658541732, 1.9293536371805897, -0.02468513323771762),
        (20.31100950837669, 1.772266388617425, -0.02439240768479372),
        (20.168648410685446, 1.626752825891202, -0.02351181679014151),
        (20.013009363724173, 1.495511219308001, -0.04457072161118154),
        (19.671357083386027, 1.27918333557139, -0.0410380411922484),
        (19.29763229205343, 1.1240970631245166, -0.03956890463780721),
        (18.903806132107984, 1.030961809854713, -0.03830003442098881),
        (18.500222878256135, 1.0000018899425793, 0.0),
        (15.927859053124479, 1.0000018899425793, 0.00027532503150213),
        (15.914952197450923, 1.0045061977067267, 0.00027442503648617),
        (15.902040397080263, 1.0089963116663352, 0.0),
        (15.900148645856332, 1.0035505552588984, 0.0),
        (15.914730362240405, 1.0296703455431586, 0.0),
        (15.914648120038708, 1.0297161949742162, 0.0),
        (15.914565874443587, 1.0297620448988756, 0.0),
        (15.914401380604994, 1.0298537420311118, 0.0),
        (15.914072382335167, 1.0300371254267373, 0.0),
        (15.913414343431855, 1.0304038487384282, 0.0),
        (15.912098096225819, 1.0311371214102345, 0.0),
        (15.909464924657689, 1.0326029706809103, 0.0),
        (15.904195876431778, 1.0355318827988862, 0.00020730677176825),
        (15.898922643744026, 1.0384573995371502, 0.0002071411316687),
        (15.893646987918839, 1.0413785443109012, 0.00020715014002205),
        (15.888366583498453, 1.0442966043703583, 0.00020698616280471),
        (15.883083763939721, 1.0472102898155005, 0.0),
        (15.877796796396602, 1.0501205569502696, 0.0),
        (15.875151977281561, 1.0515742869973885, 0.0),
        (15.87382923433139, 1.0523008008767554, 0.0),
        (15.873167779563557, 1.0526639699973983, 0.0),
        (15.872837031363366, 1.0528455325988357, 0.0),
        (15.872671652060074, 1.052936308409319, 0.0),
        (15.872588961107738, 1.0529816949419373, 0.0),
        (15.872506271811453, 1.0530270791744034, 0.0),
        (15.84632131859149, 1.0281912453320086, 0.00936213271053086),
        (15.375654701824214, 1.1793196763192402, 0.00849266519566676),
        (14.899877912470581, 1.3135526392731247, 0.00806917972936919),
        (14.419358706115787, 1.4320933905853934, 0.00722111806084459),
        (13.935427196888275, 1.5358894276754356, 0.00681078065377048),
        (13.448528535752715, 1.6261110839388593, 0.00600791661702263),
        (12.959467045618922, 1.7038234191468788, 0.0056090691081885),
        (12.469624238326537, 1.7700325141776645, 0.00485593209221391),
        (11.978495332436855, 1.8259764222953798, 0.0046164669149231),
        (11.484596734816993, 1.8727769581641844, 0.00411403595842562),
        (10.989951948745274, 1.9109472220162047, 0.0),
        (10.989951948745274, 9.0, 0.0),
        (21.2944037136549, 9.0, 0.0),
    ];

    #[test]
    fn a_hole_that_crosses_itself_in_a_lobe_keeps_its_wall() {
        let hole = Contour::from_bulge_polyline(&TWISTED_HOLE);
        assert!(!hole.is_ccw());
        let c = [(5.0, -5.0), (30.0, -5.0), (30.0, 15.0), (5.0, 15.0)];
        let pt = |i: usize| crate::geom2d::Point::new(c[i % 4].0, c[i % 4].1);
        let outer = Contour::new(
            (0..4)
                .map(|i| crate::geom2d::Segment::line(pt(i), pt(i + 1)))
                .collect(),
        );
        let section = SolidSection {
            instance: 0,
            solid: 0,
            contours: vec![outer, hole.clone()],
        };
        let regions = material(&[section], 1e-3, 0.0);
        assert_eq!(regions.len(), 1);
        assert_eq!(regions[0].holes.len(), 1);
        let h = &regions[0].holes[0];
        // The lobe is cut out: the hole is its loop less 1e-5 mm2 and a segment.
        assert!((h.area() - hole.area()).abs() < 1e-5, "{}", h.area());
        assert!(h.segments.len() < hole.segments.len());
        // The wall keeps the hole: two loops, the hole's 0.225 mm from it to 1 um all round (its
        // offset by cavalier_contours was empty with the lobe).
        let s = crate::config::Settings::default();
        let walls = crate::toolpath::walls(&regions[0], &s).unwrap();
        assert_eq!(walls[0].len(), 2);
        let ring = walls[0].iter().find(|c| !c.is_ccw()).unwrap();
        assert!(ring.area() > hole.area());
        for g in &ring.segments {
            for k in 0..=20 {
                let d = h.distance(g.eval(k as f64 / 20.0));
                assert!(
                    (d - 0.225).abs() < 1e-3,
                    "{d} at {:?}",
                    g.eval(k as f64 / 20.0)
                );
            }
        }
    }

    /// One solid's `frame` as material (one region) and its outer wall (one loop, 0.225 mm from
    /// the material's boundary within 1 um at 21 points per segment).
    fn one_wall_of(frame: &Contour) -> (Contour, Contour) {
        assert!(frame.is_ccw());
        let section = SolidSection {
            instance: 0,
            solid: 0,
            contours: vec![frame.clone()],
        };
        let mut regions = material(&[section], 1e-3, 0.0);
        assert_eq!(regions.len(), 1);
        let s = crate::config::Settings::default();
        let mut walls = crate::toolpath::walls(&regions[0], &s).unwrap();
        assert_eq!(walls[0].len(), 1);
        let (outer, wall) = (regions.remove(0).outer, walls.remove(0).remove(0));
        for g in &wall.segments {
            for k in 0..=20 {
                let p = g.eval(k as f64 / 20.0);
                let d = outer.distance(p);
                assert!((d - 0.225).abs() < 1e-3, "{d} at {p:?}");
            }
        }
        (outer, wall)
    }

    /// A tube of radius 20 with a bar 3.56 mm thick running from it, as a CimatronE chair's
    /// frame is cut: the tube's section arc runs 0.115 mm past the bar's lower edge (the file's
    /// edge stops short of the bar; OCCT's section has the same gap), and the stitched contour
    /// comes back to the bar in a line. The hairpin is cut: the contour turns back nowhere, the
    /// material keeps its area (to 1e-4 mm2), and the outer wall runs round the whole frame,
    /// 0.225 mm from its boundary everywhere (cavalier_contours' offset of the frame with the
    /// hairpin was empty at every distance).
    #[test]
    fn a_hairpin_where_a_face_stops_short_of_its_neighbour_is_cut_and_the_wall_kept() {
        use crate::geom2d::{Arc, Point, Segment};
        let (r, h, x1): (f64, f64, f64) = (20.0, 1.78, 300.0);
        let a0 = (h / r).asin();
        let xj = (r * r - h * h).sqrt();
        let over = 0.115 / r;
        let arc = Arc::new(
            Point::new(0.0, 0.0),
            r,
            a0,
            2.0 * std::f64::consts::PI - 2.0 * a0 + over,
        );
        let frame = Contour::new(vec![
            Segment::line(Point::new(x1, -h), Point::new(x1, h)),
            Segment::line(Point::new(x1, h), Point::new(xj, h)),
            Segment::Arc(arc),
            Segment::line(Segment::Arc(arc).end(), Point::new(xj, -h)),
            Segment::line(Point::new(xj, -h), Point::new(x1, -h)),
        ]);
        let (outer, wall) = one_wall_of(&frame);
        assert!(
            (outer.area() - frame.area()).abs() < 1e-4,
            "{} {}",
            outer.area(),
            frame.area()
        );
        let n = outer.segments.len();
        for k in 0..n {
            let (a, b) = (&outer.segments[k], &outer.segments[(k + 1) % n]);
            assert!(
                a.tangent(1.0).dot(b.tangent(0.0)) > -0.7,
                "turns back at {:?}",
                a.end()
            );
        }
        let want = 2.0 * (x1 - xj) + 2.0 * std::f64::consts::PI * r;
        assert!(wall.length() > 0.9 * want, "{} of {want}", wall.length());
    }

    /// A tube of radius 20 and a leg leaving it, as a CimatronE chair's frame is cut: the tube's
    /// arc stops, the stitched contour runs 0.085 mm into the tube to where the leg's section
    /// starts, and the leg crosses the tube's arc on its way out. The lobe between (0.2 mm
    /// round) runs with the contour inside the rest of it: it is cut out, the material keeps
    /// its area to 1e-2 mm2 of 1.3e3, and the outer wall runs round tube and leg 0.225 mm
    /// from the boundary everywhere (cavalier_contours' offset with the lobe was empty).
    #[test]
    fn a_lobe_where_a_face_starts_inside_its_neighbour_is_cut_and_the_wall_kept() {
        use crate::geom2d::{Arc, Point, Segment};
        use std::f64::consts::PI;
        let r: f64 = 20.0;
        let o = Point::new(0.0, 0.0);
        let (ts, te) = (1.49, 1.3107);
        let a1 = Segment::Arc(Arc::new(o, r, ts, PI - ts));
        let a2 = Segment::Arc(Arc::new(o, r, PI, PI));
        let a3 = Segment::Arc(Arc::new(o, r, 0.0, te));
        let p0 = Point::new((r - 0.085) * te.cos(), (r - 0.085) * te.sin());
        let f1 = Point::new(30.0, 40.0);
        let frame = Contour::new(vec![
            a1,
            a2,
            a3,
            Segment::line(a3.end(), p0),
            Segment::line(p0, f1),
            Segment::line(f1, a1.start()),
        ]);
        let (outer, wall) = one_wall_of(&frame);
        // The lobe is a sliver of about 0.085 x 0.1 / 2 mm2.
        assert!(
            (outer.area() - frame.area()).abs() < 1e-2,
            "{} {}",
            outer.area(),
            frame.area()
        );
        assert!(outer.segments.len() < frame.segments.len() + 2);
        assert!(wall.length() > 0.9 * 2.0 * PI * r, "{}", wall.length());
    }
}
