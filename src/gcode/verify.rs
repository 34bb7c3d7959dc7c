//! The G-code verifier: the program's outer walls against the exact sections of the model.
//!
//! The reference is a closure (the CLI's: the kernel sections at each plane, nested and united
//! by [`crate::slice::material`] with the merge gap from the file's settings dump, the rule the
//! slicer used; nothing of the G-code's own geometry goes into it).
//!
//! Per layer (from `;LAYER_CHANGE` / `;LAYER:` marks; the slicing plane is `;Z:` minus the
//! placement's dz minus half of `;HEIGHT:`, i.e. mid-layer):
//! - **outer wall deviation**: every `WALL-OUTER` extrusion move is sampled (at most
//!   [`VerifyOptions::sample_step`] apart, at least 8 samples, ends included) and each sample p
//!   scores |dist(p, section) - w/2|, w from `;WIDTH:`; the layer reports the largest, in um;
//! - **extrusion per mm** of every extrusion move against the nominal `bead_area(w, h) /
//!   filament_area` ([`super::flow`]) as a ratio; inside a G5 the local ratio E / |B'(t)|, since
//!   Marlin feeds E linearly in t;
//! - **G5 parameter-speed ratio** max |B'| / min |B'|;
//! - **wall coverage**: the section is sampled (at most [`VerifyOptions::cover_step`] apart);
//!   where a disk of radius w/2 + w/8 fits in the material touching the section at p, the outer
//!   wall's centre line must pass within w/4 of p + n w/2 (n the inward normal), the point the
//!   exact wall runs through. The length of section without it is the layer's `uncovered_mm`;
//!   more than w of it is a broken limit (a wall lost whole: a hole printed without its wall
//!   is at the right distance wherever it is printed, and only this finds it);
//! - with a [`Firmware`], the **executed deviation**: the same score on the chords Marlin
//!   actually runs (arc segmentation, G5 flattening, [`super::marlin`]).
//!
//! And for the whole file the longest line as a host sends it (N and checksum added). Every
//! broken limit is a [`Violation`]; [`VerifyReport::ok`] is false if there is any.
//!
//! Layers are checked in parallel (rayon), each with its own reference section; the report
//! lists them, and their violations, in file order.

use super::flow;
use super::g5;
use super::marlin;
use super::program::{Feature, MoveKind, Program};
use crate::geom2d::{BBox, Point, Region, Segment, Vec2};
use serde::Serialize;

/// Firmware whose execution is modelled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Firmware {
    /// Marlin 2.1 defaults (with the G5 feed-rate defect).
    Marlin,
}

/// Limits and knobs.
#[derive(Clone, Debug, PartialEq)]
pub struct VerifyOptions {
    /// Largest outer-wall deviation, mm.
    pub max_wall_deviation: f64,
    /// Largest |flow ratio - 1| outside G5.
    pub flow_tolerance: f64,
    /// Largest |local flow ratio - 1| inside G5.
    pub flow_tolerance_g5: f64,
    pub max_g5_speed_ratio: f64,
    /// Longest line with N and checksum.
    pub max_sent_line: usize,
    pub firmware: Option<Firmware>,
    /// Limit on the executed deviation (None: report only).
    pub max_firmware_deviation: Option<f64>,
    /// None: from the program's settings dump, else 1.75.
    pub filament_diameter: Option<f64>,
    /// Width when the file has no `;WIDTH:`.
    pub line_width: Option<f64>,
    /// Height when the file has no `;HEIGHT:` nor a `;Layer height:` header.
    pub layer_height: Option<f64>,
    /// Largest distance between wall samples, mm.
    pub sample_step: f64,
    /// Moves shorter than this (mm) are not scored for flow.
    pub flow_min_length: f64,
    /// Largest distance between section samples of the coverage check, mm.
    pub cover_step: f64,
}

