//! Seeded mutation test of the STEP loader and the slicer behind it: thousands of damaged copies
//! of the small fixtures (bytes flipped, lines cut, deleted, duplicated or swapped, references
//! renumbered, made dangling or cyclic, numbers made NaN, huge, negative or zero, strings and
//! escapes broken, entity names changed, lists truncated, the file cut short), and "grafts": a
//! reference replaced by hostile entities of the same role appended to the DATA section (trims at
//! 1e300, self-referencing ORIENTED_FACE / ORIENTED_CLOSED_SHELL / SURFACE_CURVE / OFFSET_SURFACE,
//! B-splines with impossible degrees, knots, weights and nets, degenerate placements and
//! directions, extreme units and transformation scales). Each goes through `load_str` and, if it
//! loads, through the slicer at three heights.
//!
//! Asserted for every mutation: no panic escapes; the library raises no panic internally either
//! (its own catch_unwind would turn one into an "internal failure" error; such mutations are
//! counted and printed); no mutation takes more than 10 s in release (a watchdog thread catches
//! hangs; 100 s in unoptimised builds); every error and warning names an entity (`#n`) or a line.
//! Printed: counts by outcome and error kind, the slowest mutations, and the mutations that loaded
//! without error but gave no contour (where silent loss would hide).
//!
//! `STEP_MUTATIONS=n` overrides the count (default 3000 in release, 400 in debug builds);
//! `STEP_MUTATION_SEED=s` the seed. A failing or slow mutation is written to the temp directory
//! (and the running one to `step_mutation_current.step` there, for crashes no test can catch);
//! `STEP_REPLAY=file cargo test --release --test step_mutation replay -- --ignored --nocapture`
//! replays one file.

mod step_support;

use std::collections::{BTreeMap, HashMap};
use std::sync::mpsc;
use std::time::Instant;
use step_support::*;

/// xorshift64*: small, seeded, no dependency.
pub struct Rng(u64);
impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }
    pub fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.below(v.len())]
    }
}

/// Small fixtures (the two 100+ kB ones would dominate the run time).
const FIXTURES: [&str; 13] = [
    "box.step",
    "box_holes.step",
    "cone.step",
    "cylinder.step",
    "extruded_spline.step",
    "inch_part.step",
    "loft.step",
    "revolve_spline.step",
    "sphere.step",
    "tilted_cylinder.step",
    "torus.step",
    "void_box.step",
    "assembly_nested.step",
];

/// Fixtures the slicer sections to nothing (none since whole-surface faces such as the sphere
/// bounded by one VERTEX_LOOP slice).
const KNOWN_EMPTY: [&str; 0] = [];

const NUMBERS: [&str; 24] = [
    "NaN",
    "nan",
    "inf",
    "1E400",
    "-1E400",
    "1E308",
    "-1E308",
    "1E-320",
    "0.",
    "0",
    "-0.",
    "-1.",
    "-1",
    "1E30",
    "2147483647",
    "9223372036854775807",
    "99999999999999999999",
    "1000000",
    "100000000",
    "-5",
    "3",
    "7E-13",
    "1.E",
    "6.28318530718",
];

const GARBAGE: [&str; 18] = [
    "",
    "$",
    "*",
    "(",
    ")",
    ",",
    ";",
    "'",
    "#",
    "#0",
    "=",
    ".T.",
    ".U.",
    "\u{e9}",
    "/*",
    "\\X2\\",
    "\\S\\\u{e9}",
    "\\S\\",
];

/// Byte spans of interesting tokens in the text.
#[derive(Default)]
struct Tokens {
    /// `#n` references (not the instance id at the start of a definition): (start, end, n).
    refs: Vec<(usize, usize, u64)>,
    /// Instance definitions `#n =`: (start of line, n).
    defs: Vec<(usize, u64)>,
    /// Numbers inside parameters.
    nums: Vec<(usize, usize)>,
    /// Keywords followed by '('.
    names: Vec<(usize, usize)>,
    /// Quoted strings (including quotes).
    strings: Vec<(usize, usize)>,
    /// '(' positions.
    lists: Vec<usize>,
}

