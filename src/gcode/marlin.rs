//! What Marlin 2.1 executes: moves broken into planner blocks.
//!
//! Re-implemented from reading Marlin's source (GPL; no code copied), in single precision as the
//! firmware computes:
//! - **G2/G3** (gcode/motion/G2_G3.cpp, `plan_arc`): start and end within 1e-6 = full circle with at
//!   least [`MIN_CIRCLE_SEGMENTS`] pieces; otherwise the angle from atan2, turned the requested
//!   way, with at least ceil(72 x angle / 360 deg) pieces. Pieces: floor(length /
//!   [`MAX_ARC_SEGMENT_MM`]) or that minimum, whichever is more; if a piece then exceeds 1 mm,
//!   ceil(length / 1 mm); if under [`MIN_ARC_SEGMENT_MM`], floor(length / 0.1 mm) (at least 1).
//!   Points come from rotating the radius vector with the small-angle matrix
//!   (sin ~ t - t^3/6, cos ~ 1 - t^2/2), recomputed exactly every [`N_ARC_CORRECTION`] pieces; the
//!   last piece goes to the written X Y. E and Z are shared equally among the pieces.
//! - **G5** (module/planner_bezier.cpp, `cubic_b_spline`): t runs from 0 to 1; each step starts
//!   at the previous one (first [`BEZIER_MAX_STEP`]), is halved while the curve's midpoint is more
//!   than [`BEZIER_SIGMA`] (L1 norm) from the chord's midpoint and the step is at least
//!   [`BEZIER_MIN_STEP`], otherwise doubled while the doubled step stays acceptable, at most
//!   [`BEZIER_MAX_STEP`] before doubling, and never past t = 1. E and Z are linear in t. Each
//!   chord is given to the planner with `millimeters = dt` (the feed-rate defect, see
//!   [`super::g5`]) unless the model says the firmware is free of it.
//!
//! Not modelled: MIN_STEPS_PER_SEGMENT merging and step quantisation (1/80 mm on a typical
//! belt axis), leveling, soft endstops, ARC_SEGMENTS_PER_SEC and ARC_P_CIRCLES (both off by
//! default).

use super::program::{Move, MoveKind};
use crate::geom2d::Segment;

pub const MIN_ARC_SEGMENT_MM: f32 = 0.1;
pub const MAX_ARC_SEGMENT_MM: f32 = 1.0;
pub const MIN_CIRCLE_SEGMENTS: u32 = 72;
pub const N_ARC_CORRECTION: u32 = 25;
pub const BEZIER_SIGMA: f32 = 0.1;
pub const BEZIER_MIN_STEP: f32 = 0.002;
pub const BEZIER_MAX_STEP: f32 = 0.1;

/// One planner block: a straight piece of motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Block {
    /// Start and end (x, y, z), mm.
    pub from: [f64; 3],
    pub to: [f64; 3],
    /// Filament fed, mm.
    pub e: f64,
    /// The length the planner times the block by: the XYZ length, |E| for E-only blocks, or
    /// the t-step of a G5 piece when the firmware has the feed-rate defect.
    pub millimeters: f64,
    /// Feed, mm/s, in the planner's units (per `millimeters`).
    pub feed: f64,
    /// Index of the move it came from.
    pub source: usize,
}

impl Block {
    pub fn xyz_length(&self) -> f64 {
        let d = [
            self.to[0] - self.from[0],
            self.to[1] - self.from[1],
            self.to[2] - self.from[2],
        ];
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
    }
    /// The speed the tool really moves at when the block cruises at its feed, mm/s.
    pub fn real_speed(&self) -> f64 {
        let len = self.xyz_length();
        let d = if len > 0.0 { len } else { self.e.abs() };
        if self.millimeters > 0.0 {
            self.feed * d / self.millimeters
        } else {
            0.0
        }
    }
}