impl Default for VerifyOptions {
    fn default() -> VerifyOptions {
        VerifyOptions {
            max_wall_deviation: crate::DEFAULT_TOLERANCE,
            flow_tolerance: 0.01,
            flow_tolerance_g5: 0.05,
            max_g5_speed_ratio: 1.05,
            max_sent_line: super::format::MAX_SENT_LINE,
            firmware: None,
            max_firmware_deviation: None,
            filament_diameter: None,
            line_width: None,
            layer_height: None,
            sample_step: 0.02,
            flow_min_length: 0.01,
            cover_step: 0.1,
        }
    }
}

impl VerifyOptions {
    /// Defaults for `p`: the `lines` dialect is held to its `;TOLERANCE:`, the others to 1 um.
    pub fn for_program(p: &Program) -> VerifyOptions {
        let mut o = VerifyOptions::default();
        let tol = p
            .header_value("TOLERANCE")
            .and_then(|t| t.parse::<f64>().ok())
            .filter(|t| t.is_finite() && *t > 0.0);
        if p.header_value("DIALECT") == Some("lines")
            && let Some(t) = tol
        {
            o.max_wall_deviation = t;
        }
        o
    }
}

/// Numbers for one layer.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LayerReport {
    pub index: i64,
    /// Nozzle height, machine coordinates.
    pub z: f64,
    /// Model height of the slicing plane.
    pub slice_z: f64,
    pub height: f64,
    /// Contours of the exact section.
    pub contours: usize,
    pub outer_moves: usize,
    pub samples: usize,
    pub wall_deviation_um: Option<f64>,
    /// Line of the worst sample.
    pub wall_deviation_line: usize,
    pub flow_min: Option<f64>,
    pub flow_max: Option<f64>,
    pub g5: usize,
    pub g5_ratio_max: Option<f64>,
    pub firmware_deviation_um: Option<f64>,
    /// Length of section (mm) where the exact outer wall exists and none was printed.
    pub uncovered_mm: f64,
}

/// A broken limit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Violation {
    pub line: usize,
    pub layer: Option<i64>,
    pub what: String,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct VerifyReport {
    pub layers: Vec<LayerReport>,
    /// The first [`MAX_VIOLATIONS`] violations.
    pub violations: Vec<Violation>,
    pub violation_count: usize,
    pub max_sent_line: usize,
    pub max_sent_line_at: usize,
    pub wall_deviation_um: Option<f64>,
    pub firmware_deviation_um: Option<f64>,
    pub flow_min: Option<f64>,
    pub flow_max: Option<f64>,
    pub g5_ratio_max: Option<f64>,
    /// Largest `uncovered_mm` of a layer.
    pub uncovered_mm: f64,
    /// Things the verifier could not check (no width, no placement, ...).
    pub notes: Vec<String>,
}

/// Violations kept in the report (all are counted).
pub const MAX_VIOLATIONS: usize = 200;

impl VerifyReport {
    pub fn ok(&self) -> bool {
        self.violation_count == 0
    }
    fn violate(&mut self, line: usize, layer: Option<i64>, what: String) {
        self.violation_count += 1;
        if self.violations.len() < MAX_VIOLATIONS {
            self.violations.push(Violation { line, layer, what });
        }
    }
}

fn opt_max(a: Option<f64>, b: f64) -> Option<f64> {
    Some(a.map_or(b, |x| x.max(b)))
}
fn opt_min(a: Option<f64>, b: f64) -> Option<f64> {
    Some(a.map_or(b, |x| x.min(b)))
}