fn tokens(b: &[u8]) -> Tokens {
    let mut t = Tokens::default();
    let data = b.windows(5).position(|w| w == b"DATA;").unwrap_or(0);
    let mut i = data;
    let mut at_def = true;
    while i < b.len() {
        let c = b[i];
        match c {
            b'\'' => {
                let s = i;
                i += 1;
                while i < b.len() && b[i] != b'\'' {
                    i += 1;
                }
                t.strings.push((s, (i + 1).min(b.len())));
                i += 1;
                continue;
            }
            b'#' => {
                let s = i;
                i += 1;
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
                let n: u64 = std::str::from_utf8(&b[s + 1..i])
                    .ok()
                    .and_then(|x| x.parse().ok())
                    .unwrap_or(0);
                if at_def {
                    t.defs.push((s, n));
                    at_def = false;
                } else {
                    t.refs.push((s, i, n));
                }
                continue;
            }
            b';' => at_def = true,
            b'(' => t.lists.push(i),
            b'0'..=b'9' | b'-' | b'+' if i > 0 && matches!(b[i - 1], b'(' | b',' | b' ') => {
                let s = i;
                i += 1;
                while i < b.len() && matches!(b[i], b'0'..=b'9' | b'.' | b'E' | b'e' | b'-' | b'+')
                {
                    i += 1;
                }
                t.nums.push((s, i));
                continue;
            }
            b'A'..=b'Z' => {
                let s = i;
                while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                    i += 1;
                }
                if b.get(i) == Some(&b'(') {
                    t.names.push((s, i));
                }
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    t
}

fn line_starts(b: &[u8]) -> Vec<usize> {
    let mut v = vec![0];
    v.extend(
        b.iter()
            .enumerate()
            .filter(|(_, c)| **c == b'\n')
            .map(|(i, _)| i + 1),
    );
    v
}

fn splice(b: &mut Vec<u8>, s: usize, e: usize, with: &[u8]) {
    b.splice(s..e, with.iter().copied());
}

const ENTITY_NAMES: [&str; 24] = [
    "CARTESIAN_POINT",
    "DIRECTION",
    "VECTOR",
    "LINE",
    "CIRCLE",
    "ELLIPSE",
    "B_SPLINE_CURVE_WITH_KNOTS",
    "B_SPLINE_SURFACE_WITH_KNOTS",
    "PLANE",
    "CYLINDRICAL_SURFACE",
    "CONICAL_SURFACE",
    "TOROIDAL_SURFACE",
    "SPHERICAL_SURFACE",
    "EDGE_CURVE",
    "ORIENTED_EDGE",
    "EDGE_LOOP",
    "FACE_BOUND",
    "ADVANCED_FACE",
    "CLOSED_SHELL",
    "MANIFOLD_SOLID_BREP",
    "AXIS2_PLACEMENT_3D",
    "TRIMMED_CURVE",
    "SURFACE_OF_REVOLUTION",
    "OFFSET_SURFACE",
];

/// Type name of every instance (the first record's name; complex ones get all names joined).
fn types(b: &[u8], t: &Tokens) -> HashMap<u64, String> {
    let mut out = HashMap::new();
    for &(s, id) in &t.defs {
        let rest = &b[s..b.len().min(s + 400)];
        let Some(eq) = rest.iter().position(|c| *c == b'=') else {
            continue;
        };
        let mut i = eq + 1;
        while i < rest.len() && rest[i].is_ascii_whitespace() {
            i += 1;
        }
        let j = rest[i..]
            .iter()
            .position(|c| *c == b';')
            .map(|j| i + j)
            .unwrap_or(rest.len());
        let body = String::from_utf8_lossy(&rest[i..j]);
        let name = if body.starts_with('(') {
            body.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .filter(|w| {
                    !w.is_empty()
                        && w.chars()
                            .all(|c| c.is_ascii_uppercase() || c == '_' || c.is_ascii_digit())
                })
                .collect::<Vec<_>>()
                .join(" ")
        } else {
            body.split('(').next().unwrap_or("").trim().to_string()
        };
        out.insert(id, name);
    }
    out
}

const HOSTILE: [&str; 14] = [
    "1E300",
    "-1E300",
    "1E-300",
    "0.",
    "-1.",
    "1E15",
    "6.28318530718",
    "1E9",
    "1.",
    "0.5",
    "3.",
    "-3.",
    "1E-12",
    "2.2250738585072014E-308",
];

/// Appends hostile entities with fresh ids.
struct Graft<'r> {
    rng: &'r mut Rng,
    next: u64,
    lines: Vec<String>,
    /// Existing ids by kind, to reuse.
    points: Vec<u64>,
    curves: Vec<u64>,
    placements: Vec<u64>,
    directions: Vec<u64>,
}

impl Graft<'_> {
    fn id(&mut self) -> u64 {
        self.next += 1;
        self.next
    }
    fn put(&mut self, id: u64, body: String) -> u64 {
        self.lines.push(format!("#{id} = {body};\n"));
        id
    }
    fn add(&mut self, body: String) -> u64 {
        let id = self.id();
        self.put(id, body)
    }
    fn h(&mut self) -> &'static str {
        HOSTILE[self.rng.below(HOSTILE.len())]
    }
    fn existing(&mut self, which: u8) -> Option<u64> {
        let v = match which {
            b'p' => &self.points,
            b'c' => &self.curves,
            b'a' => &self.placements,
            _ => &self.directions,
        };
        if v.is_empty() {
            None
        } else {
            Some(v[self.rng.below(v.len())])
        }
    }
    fn point(&mut self) -> u64 {
        if self.rng.below(2) == 0
            && let Some(p) = self.existing(b'p')
        {
            return p;
        }
        let (x, y, z) = (self.h(), self.h(), self.h());
        match self.rng.below(6) {
            0 => self.add("CARTESIAN_POINT('',())".into()),
            1 => self.add(format!("CARTESIAN_POINT('',({x}))")),
            _ => self.add(format!("CARTESIAN_POINT('',({x},{y},{z}))")),
        }
    }
    fn direction(&mut self) -> u64 {
        if self.rng.below(2) == 0
            && let Some(d) = self.existing(b'd')
        {
            return d;
        }
        let (x, y, z) = (self.h(), self.h(), self.h());
        match self.rng.below(4) {
            0 => self.add("DIRECTION('',(0.,0.,0.))".into()),
            1 => self.add("DIRECTION('',(1E-310,0.,0.))".into()),
            _ => self.add(format!("DIRECTION('',({x},{y},{z}))")),
        }
    }
    fn placement(&mut self) -> u64 {
        if self.rng.below(2) == 0
            && let Some(a) = self.existing(b'a')
        {
            return a;
        }
        let p = self.point();
        let d1 = self.direction();
        let d2 = if self.rng.below(3) == 0 {
            d1
        } else {
            self.direction()
        };
        self.add(format!("AXIS2_PLACEMENT_3D('',#{p},#{d1},#{d2})"))
    }
    fn curve(&mut self, depth: usize) -> u64 {
        if (depth > 2 || self.rng.below(3) == 0)
            && let Some(c) = self.existing(b'c')
        {
            return c;
        }
        if depth > 2 {
            let p = self.point();
            let d = self.direction();
            let v = self.add(format!("VECTOR('',#{d},1.)"));
            return self.add(format!("LINE('',#{p},#{v})"));
        }
        self.hostile_curve(None, depth)
    }
    /// A hostile curve, built on `basis` where one is given.
    fn hostile_curve(&mut self, basis: Option<u64>, depth: usize) -> u64 {
        let b = match basis {
            Some(b) => b,
            None => self.curve(depth + 1),
        };
        let sense = *self.rng.pick(&[".T.", ".F."]);
        match self.rng.below(13) {
            0 | 1 => {
                let (h1, h2) = (self.h(), self.h());
                self.add(format!("TRIMMED_CURVE('',#{b},(PARAMETER_VALUE({h1})),(PARAMETER_VALUE({h2})),{sense},.PARAMETER.)"))
            }
            2 => {
                let (p, q) = (self.point(), self.point());
                self.add(format!(
                    "TRIMMED_CURVE('',#{b},(#{p}),(#{q}),{sense},.CARTESIAN.)"
                ))
            }
            3 => {
                let id = self.id();
                let seg = self.add(format!(
                    "COMPOSITE_CURVE_SEGMENT(.CONTINUOUS.,{sense},#{b})"
                ));
                let cyc = self.add(format!("COMPOSITE_CURVE_SEGMENT(.CONTINUOUS.,.T.,#{id})"));
                let segs = if self.rng.below(2) == 0 {
                    format!("#{seg},#{cyc}")
                } else {
                    format!("#{seg},#{seg}")
                };
                self.put(id, format!("COMPOSITE_CURVE('',({segs}),.F.)"))
            }
            4 => {
                let id = self.id();
                let target = if self.rng.below(2) == 0 { id } else { b };
                self.put(id, format!("SURFACE_CURVE('',#{target},(),.CURVE_3D.)"))
            }
            5 | 6 => {
                let deg = *self.rng.pick(&[
                    "1",
                    "2",
                    "3",
                    "0",
                    "-1",
                    "25",
                    "26",
                    "1000000",
                    "9223372036854775807",
                ]);
                let n = 1 + self.rng.below(6);
                let pts: Vec<String> = (0..n).map(|_| format!("#{}", self.point())).collect();
                let m = 1 + self.rng.below(4);
                let mults: Vec<String> = (0..m)
                    .map(|_| {
                        self.rng
                            .pick(&["1", "2", "3", "4", "0", "-1", "1000000"])
                            .to_string()
                    })
                    .collect();
                let knots: Vec<String> = (0..m)
                    .map(|i| {
                        if self.rng.below(3) == 0 {
                            self.h().to_string()
                        } else {
                            format!("{i}.")
                        }
                    })
                    .collect();
                let (pts, mults, knots) = (pts.join(","), mults.join(","), knots.join(","));
                if self.rng.below(2) == 0 {
                    self.add(format!("B_SPLINE_CURVE_WITH_KNOTS('',{deg},({pts}),.UNSPECIFIED.,.F.,.F.,({mults}),({knots}),.UNSPECIFIED.)"))
                } else {
                    let w: Vec<&str> = (0..n)
                        .map(|_| *self.rng.pick(&["1.", "0.", "-1.", "1E300", "1E-300", "2."]))
                        .collect();
                    let w = w.join(",");
                    self.add(format!("( BOUNDED_CURVE() B_SPLINE_CURVE({deg},({pts}),.UNSPECIFIED.,.F.,.F.) B_SPLINE_CURVE_WITH_KNOTS(({mults}),({knots}),.UNSPECIFIED.) CURVE() GEOMETRIC_REPRESENTATION_ITEM() RATIONAL_B_SPLINE_CURVE(({w})) REPRESENTATION_ITEM('') )"))
                }
            }
            7 => {
                let deg = *self.rng.pick(&["1", "2", "3", "0", "30"]);
                let n = 1 + self.rng.below(7);
                let pts: Vec<String> = (0..n).map(|_| format!("#{}", self.point())).collect();
                let kind =
                    *self
                        .rng
                        .pick(&["BEZIER_CURVE", "UNIFORM_CURVE", "QUASI_UNIFORM_CURVE"]);
                self.add(format!(
                    "{kind}('',{deg},({}),.UNSPECIFIED.,.F.,.F.)",
                    pts.join(",")
                ))
            }
            8 => {
                let a = self.placement();
                let (h1, h2) = (self.h(), self.h());
                let kind = *self
                    .rng
                    .pick(&["ELLIPSE", "HYPERBOLA", "CIRCLE", "PARABOLA"]);
                match kind {
                    "CIRCLE" | "PARABOLA" => self.add(format!("{kind}('',#{a},{h1})")),
                    _ => self.add(format!("{kind}('',#{a},{h1},{h2})")),
                }
            }
            9 => {
                let p = self.point();
                let q = if self.rng.below(2) == 0 {
                    p
                } else {
                    self.point()
                };
                self.add(format!("POLYLINE('',(#{p},#{q}))"))
            }
            10 => {
                let p = self.point();
                let d = self.direction();
                let m = self.h();
                let v = self.add(format!("VECTOR('',#{d},{m})"));
                self.add(format!("LINE('',#{p},#{v})"))
            }
            _ => {
                let (h1, h2) = (self.h(), self.h());
                let t = self.add(format!("TRIMMED_CURVE('',#{b},(PARAMETER_VALUE({h1})),(PARAMETER_VALUE({h2})),{sense},.PARAMETER.)"));
                self.add(format!("TRIMMED_CURVE('',#{t},(PARAMETER_VALUE({h2})),(PARAMETER_VALUE({h1})),.T.,.PARAMETER.)"))
            }
        }
    }
    fn hostile_surface(&mut self, basis: u64) -> u64 {
        match self.rng.below(11) {
            0 => {
                let h = self.h();
                self.add(format!("OFFSET_SURFACE('',#{basis},{h},.F.)"))
            }
            1 => {
                let id = self.id();
                let kind = *self.rng.pick(&[
                    "OFFSET_SURFACE('',#{id},1.,.F.)",
                    "RECTANGULAR_TRIMMED_SURFACE('',#{id},0.,1.,0.,1.,.T.,.T.)",
                    "CURVE_BOUNDED_SURFACE('',#{id},(),.F.)",
                ]);
                self.put(id, kind.replace("{id}", &id.to_string()))
            }
            2 | 3 => {
                let c = self.curve(0);
                let p = self.point();
                let d = self.direction();
                let ax = self.add(format!("AXIS1_PLACEMENT('',#{p},#{d})"));
                self.add(format!("SURFACE_OF_REVOLUTION('',#{c},#{ax})"))
            }
            4 => {
                let c = self.curve(0);
                let d = self.direction();
                let m = self.h();
                let v = self.add(format!("VECTOR('',#{d},{m})"));
                self.add(format!("SURFACE_OF_LINEAR_EXTRUSION('',#{c},#{v})"))
            }
            5 => {
                let a = self.placement();
                let r = self.h();
                let ang = *self.rng.pick(&[
                    "1E-300",
                    "1E-9",
                    "1.5707963",
                    "0.7",
                    "1.5707963267948966",
                    "-0.5",
                ]);
                self.add(format!("CONICAL_SURFACE('',#{a},{r},{ang})"))
            }
            6 => {
                let a = self.placement();
                let (r1, r2) = (self.h(), self.h());
                let kind = *self
                    .rng
                    .pick(&["TOROIDAL_SURFACE", "DEGENERATE_TOROIDAL_SURFACE"]);
                self.add(format!("{kind}('',#{a},{r1},{r2})"))
            }
            7 => {
                let a = self.placement();
                let r = self.h();
                let kind = *self.rng.pick(&["SPHERICAL_SURFACE", "CYLINDRICAL_SURFACE"]);
                self.add(format!("{kind}('',#{a},{r})"))
            }
            8 => {
                let a = self.placement();
                self.add(format!("PLANE('',#{a})"))
            }
            _ => {
                let (ud, vd) = (
                    *self.rng.pick(&["1", "2", "3", "0", "26", "1000000"]),
                    *self.rng.pick(&["1", "2", "3", "-4"]),
                );
                let (nu, nv) = (1 + self.rng.below(4), 1 + self.rng.below(4));
                let rows: Vec<String> = (0..nu)
                    .map(|_| {
                        let k = if self.rng.below(8) == 0 { nv + 1 } else { nv };
                        let r: Vec<String> = (0..k).map(|_| format!("#{}", self.point())).collect();
                        format!("({})", r.join(","))
                    })
                    .collect();
                let um = *self
                    .rng
                    .pick(&["(2,2)", "(1,1)", "(4,4)", "(3,1,3)", "(1000000,1)"]);
                let vm = *self.rng.pick(&["(2,2)", "(1,1)", "(4,4)", "(2)"]);
                let uk =
                    *self
                        .rng
                        .pick(&["(0.,1.)", "(1.,0.)", "(0.,1E300)", "(0.,0.5,1.)", "(0.,0.)"]);
                let vk = *self.rng.pick(&["(0.,1.)", "(-1E300,1E300)", "(0.,2.)"]);
                let kind = *self.rng.pick(&[
                    "B_SPLINE_SURFACE_WITH_KNOTS",
                    "BEZIER_SURFACE",
                    "UNIFORM_SURFACE",
                    "QUASI_UNIFORM_SURFACE",
                ]);
                if kind == "B_SPLINE_SURFACE_WITH_KNOTS" {
                    self.add(format!("{kind}('',{ud},{vd},({}),.UNSPECIFIED.,.F.,.F.,.F.,{um},{vm},{uk},{vk},.UNSPECIFIED.)", rows.join(",")))
                } else {
                    self.add(format!(
                        "{kind}('',{ud},{vd},({}),.UNSPECIFIED.,.F.,.F.,.F.)",
                        rows.join(",")
                    ))
                }
            }
        }
    }
}