/// Break `m` (the move at index `source`) into the blocks Marlin plans. `g5_defect`: the
/// firmware times G5 pieces by their t-step (Marlin 2.0 and later).
pub fn expand(m: &Move, source: usize, g5_defect: bool, out: &mut Vec<Block>) {
    let feed = m.feed / 60.0;
    let push = |out: &mut Vec<Block>, from: [f64; 3], to: [f64; 3], e: f64, mm: Option<f64>| {
        let d = [to[0] - from[0], to[1] - from[1], to[2] - from[2]];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let millimeters = mm.unwrap_or(if len > 0.0 { len } else { e.abs() });
        if millimeters > 0.0 {
            out.push(Block {
                from,
                to,
                e,
                millimeters,
                feed,
                source,
            });
        }
    };
    match (m.kind, m.path) {
        (MoveKind::ArcCw | MoveKind::ArcCcw, Some(Segment::Arc(_))) => {
            let pts = arc_points(
                [m.from[0] as f32, m.from[1] as f32, m.from[2] as f32],
                [m.to[0] as f32, m.to[1] as f32, m.to[2] as f32],
                [m.offsets[0] as f32, m.offsets[1] as f32],
                m.kind == MoveKind::ArcCw,
            );
            let n = pts.len();
            let mut prev = m.from;
            for (k, p) in pts.into_iter().enumerate() {
                let p = if k + 1 == n { m.to } else { p };
                push(out, prev, p, m.e / n as f64, None);
                prev = p;
            }
        }
        (MoveKind::Bezier, Some(Segment::Cubic(_))) => {
            let steps = bezier_points(
                [m.from[0] as f32, m.from[1] as f32],
                [m.to[0] as f32, m.to[1] as f32],
                [
                    m.offsets[0] as f32,
                    m.offsets[1] as f32,
                    m.offsets[2] as f32,
                    m.offsets[3] as f32,
                ],
            );
            let mut prev = m.from;
            let mut t_prev = 0.0f64;
            for (t, x, y) in steps {
                let z = m.from[2] + (m.to[2] - m.from[2]) * t;
                let p = [x, y, z];
                let dt = t - t_prev;
                push(
                    out,
                    prev,
                    p,
                    m.e * dt,
                    if g5_defect { Some(dt) } else { None },
                );
                prev = p;
                t_prev = t;
            }
        }
        _ => push(out, m.from, m.to, m.e, None),
    }
}

/// The points Marlin's plan_arc goes through after the start (the last is the target).
/// Empty when Marlin does not move.
pub fn arc_points(start: [f32; 3], target: [f32; 3], offset: [f32; 2], cw: bool) -> Vec<[f64; 3]> {
    use std::f32::consts::TAU;
    let mut rvec = [-offset[0], -offset[1]];
    let radius = rvec[0].hypot(rvec[1]);
    let center = [start[0] - rvec[0], start[1] - rvec[1]];
    let rt = [target[0] - center[0], target[1] - center[1]];
    let near = |a: f32, b: f32| (a - b).abs() < 1e-6;
    let (angular, min_segments) = if near(start[0], target[0]) && near(start[1], target[1]) {
        (if cw { -TAU } else { TAU }, MIN_CIRCLE_SEGMENTS as f32)
    } else {
        let mut a = (rvec[0] * rt[1] - rvec[1] * rt[0]).atan2(rvec[0] * rt[0] + rvec[1] * rt[1]);
        if a == 0.0 {
            return Vec::new();
        }
        if a >= 0.0 && cw {
            a -= TAU;
        } else if a < 0.0 && !cw {
            a += TAU;
        }
        let portion = a.abs() / TAU;
        (a, (MIN_CIRCLE_SEGMENTS as f32 * portion).ceil())
    };
    let travel_z = target[2] - start[2];
    let flat_mm = radius * angular.abs();
    if flat_mm < 0.0001 && travel_z.abs() < 0.0001 {
        return Vec::new();
    }
    let nominal = (flat_mm / MAX_ARC_SEGMENT_MM)
        .floor()
        .max(min_segments)
        .max(1.0);
    let nominal_mm = flat_mm / nominal;
    let segments = if nominal_mm > MAX_ARC_SEGMENT_MM {
        (flat_mm / MAX_ARC_SEGMENT_MM).ceil()
    } else if nominal_mm < MIN_ARC_SEGMENT_MM {
        (flat_mm / MIN_ARC_SEGMENT_MM).floor().max(1.0)
    } else {
        nominal
    };
    // Marlin keeps the count in a uint16_t.
    let segments = segments.min(65535.0) as u32;
    let mut pts = Vec::with_capacity(segments as usize);
    if segments > 1 {
        let theta = angular / segments as f32;
        let sin_t = theta - theta * theta * theta / 6.0;
        let cos_t = 1.0 - 0.5 * theta * theta;
        let per_z = travel_z / segments as f32;
        let mut z = start[2];
        let mut count = N_ARC_CORRECTION;
        for i in 1..segments {
            count -= 1;
            if count > 0 {
                let ny = rvec[0] * sin_t + rvec[1] * cos_t;
                rvec[0] = rvec[0] * cos_t - rvec[1] * sin_t;
                rvec[1] = ny;
            } else {
                count = N_ARC_CORRECTION;
                let (s, c) = (i as f32 * theta).sin_cos();
                rvec[0] = -offset[0] * c + offset[1] * s;
                rvec[1] = -offset[0] * s - offset[1] * c;
            }
            z += per_z;
            pts.push([
                (center[0] + rvec[0]) as f64,
                (center[1] + rvec[1]) as f64,
                z as f64,
            ]);
        }
    }
    pts.push([target[0] as f64, target[1] as f64, target[2] as f64]);
    pts
}