impl std::fmt::Display for VerifyReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let o = |v: Option<f64>, k: f64, d: usize| {
            v.map_or("-".to_string(), |x| format!("{:.*}", d, x * k))
        };
        writeln!(
            f,
            "{:>6} {:>9} {:>9} {:>5} {:>8} {:>10} {:>8} {:>8} {:>6} {:>8} {:>8}",
            "layer",
            "z",
            "slice_z",
            "loops",
            "samples",
            "wall_um",
            "flow_min",
            "flow_max",
            "g5",
            "fw_um",
            "uncov_mm"
        )?;
        for l in &self.layers {
            writeln!(
                f,
                "{:>6} {:>9.4} {:>9.4} {:>5} {:>8} {:>10} {:>8} {:>8} {:>6} {:>8} {:>8.3}",
                l.index,
                l.z,
                l.slice_z,
                l.contours,
                l.samples,
                o(l.wall_deviation_um, 1.0, 3),
                o(l.flow_min, 1.0, 4),
                o(l.flow_max, 1.0, 4),
                l.g5,
                o(l.firmware_deviation_um, 1.0, 1),
                l.uncovered_mm,
            )?;
        }
        writeln!(
            f,
            "outer wall deviation max {} um; executed (firmware) {} um; flow {}..{} of nominal; \
             G5 speed ratio max {}; section without its wall max {:.3} mm; longest sent line {} \
             (line {})",
            o(self.wall_deviation_um, 1.0, 3),
            o(self.firmware_deviation_um, 1.0, 1),
            o(self.flow_min, 1.0, 4),
            o(self.flow_max, 1.0, 4),
            o(self.g5_ratio_max, 1.0, 4),
            self.uncovered_mm,
            self.max_sent_line,
            self.max_sent_line_at
        )?;
        for n in &self.notes {
            writeln!(f, "note: {n}")?;
        }
        for v in &self.violations {
            match v.layer {
                Some(l) => writeln!(f, "FAIL line {} (layer {}): {}", v.line, l, v.what)?,
                None => writeln!(f, "FAIL line {}: {}", v.line, v.what)?,
            }
        }
        if self.violation_count > self.violations.len() {
            writeln!(
                f,
                "... and {} more violations",
                self.violation_count - self.violations.len()
            )?;
        }
        writeln!(
            f,
            "{}",
            if self.ok() {
                "verify: all limits held".to_string()
            } else {
                format!("verify: {} limit(s) broken", self.violation_count)
            }
        )
    }
}

/// Segments of a section in a uniform grid, for nearest-distance queries.
struct SegIndex {
    segs: Vec<(Segment, BBox)>,
    bb: BBox,
    cell: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Vec<u32>>,
}

impl SegIndex {
    fn new(segs: Vec<Segment>) -> SegIndex {
        let segs: Vec<(Segment, BBox)> = segs.into_iter().map(|s| (s, s.bbox())).collect();
        let bb = segs
            .iter()
            .fold(BBox::EMPTY, |b, (_, sb)| b.union(sb))
            .inflate(1e-6);
        let n = segs.len().max(1) as f64;
        let ext = bb.width().max(bb.height()).max(1e-3);
        let cell = (ext / (2.0 * n.sqrt())).max(ext / 1024.0).max(1e-4);
        let nx = ((bb.width() / cell).ceil() as usize).clamp(1, 2048);
        let ny = ((bb.height() / cell).ceil() as usize).clamp(1, 2048);
        let mut cells = vec![Vec::new(); nx * ny];
        for (i, (_, b)) in segs.iter().enumerate() {
            let (x0, y0) = Self::cell_of(bb, cell, nx, ny, b.min);
            let (x1, y1) = Self::cell_of(bb, cell, nx, ny, b.max);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    cells[y * nx + x].push(i as u32);
                }
            }
        }
        SegIndex {
            segs,
            bb,
            cell,
            nx,
            ny,
            cells,
        }
    }

    fn cell_of(bb: BBox, cell: f64, nx: usize, ny: usize, p: Point) -> (usize, usize) {
        let x = ((p.x - bb.min.x) / cell).floor();
        let y = ((p.y - bb.min.y) / cell).floor();
        (
            (x.max(0.0) as usize).min(nx - 1),
            (y.max(0.0) as usize).min(ny - 1),
        )
    }

    fn bbox_dist(b: &BBox, p: Point) -> f64 {
        let dx = (b.min.x - p.x).max(0.0).max(p.x - b.max.x);
        let dy = (b.min.y - p.y).max(0.0).max(p.y - b.max.y);
        dx.hypot(dy)
    }

    fn distance(&self, p: Point) -> f64 {
        if self.segs.is_empty() {
            return f64::INFINITY;
        }
        let outside = Self::bbox_dist(&self.bb, p);
        if outside > 2.0 * self.cell {
            return self
                .segs
                .iter()
                .map(|(s, _)| s.distance(p))
                .fold(f64::INFINITY, f64::min);
        }
        let (cx, cy) = Self::cell_of(self.bb, self.cell, self.nx, self.ny, p);
        let mut best = f64::INFINITY;
        let max_ring = self.nx.max(self.ny);
        for r in 0..=max_ring {
            let x0 = cx.saturating_sub(r);
            let x1 = (cx + r).min(self.nx - 1);
            let y0 = cy.saturating_sub(r);
            let y1 = (cy + r).min(self.ny - 1);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    if x.abs_diff(cx).max(y.abs_diff(cy)) != r {
                        continue;
                    }
                    for &i in &self.cells[y * self.nx + x] {
                        let (s, b) = &self.segs[i as usize];
                        if Self::bbox_dist(b, p) < best {
                            best = best.min(s.distance(p));
                        }
                    }
                }
            }
            // Cells beyond ring r are at least r cells from p's projection on the grid, and
            // projecting onto the (convex) grid never lengthens a distance.
            if best <= (r as f64) * self.cell {
                break;
            }
        }
        best
    }
}