const CURVE_TYPES: [&str; 7] = [
    "LINE",
    "CIRCLE",
    "ELLIPSE",
    "B_SPLINE_CURVE_WITH_KNOTS",
    "SURFACE_CURVE",
    "SEAM_CURVE",
    "TRIMMED_CURVE",
];
const SURFACE_TYPES: [&str; 8] = [
    "PLANE",
    "CYLINDRICAL_SURFACE",
    "CONICAL_SURFACE",
    "TOROIDAL_SURFACE",
    "SPHERICAL_SURFACE",
    "B_SPLINE_SURFACE_WITH_KNOTS",
    "SURFACE_OF_LINEAR_EXTRUSION",
    "SURFACE_OF_REVOLUTION",
];

/// Replace one reference by a hostile entity of the same role (appended at the end of DATA):
/// trims with absurd parameters, reference cycles, B-splines with impossible sizes, degenerate
/// placements, self-nesting shells and faces, extreme units and transformations.
fn graft(b: &mut Vec<u8>, rng: &mut Rng) -> String {
    let t = tokens(b);
    let ty = types(b, &t);
    let kind = |id: u64| ty.get(&id).map(|s| s.as_str()).unwrap_or("");
    let is_curve = |n: &str| CURVE_TYPES.contains(&n) || n.contains("B_SPLINE_CURVE");
    let is_surface = |n: &str| SURFACE_TYPES.contains(&n) || n.contains("B_SPLINE_SURFACE");
    let of = |f: &dyn Fn(&str) -> bool| -> Vec<u64> {
        t.defs
            .iter()
            .map(|d| d.1)
            .filter(|id| f(kind(*id)))
            .collect()
    };
    let mut g = Graft {
        rng,
        next: t.defs.iter().map(|d| d.1).max().unwrap_or(0) + 1000,
        lines: Vec::new(),
        points: of(&|n| n == "CARTESIAN_POINT"),
        curves: of(&|n| is_curve(n)),
        placements: of(&|n| n == "AXIS2_PLACEMENT_3D"),
        directions: of(&|n| n == "DIRECTION"),
    };
    let targets: Vec<&(usize, usize, u64)> = t
        .refs
        .iter()
        .filter(|r| {
            let n = kind(r.2);
            is_curve(n)
                || is_surface(n)
                || n == "CARTESIAN_POINT"
                || n == "DIRECTION"
                || n == "AXIS2_PLACEMENT_3D"
                || n.ends_with("SHELL")
                || n == "ADVANCED_FACE"
                || n == "EDGE_CURVE"
                || n == "EDGE_LOOP"
                || n.contains("UNIT")
                || n == "ITEM_DEFINED_TRANSFORMATION"
                || n == "VECTOR"
        })
        .collect();
    if targets.is_empty() {
        return "graft: no target".into();
    }
    let &(s, e, old) = *g.rng.pick(&targets);
    let n = kind(old).to_string();
    let new = if is_curve(&n) {
        g.hostile_curve(Some(old), 0)
    } else if is_surface(&n) {
        g.hostile_surface(old)
    } else if n == "CARTESIAN_POINT" {
        g.points.clear();
        g.point()
    } else if n == "DIRECTION" {
        g.directions.clear();
        g.direction()
    } else if n == "AXIS2_PLACEMENT_3D" {
        g.placements.clear();
        g.placement()
    } else if n == "VECTOR" {
        let d = g.direction();
        let m = g.h();
        g.add(format!("VECTOR('',#{d},{m})"))
    } else if n.ends_with("SHELL") {
        let id = g.id();
        match g.rng.below(3) {
            0 => g.put(id, format!("ORIENTED_CLOSED_SHELL('',*,#{id},.F.)")),
            1 => g.put(id, format!("ORIENTED_CLOSED_SHELL('',*,#{old},.F.)")),
            _ => {
                let inner = g.add(format!("ORIENTED_CLOSED_SHELL('',*,#{id},.T.)"));
                g.put(id, format!("ORIENTED_CLOSED_SHELL('',*,#{inner},.T.)"))
            }
        }
    } else if n == "ADVANCED_FACE" {
        let id = g.id();
        match g.rng.below(3) {
            0 => g.put(id, format!("ORIENTED_FACE('',*,#{id},.F.)")),
            1 => g.put(id, format!("ORIENTED_FACE('',*,#{old},.F.)")),
            _ => {
                let sf = g.hostile_surface(old);
                let v = g.point();
                let vp = g.add(format!("VERTEX_POINT('',#{v})"));
                let vl = g.add(format!("VERTEX_LOOP('',#{vp})"));
                let fb = g.add(format!("FACE_BOUND('',#{vl},.T.)"));
                g.put(id, format!("ADVANCED_FACE('',(#{fb}),#{sf},.T.)"))
            }
        }
    } else if n == "EDGE_CURVE" {
        let p = g.point();
        let v = g.add(format!("VERTEX_POINT('',#{p})"));
        let c = g.curve(0);
        let sense = *g.rng.pick(&[".T.", ".F."]);
        g.add(format!("EDGE_CURVE('',#{v},#{v},#{c},{sense})"))
    } else if n == "EDGE_LOOP" {
        match g.rng.below(2) {
            0 => {
                let pts: Vec<String> = (0..3 + g.rng.below(3))
                    .map(|_| format!("#{}", g.point()))
                    .collect();
                g.add(format!("POLY_LOOP('',({}))", pts.join(",")))
            }
            _ => {
                let p = g.point();
                let v = g.add(format!("VERTEX_POINT('',#{p})"));
                g.add(format!("VERTEX_LOOP('',#{v})"))
            }
        }
    } else if n.contains("UNIT") {
        let prefix = *g.rng.pick(&[".EXA.", ".PICO.", ".FOO.", "$"]);
        match g.rng.below(3) {
            0 => g.add(format!(
                "( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT({prefix},.METRE.) )"
            )),
            1 => {
                let id = g.id();
                let h = g.h();
                let m = g.add(format!(
                    "LENGTH_MEASURE_WITH_UNIT(LENGTH_MEASURE({h}),#{id})"
                ));
                g.put(
                    id,
                    format!("( CONVERSION_BASED_UNIT('INCH',#{m}) LENGTH_UNIT() NAMED_UNIT(*) )"),
                )
            }
            _ => {
                let h = g.h();
                let base = g.add("( NAMED_UNIT(*) PLANE_ANGLE_UNIT() SI_UNIT($,.RADIAN.) )".into());
                let m = g.add(format!(
                    "PLANE_ANGLE_MEASURE_WITH_UNIT(PLANE_ANGLE_MEASURE({h}),#{base})"
                ));
                g.add(format!(
                    "( CONVERSION_BASED_UNIT('DEGREE',#{m}) NAMED_UNIT(*) PLANE_ANGLE_UNIT() )"
                ))
            }
        }
    } else {
        // ITEM_DEFINED_TRANSFORMATION -> a transformation operator with a hostile scale.
        let (d1, d2, p) = (g.direction(), g.direction(), g.point());
        let sc = *g.rng.pick(&["0.", "-1.", "1E300", "1E-300", "$", "2."]);
        g.add(format!(
            "CARTESIAN_TRANSFORMATION_OPERATOR_3D('','',#{d1},#{d2},#{p},{sc},#{d1})"
        ))
    };
    let lines = std::mem::take(&mut g.lines);
    splice(b, s, e, format!("#{new}").as_bytes());
    let end = b
        .windows(7)
        .rposition(|w| w == b"ENDSEC;")
        .unwrap_or(b.len());
    let text: String = lines.concat();
    splice(b, end, end, text.as_bytes());
    format!("graft #{old} ({n}) -> #{new}: {}", text.replace('\n', " "))
}