/// Marlin's G5 flattening: (t, x, y) after the start, t increasing to 1.
pub fn bezier_points(start: [f32; 2], target: [f32; 2], offsets: [f32; 4]) -> Vec<(f64, f64, f64)> {
    let first = [start[0] + offsets[0], start[1] + offsets[1]];
    let second = [target[0] + offsets[2], target[1] + offsets[3]];
    let lerp = |a: f32, b: f32, t: f32| (1.0 - t) * a + t * b;
    let eval = |k: usize, t: f32| {
        let (a, b, c, d) = (start[k], first[k], second[k], target[k]);
        let ab = lerp(a, b, t);
        let bc = lerp(b, c, t);
        let cd = lerp(c, d, t);
        lerp(lerp(ab, bc, t), lerp(bc, cd, t), t)
    };
    let dist1 = |x1: f32, y1: f32, x2: f32, y2: f32| (x1 - x2).abs() + (y1 - y2).abs();
    let mut out = Vec::new();
    let mut bez = [start[0], start[1]];
    let mut step = BEZIER_MAX_STEP;
    let mut t = 0.0f32;
    let mut guard = 0;
    while t < 1.0 && guard < 100_000 {
        guard += 1;
        let mut did_reduce = false;
        let mut new_t = (t + step).min(1.0);
        let mut np = [eval(0, new_t), eval(1, new_t)];
        loop {
            if new_t - t < BEZIER_MIN_STEP {
                break;
            }
            let ct = 0.5 * (t + new_t);
            let cp = [eval(0, ct), eval(1, ct)];
            let ip = [0.5 * (bez[0] + np[0]), 0.5 * (bez[1] + np[1])];
            if dist1(cp[0], cp[1], ip[0], ip[1]) <= BEZIER_SIGMA {
                break;
            }
            new_t = ct;
            np = cp;
            did_reduce = true;
        }
        if !did_reduce {
            loop {
                if new_t - t > BEZIER_MAX_STEP {
                    break;
                }
                let ct = t + 2.0 * (new_t - t);
                if ct >= 1.0 {
                    break;
                }
                let cp = [eval(0, ct), eval(1, ct)];
                let ip = [0.5 * (bez[0] + cp[0]), 0.5 * (bez[1] + cp[1])];
                if dist1(np[0], np[1], ip[0], ip[1]) > BEZIER_SIGMA {
                    break;
                }
                new_t = ct;
                np = cp;
            }
        }
        step = new_t - t;
        t = new_t;
        bez = np;
        out.push((t as f64, np[0] as f64, np[1] as f64));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_circle_gets_72_pieces_large_one_1mm_pieces() {
        // r = 5: circumference 31.4 mm -> 72 pieces (minimum per circle).
        let p = arc_points([5.0, 0.0, 0.2], [5.0, 0.0, 0.2], [-5.0, 0.0], false);
        assert_eq!(p.len(), 72);
        // r = 50: 314.16 mm -> floor = 314 pieces of 1.0005 mm, over MAX_ARC_SEGMENT_MM, so
        // ceil(314.16) = 315.
        let p = arc_points([50.0, 0.0, 0.2], [50.0, 0.0, 0.2], [-50.0, 0.0], false);
        assert_eq!(p.len(), 315);
        // Every point on the circle to within single-precision drift (corrected every 25).
        for q in &p {
            assert!(((q[0] * q[0] + q[1] * q[1]).sqrt() - 50.0).abs() < 1e-3);
        }
        // Quarter arc of r = 1: length 1.57 -> ceil(72/4) = 18 pieces, 0.087 mm each -> under
        // MIN_ARC_SEGMENT_MM -> floor(1.57 / 0.1) = 15 pieces.
        let p = arc_points([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0], false);
        assert_eq!(p.len(), 15);
        assert_eq!(p.last().unwrap(), &[0.0, 1.0, 0.0]);
        // Worst chord error of the 72-piece circle: r (1 - cos(pi / 72)).
        let r = 11.5f64;
        let e = r * (1.0 - (std::f64::consts::PI / 72.0).cos());
        assert!((e - 0.011).abs() < 5e-4, "{e}");
    }

    #[test]
    fn bezier_steps_respect_marlin_bounds() {
        // A 10 mm quarter circle as one cubic.
        let k = 0.5522847 * 10.0;
        let s = bezier_points([10.0, 0.0], [0.0, 10.0], [0.0, k, k, 0.0]);
        assert!((s.last().unwrap().0 - 1.0).abs() < 1e-6);
        let mut t0 = 0.0;
        for &(t, _, _) in &s {
            let dt = t - t0;
            assert!(dt <= 2.0 * BEZIER_MAX_STEP as f64 + 1e-6);
            assert!(dt >= BEZIER_MIN_STEP as f64 / 2.0 - 1e-6 || t >= 1.0 - 1e-6);
            t0 = t;
        }
        // A straight cubic needs few steps; a tight curve more.
        let straight = bezier_points([0.0, 0.0], [30.0, 0.0], [10.0, 0.0, -10.0, 0.0]);
        assert!(straight.len() <= 10, "{}", straight.len());
    }
}