/// Largest |dist(p, section) - w/2| along a curve `at(t)`, t in [0, 1], of length `len`, and
/// the number of samples taken. Samples are at most `sample_step` apart (at least 8, ends
/// included) while the deviation is under 10x the limit; beyond that, since the deviation
/// changes by at most 1 mm per mm along the curve, the sampler strides by a quarter of it: a
/// move far off the section is reported as far off, quickly. At most 200 000 samples.
fn sample_deviation(
    at: &dyn Fn(f64) -> Point,
    len: f64,
    idx: &SegIndex,
    w: f64,
    opts: &VerifyOptions,
) -> (f64, usize) {
    let base = (opts.sample_step).min(len / 8.0).max(1e-9);
    let mut t = 0.0;
    let mut worst = 0.0f64;
    let mut n = 0;
    loop {
        let dev = (idx.distance(at(t)) - 0.5 * w).abs();
        worst = worst.max(dev);
        n += 1;
        if t >= 1.0 || n >= 200_000 {
            break;
        }
        let h = if dev > 10.0 * opts.max_wall_deviation {
            base.max(0.25 * dev)
        } else {
            base
        };
        t = if len > 0.0 {
            (t + h / len).min(1.0)
        } else {
            1.0
        };
    }
    (worst, n)
}

/// Check `program` against the exact sections `reference(model_z)`.
pub fn verify(
    program: &Program,
    reference: &(dyn Fn(f64) -> Vec<Region> + Sync),
    opts: &VerifyOptions,
) -> VerifyReport {
    use rayon::prelude::*;
    let mut rep = VerifyReport {
        max_sent_line: program.max_sent_line.0,
        max_sent_line_at: program.max_sent_line.1,
        ..Default::default()
    };
    if program.max_sent_line.0 > opts.max_sent_line {
        rep.violate(
            program.max_sent_line.1,
            None,
            format!(
                "line is {} characters with N and checksum (limit {})",
                program.max_sent_line.0, opts.max_sent_line
            ),
        );
    }
    let placement = program.placement.unwrap_or_else(|| {
        rep.notes
            .push("no ;PLACEMENT: header: model and machine coordinates taken as equal".into());
        [0.0; 3]
    });
    let fil = opts
        .filament_diameter
        .or_else(|| {
            program
                .setting("filament_diameter")
                .and_then(|v| v.trim().parse::<f64>().ok())
        })
        .filter(|v| v.is_finite() && *v > 0.0)
        .unwrap_or(1.75);
    let header_h = program
        .header_value("Layer height")
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|h| h.is_finite() && *h > 0.0);
    // Each layer's height follows from the one before: the planes are found in order, and
    // the layers are checked in parallel.
    let mut prev_z: Option<f64> = None;
    let mut planes = Vec::new();
    for (li, layer) in program.layers.iter().enumerate() {
        let moves = program.layer_moves(li);
        let ext_z = moves
            .iter()
            .filter(|m| m.is_extrusion())
            .map(|m| m.to[2])
            .fold(f64::NEG_INFINITY, f64::max);
        let z = layer.z.or(ext_z.is_finite().then_some(ext_z));
        let Some(z) = z else {
            continue; // nothing printed
        };
        let height = layer
            .height
            .or(prev_z.map(|p| z - p).filter(|h| *h > 0.0))
            .or(header_h)
            .or(opts.layer_height);
        prev_z = Some(z);
        let Some(h) = height else {
            rep.notes
                .push(format!("layer {}: no height known", layer.index));
            continue;
        };
        planes.push((li, z, h));
    }
    // The coverage check needs a wall width on layers that printed no outer wall.
    let wall_width = program
        .moves
        .iter()
        .find(|m| m.is_extrusion() && m.feature == Feature::WallOuter)
        .and_then(|m| m.width.or(opts.line_width));
    let frame = Frame {
        placement,
        fil,
        wall_width,
    };
    let checked: Vec<LayerCheck> = planes
        .par_iter()
        .map(|&(li, z, h)| check_layer(program, li, z, h, &frame, reference, opts))
        .collect();
    let mut no_width = false;
    for c in checked {
        for v in c.violations {
            rep.violate(v.line, v.layer, v.what);
        }
        no_width |= c.no_width;
        let lr = c.report;
        if let Some(x) = lr.wall_deviation_um {
            rep.wall_deviation_um = opt_max(rep.wall_deviation_um, x);
        }
        if let Some(x) = lr.firmware_deviation_um {
            rep.firmware_deviation_um = opt_max(rep.firmware_deviation_um, x);
        }
        if let Some(x) = lr.flow_min {
            rep.flow_min = opt_min(rep.flow_min, x);
        }
        if let Some(x) = lr.flow_max {
            rep.flow_max = opt_max(rep.flow_max, x);
        }
        if let Some(x) = lr.g5_ratio_max {
            rep.g5_ratio_max = opt_max(rep.g5_ratio_max, x);
        }
        rep.uncovered_mm = rep.uncovered_mm.max(lr.uncovered_mm);
        rep.layers.push(lr);
    }
    if no_width {
        rep.notes.push(
            "some extrusion moves have no ;WIDTH: (pass a line width): flow and walls unchecked there"
                .into(),
        );
    }
    if program.layers.is_empty() {
        rep.notes
            .push("no layer comments (;LAYER_CHANGE or ;LAYER:n): nothing checked".into());
    }
    rep
}