/// One mutation of `b`; returns its description.
fn mutate_once(b: &mut Vec<u8>, rng: &mut Rng) -> String {
    if b.is_empty() {
        b.extend_from_slice(b"ISO-10303-21;");
        return "refill".into();
    }
    let t = tokens(b);
    let lines = line_starts(b);
    let line_span = |k: usize| (lines[k], lines.get(k + 1).copied().unwrap_or(b.len()));
    match rng.below(22) {
        16..=21 => graft(b, rng),
        0 => {
            let p = rng.below(b.len());
            let v = match rng.below(3) {
                0 => b[p] ^ (1 << rng.below(8)),
                1 => *rng.pick(b"#()',;=.$*0123456789E-"),
                _ => rng.next_u64() as u8,
            };
            b[p] = v;
            format!("byte {p} -> {v:#04x}")
        }
        1 => {
            let k = rng.below(lines.len());
            let (s, e) = line_span(k);
            let cut = s + rng.below(e - s + 1);
            b.drain(cut..e);
            format!("cut line {} at byte {cut}", k + 1)
        }
        2 => {
            let k = rng.below(lines.len());
            let (s, e) = line_span(k);
            b.drain(s..e);
            format!("delete line {}", k + 1)
        }
        3 => {
            let k = rng.below(lines.len());
            let (s, e) = line_span(k);
            let l = b[s..e].to_vec();
            splice(b, s, s, &l);
            format!("duplicate line {}", k + 1)
        }
        4 => {
            let (k1, k2) = (rng.below(lines.len()), rng.below(lines.len()));
            let (a, c) = (k1.min(k2), k1.max(k2));
            let (s1, e1) = line_span(a);
            let (s2, e2) = line_span(c);
            if a == c {
                return "swap nothing".into();
            }
            let l1 = b[s1..e1].to_vec();
            let l2 = b[s2..e2].to_vec();
            splice(b, s2, e2, &l1);
            splice(b, s1, e1, &l2);
            format!("swap lines {} and {}", a + 1, c + 1)
        }
        5 | 6 => {
            // Renumber a reference: another entity, itself-ish, dangling or absurd.
            if t.refs.is_empty() || t.defs.is_empty() {
                return "no refs".into();
            }
            let &(s, e, old) = rng.pick(&t.refs);
            let new = match rng.below(5) {
                0 | 1 => rng.pick(&t.defs).1,
                // The entity that holds the reference, or the one before: cycles.
                2 => t
                    .defs
                    .iter()
                    .rev()
                    .find(|d| d.0 < s)
                    .map(|d| d.1 + rng.below(2) as u64)
                    .unwrap_or(1),
                3 => t.defs.iter().map(|d| d.1).max().unwrap_or(0) + 1 + rng.below(1000) as u64,
                _ => *rng.pick(&[0, u64::MAX, 4_294_967_296]),
            };
            splice(b, s, e, format!("#{new}").as_bytes());
            format!("ref #{old} at {s} -> #{new}")
        }
        7 | 8 => {
            if t.nums.is_empty() {
                return "no numbers".into();
            }
            let &(s, e) = rng.pick(&t.nums);
            let old = String::from_utf8_lossy(&b[s..e]).into_owned();
            let new = if rng.below(4) == 0 {
                // Negate or scale the number in place.
                match rng.below(3) {
                    0 => format!("-{old}"),
                    1 => format!("{old}E9"),
                    _ => format!("{}", rng.below(40)),
                }
            } else {
                rng.pick(&NUMBERS).to_string()
            };
            splice(b, s, e, new.as_bytes());
            format!("number {old} at {s} -> {new}")
        }
        9 => {
            if t.strings.is_empty() {
                return "no strings".into();
            }
            let &(s, e) = rng.pick(&t.strings);
            match rng.below(4) {
                3 => {
                    let esc: &[u8] = rng.pick::<&[u8]>(&[
                        &b"\\S\\\xc3\xa9"[..],
                        &b"\\X\\"[..],
                        &b"\\X4\\0001F600"[..],
                        &b"\\S\\"[..],
                    ]);
                    splice(b, s + 1, s + 1, esc);
                    format!("string at {s}: escape {:?}", String::from_utf8_lossy(esc))
                }
                0 => {
                    b.remove(e.saturating_sub(1).min(b.len() - 1));
                    format!("string at {s}: closing quote removed")
                }
                1 => {
                    splice(b, s + 1, s + 1, b"\\X2\\00");
                    format!("string at {s}: broken escape")
                }
                _ => {
                    splice(b, s + 1, s + 1, b"'");
                    format!("string at {s}: stray quote")
                }
            }
        }
        10 | 11 => {
            if t.names.is_empty() {
                return "no names".into();
            }
            let &(s, e) = rng.pick(&t.names);
            let old = String::from_utf8_lossy(&b[s..e]).into_owned();
            let new = match rng.below(3) {
                0 => rng.pick(&ENTITY_NAMES).to_string(),
                1 => {
                    let &(s2, e2) = rng.pick(&t.names);
                    String::from_utf8_lossy(&b[s2..e2]).into_owned()
                }
                _ => format!("{old}X"),
            };
            splice(b, s, e, new.as_bytes());
            format!("name {old} at {s} -> {new}")
        }
        12 | 13 => {
            // Truncate or empty a list: keep its first k elements.
            if t.lists.is_empty() {
                return "no lists".into();
            }
            let s = *rng.pick(&t.lists);
            let mut depth = 0;
            let mut commas = Vec::new();
            let mut end = None;
            for (i, &c) in b.iter().enumerate().skip(s) {
                match c {
                    b'(' => depth += 1,
                    b')' => {
                        depth -= 1;
                        if depth == 0 {
                            end = Some(i);
                            break;
                        }
                    }
                    b',' if depth == 1 => commas.push(i),
                    _ => {}
                }
            }
            let Some(end) = end else {
                return "unclosed list".into();
            };
            let cut = if commas.is_empty() || rng.below(3) == 0 {
                s + 1
            } else {
                *rng.pick(&commas)
            };
            b.drain(cut..end);
            format!("list at {s} truncated at {cut}")
        }
        14 => {
            let p = rng.below(b.len());
            let g = rng.pick(&GARBAGE);
            splice(b, p, p, g.as_bytes());
            format!("insert {g:?} at {p}")
        }
        _ => {
            let p = rng.below(b.len());
            b.truncate(p);
            format!("truncate at {p}")
        }
    }
}