/// Where the program lies on the model, its filament, and its outer walls' width (None: the
/// program prints no outer wall, and coverage is not checked).
struct Frame {
    placement: [f64; 3],
    fil: f64,
    wall_width: Option<f64>,
}

/// One layer's numbers, its broken limits, and whether some extrusion had no width.
struct LayerCheck {
    report: LayerReport,
    violations: Vec<Violation>,
    no_width: bool,
}

fn violate(v: &mut Vec<Violation>, line: usize, layer: Option<i64>, what: String) {
    v.push(Violation { line, layer, what });
}

/// Check layer `li` of `program`, printed at nozzle height `z`, `h` tall.
fn check_layer(
    program: &Program,
    li: usize,
    z: f64,
    h: f64,
    frame: &Frame,
    reference: &(dyn Fn(f64) -> Vec<Region> + Sync),
    opts: &VerifyOptions,
) -> LayerCheck {
    let layer = &program.layers[li];
    let moves = program.layer_moves(li);
    let d = Vec2::new(frame.placement[0], frame.placement[1]);
    let fil = frame.fil;
    let mut blocks = Vec::new();
    let mut violations = Vec::new();
    let mut no_width = false;
    let slice_z = z - frame.placement[2] - 0.5 * h;
    let mut lr = LayerReport {
        index: layer.index,
        z,
        slice_z,
        height: h,
        ..Default::default()
    };
    let has_walls = moves
        .iter()
        .any(|m| m.is_extrusion() && m.feature == Feature::WallOuter);
    // A layer without outer walls is still checked for coverage where the program has them.
    let mut regions = Vec::new();
    let index = if has_walls || frame.wall_width.is_some() {
        regions = reference(slice_z);
        let segs: Vec<Segment> = regions
            .iter()
            .flat_map(|r| r.contours())
            .flat_map(|c| c.segments.iter().map(|s| s.translated(d)))
            .collect();
        lr.contours = regions.iter().map(|r| 1 + r.holes.len()).sum();
        if segs.is_empty() && !has_walls {
            None
        } else if segs.is_empty() {
            violate(
                &mut violations,
                layer.line,
                Some(layer.index),
                format!("outer walls printed where the model has no section (z {slice_z:.4})"),
            );
            None
        } else {
            Some(SegIndex::new(segs))
        }
    } else {
        None
    };
    let li_opt = Some(layer.index);
    let mut wall_paths = Vec::new();
    let mut wall_width: Option<f64> = None;
    for (mi, m) in moves.iter().enumerate() {
        let Some(path) = m.path else { continue };
        if m.kind == MoveKind::Bezier
            && let Segment::Cubic(c) = path
        {
            lr.g5 += 1;
            let r = g5::speed_ratio(&c, 0.0, 1.0);
            lr.g5_ratio_max = opt_max(lr.g5_ratio_max, r);
            if r > opts.max_g5_speed_ratio {
                violate(
                    &mut violations,
                    m.line,
                    li_opt,
                    format!(
                        "G5 parameter speed varies {r:.4}x (limit {})",
                        opts.max_g5_speed_ratio
                    ),
                );
            }
        }
        if !m.is_extrusion() {
            continue;
        }
        let width = m.width.or(opts.line_width);
        let Some(w) = width else {
            no_width = true;
            continue;
        };
        // Flow.
        let len = path.length();
        let nominal = flow::e_per_mm(w, h, fil);
        if len >= opts.flow_min_length && nominal > 0.0 {
            let (lo, hi, tol) = match path {
                Segment::Cubic(c) if m.kind == MoveKind::Bezier => {
                    let (slo, shi) = g5::speed_range(&c, 0.0, 1.0);
                    (
                        m.e / shi.max(1e-300) / nominal,
                        m.e / slo.max(1e-300) / nominal,
                        opts.flow_tolerance_g5,
                    )
                }
                _ => {
                    let r = m.e / len / nominal;
                    (r, r, opts.flow_tolerance)
                }
            };
            lr.flow_min = opt_min(lr.flow_min, lo);
            lr.flow_max = opt_max(lr.flow_max, hi);
            if lo < 1.0 - tol || hi > 1.0 + tol {
                violate(
                    &mut violations,
                    m.line,
                    li_opt,
                    format!(
                        "extrusion {lo:.4}..{hi:.4} of nominal (limit +-{:.1} %)",
                        tol * 100.0
                    ),
                );
            }
        }
        // Outer wall.
        if m.feature != Feature::WallOuter {
            continue;
        }
        wall_paths.push(path);
        wall_width = opt_max(wall_width, w);
        let Some(idx) = &index else { continue };
        lr.outer_moves += 1;
        let (dev, n) = sample_deviation(&|t| path.eval(t), len, idx, w, opts);
        let worst = (dev, m.line);
        lr.samples += n;
        if lr.wall_deviation_um.is_none_or(|x| worst.0 * 1000.0 > x) {
            lr.wall_deviation_um = Some(worst.0 * 1000.0);
            lr.wall_deviation_line = worst.1;
        }
        if worst.0 > opts.max_wall_deviation {
            violate(
                &mut violations,
                m.line,
                li_opt,
                format!(
                    "outer wall {:.3} um from the exact contour offset (limit {:.3} um)",
                    worst.0 * 1000.0,
                    opts.max_wall_deviation * 1000.0
                ),
            );
        }
        // What the firmware runs.
        if opts.firmware == Some(Firmware::Marlin) {
            blocks.clear();
            marlin::expand(m, mi, true, &mut blocks);
            let mut fw = 0.0f64;
            for b in &blocks {
                let a = Point::new(b.from[0], b.from[1]);
                let c = Point::new(b.to[0], b.to[1]);
                let l = (c - a).hypot();
                let (d, _) = sample_deviation(&|t| a.lerp(c, t), l, idx, w, opts);
                fw = fw.max(d);
            }
            lr.firmware_deviation_um = opt_max(lr.firmware_deviation_um, fw * 1000.0);
            if let Some(lim) = opts.max_firmware_deviation
                && fw > lim
            {
                violate(
                    &mut violations,
                    m.line,
                    li_opt,
                    format!(
                        "executed outer wall {:.1} um from the contour offset (limit {:.1} um)",
                        fw * 1000.0,
                        lim * 1000.0
                    ),
                );
            }
        }
    }
    // Coverage.
    if let (Some(idx), Some(w)) = (&index, wall_width.or(frame.wall_width)) {
        let walls = SegIndex::new(wall_paths);
        let (len, at) = uncovered(&regions, d, idx, &walls, w, opts.cover_step);
        lr.uncovered_mm = len;
        if len > w
            && let Some(p) = at
        {
            violate(
                &mut violations,
                layer.line,
                li_opt,
                format!(
                    "{len:.3} mm of the section has no outer wall where its exact wall runs \
                     (first at X{:.3} Y{:.3})",
                    p.x, p.y
                ),
            );
        }
    }
    LayerCheck {
        report: lr,
        violations,
        no_width,
    }
}

/// Slack (mm) on the disk that must fit for the coverage check to apply at a point.
const COVER_EPS: f64 = 1e-4;

/// The length (mm) of the section `regions` (shifted by `d` to machine coordinates, indexed in
/// `section`) where the exact outer wall of width `w` exists and `walls` does not pass near it,
/// and the first such point. Sampled at most `step` apart. At a sample p with inward unit normal
/// n, the wall exists if a disk of radius w/2 + w/8 fits in the material touching p (its centre
/// p + (w/2 + w/8) n at least that far from the section; strips under 1.25 w, where the wall
/// may collapse, are not checked); then p + n w/2 lies on the exact wall, and the printed one
/// must pass within w/4 of it (its accuracy is the deviation check's: this finds walls lost).
fn uncovered(
    regions: &[Region],
    d: Vec2,
    section: &SegIndex,
    walls: &SegIndex,
    w: f64,
    step: f64,
) -> (f64, Option<Point>) {
    let inner = 0.5 * w + 0.125 * w;
    let mut len = 0.0;
    let mut first = None;
    for r in regions {
        for (ci, c) in r.contours().enumerate() {
            // The material is left of a counter-clockwise outer and of a clockwise hole.
            let side = if c.is_ccw() == (ci == 0) { 1.0 } else { -1.0 };
            for s in &c.segments {
                let l = s.length();
                if l.is_nan() || l <= 0.0 {
                    continue;
                }
                let n = (l / step).ceil().clamp(1.0, 1e6) as usize;
                for k in 0..n {
                    let t = (k as f64 + 0.5) / n as f64;
                    let p = s.eval(t) + d;
                    let tg = s.tangent(t);
                    let normal = Vec2::new(-tg.y, tg.x) * side;
                    // (NaN, a segment without a tangent, is no room either.)
                    let room = section.distance(p + normal * inner);
                    if room.is_nan() || room < inner - COVER_EPS {
                        continue;
                    }
                    if walls.distance(p + normal * (0.5 * w)) > 0.25 * w {
                        len += l / n as f64;
                        first.get_or_insert(p);
                    }
                }
            }
        }
    }
    (len, first)
}