fn mutate(src: &[u8], rng: &mut Rng) -> (String, String) {
    let mut b = src.to_vec();
    let n = 1 + rng.below(3);
    let mut what = Vec::new();
    for _ in 0..n {
        what.push(mutate_once(&mut b, rng));
    }
    (String::from_utf8_lossy(&b).into_owned(), what.join("; "))
}

fn env_usize(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

struct Done {
    index: usize,
    desc: String,
    ms: f64,
    run: Run,
}

#[test]
fn step_mutations_fail_cleanly() {
    install_quiet_hook();
    let count = env_usize(
        "STEP_MUTATIONS",
        if cfg!(debug_assertions) { 400 } else { 3000 },
    ) as usize;
    let seed = env_usize("STEP_MUTATION_SEED", 0x5eed_57e9);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/fixtures");
    let sources: Vec<(String, Vec<u8>)> = FIXTURES
        .iter()
        .map(|f| (f.to_string(), std::fs::read(dir.join(f)).expect("fixture")))
        .collect();

    // Mutations run in a worker; this thread is the watchdog.
    let (tx, rx) = mpsc::channel::<Result<Done, (usize, String, String)>>();
    let worker = std::thread::spawn(move || {
        let mut rng = Rng(seed | 1);
        for index in 0..count {
            let (fname, src) = &sources[index % sources.len()];
            let (text, desc) = mutate(src, &mut rng);
            let desc = format!("{fname}: {desc}");
            // Kept on disk while it runs: a crash that no test can catch (a stack overflow
            // aborts the process) leaves its input behind.
            let _ = std::fs::write(
                std::env::temp_dir().join("step_mutation_current.step"),
                format!("/* mutation {index}: {desc} */\n{text}"),
            );
            // Announce first, so a hang can be named and its input saved.
            if tx.send(Err((index, desc.clone(), text.clone()))).is_err() {
                return;
            }
            let t = Instant::now();
            let run = load_and_slice(&text, fname, 3);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            if tx
                .send(Ok(Done {
                    index,
                    desc,
                    ms,
                    run,
                }))
                .is_err()
            {
                return;
            }
        }
    });

    let limit = LIMIT;
    let save = |index: usize, text: &str| {
        let p = std::env::temp_dir().join(format!("step_mutation_{index}.step"));
        let _ = std::fs::write(&p, text);
        p
    };
    let mut current: Option<(usize, String, String)> = None;
    let (mut loaded, mut sliced_layers, mut max_ms, mut total_ms) =
        (0usize, 0usize, 0.0f64, 0.0f64);
    let mut slowest = String::new();
    let mut slow: Vec<(f64, usize, String)> = Vec::new();
    let mut kinds: BTreeMap<Outcome, usize> = BTreeMap::new();
    // Loaded without error but no contour at any probed layer, per fixture (where silent loss
    // would hide).
    let mut empty_by_file: BTreeMap<String, usize> = BTreeMap::new();
    let mut empty_cases: Vec<String> = Vec::new();
    let mut problems: Vec<String> = Vec::new();
    let mut internal = 0usize;
    let mut done = 0usize;
    let started = Instant::now();
    loop {
        match rx.recv_timeout(limit) {
            Ok(Err(start)) => current = Some(start),
            Ok(Ok(d)) => {
                done += 1;
                let text = current.take().map(|c| c.2).unwrap_or_default();
                total_ms += d.ms;
                slow.push((d.ms, d.index, d.desc.clone()));
                if d.ms > 500.0 {
                    save(d.index, &text);
                }
                if d.ms > max_ms {
                    max_ms = d.ms;
                    slowest = d.desc.clone();
                }
                sliced_layers += d.run.layers;
                if !matches!(d.run.outcome, Outcome::LoadError(_)) {
                    loaded += 1;
                }
                *kinds.entry(d.run.outcome.clone()).or_default() += 1;
                if d.run.outcome == Outcome::Empty {
                    let f = d.desc.split(':').next().unwrap_or("").to_string();
                    if !KNOWN_EMPTY.contains(&f.as_str()) {
                        let p = save(d.index, &text);
                        empty_cases.push(format!(
                            "mutation {} ({}) [{}]",
                            d.index,
                            d.desc,
                            p.display()
                        ));
                    }
                    *empty_by_file.entry(f).or_default() += 1;
                }
                if d.run.internal_panics > 0 || !d.run.internal_failures.is_empty() {
                    internal += 1;
                }
                let bad = step_support::problems(&d.run, d.ms);
                if !bad.is_empty() {
                    let p = save(d.index, &text);
                    problems.push(format!(
                        "mutation {} ({}) [{}]: {}",
                        d.index,
                        d.desc,
                        p.display(),
                        bad.join(" | ")
                    ));
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
            Err(mpsc::RecvTimeoutError::Timeout) => {
                let (i, desc, text) = current.clone().unwrap_or_default();
                let p = save(i, &text);
                panic!(
                    "mutation {i} ({desc}) still running after {limit:?} (hang?); input saved to {}",
                    p.display()
                );
            }
        }
    }
    worker.join().expect("worker");
    assert_eq!(done, count);

    let msgs = PANIC_MSGS.lock().map(|v| v.clone()).unwrap_or_default();
    eprintln!(
        "step mutations: {count} (seed {seed:#x}), loaded {loaded}, layers sliced {sliced_layers}, internal failures {internal}, max {max_ms:.1} ms ({slowest}), mean {:.2} ms, wall {:.1} s",
        total_ms / count as f64,
        started.elapsed().as_secs_f64()
    );
    let mut by_count: Vec<_> = kinds.iter().collect();
    by_count.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
    for (k, n) in &by_count {
        eprintln!("  {n:5}  {k:?}");
    }
    eprintln!("  loaded but empty at every probed layer, by fixture: {empty_by_file:?}");
    for c in empty_cases.iter().take(5) {
        eprintln!("    empty: {}", c.chars().take(300).collect::<String>());
    }
    slow.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (ms, i, d) in slow.iter().take(5) {
        eprintln!(
            "  slow: {ms:.0} ms mutation {i}: {}",
            d.chars().take(300).collect::<String>()
        );
    }
    let over = |t: f64| slow.iter().filter(|s| s.0 > t).count();
    eprintln!(
        "  mutations over 100 ms: {}, over 1 s: {}",
        over(100.0),
        over(1000.0)
    );
    for m in msgs.iter().take(10) {
        eprintln!("  panic raised: {m}");
    }
    for p in problems.iter().take(40) {
        eprintln!("PROBLEM {p}");
    }
    assert!(
        problems.is_empty(),
        "{} of {count} mutations misbehaved (first: {})",
        problems.len(),
        problems[0]
    );
}

#[test]
fn unmutated_fixtures_load_and_slice() {
    install_quiet_hook();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/fixtures");
    for f in FIXTURES {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        let t = Instant::now();
        let run = load_and_slice(&text, f, 3);
        eprintln!(
            "{f}: {:?} {} layers, {} contours, {:.1} ms, vague {:?}",
            run.outcome,
            run.layers,
            run.contours,
            t.elapsed().as_secs_f64() * 1e3,
            run.vague
        );
        if KNOWN_EMPTY.contains(&f) {
            assert_eq!(run.outcome, Outcome::Empty, "{f}");
            eprintln!("  {f}: known slicer gap, sections are empty");
        } else {
            assert_eq!(run.outcome, Outcome::Sliced, "{f}");
            assert!(run.contours >= 3, "{f}: {run:?}");
        }
        assert!(
            run.vague.is_empty() && run.internal_panics == 0 && run.escaped.is_none(),
            "{f}: {run:?}"
        );
    }
}

/// `STEP_REPLAY=file cargo test --release --test step_mutation replay -- --ignored --nocapture`:
/// one saved input, with the library's panics printed.
#[test]
#[ignore]
fn replay() {
    let path = std::env::var("STEP_REPLAY").expect("STEP_REPLAY=file");
    let text = String::from_utf8_lossy(&std::fs::read(&path).unwrap()).into_owned();
    let t = Instant::now();
    match nurbslice::step::load_str(&text, &path) {
        Err(e) => eprintln!("load error: {e}"),
        Ok(m) => {
            eprintln!(
                "loaded: {} parts, {} instances, warnings {:?}",
                m.parts.len(),
                m.instances.len(),
                m.warnings
            );
            eprintln!("load {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
            let s = nurbslice::slice::Slicer::new(&m);
            let (lo, hi) = s.z_range();
            eprintln!(
                "z range {lo} .. {hi}, prepared at {:.1} ms",
                t.elapsed().as_secs_f64() * 1e3
            );
            for k in 0..3 {
                let z = lo + (hi - lo) * (k as f64 + 0.37) / 3.0;
                match s.section(z, &Default::default()) {
                    Ok(c) => eprintln!(
                        "z {z}: {} contours at {:.1} ms",
                        c.iter().map(|s| s.contours.len()).sum::<usize>(),
                        t.elapsed().as_secs_f64() * 1e3
                    ),
                    Err(e) => eprintln!("z {z}: {e}"),
                }
            }
        }
    }
    eprintln!("{:.1} ms", t.elapsed().as_secs_f64() * 1e3);
    // As the mutation worker runs it: on a spawned thread, quiet hook.
    install_quiet_hook();
    let r = std::thread::spawn(move || load_and_slice(&text, "replay", 3))
        .join()
        .unwrap();
    eprintln!("worker: {r:?}");
}
