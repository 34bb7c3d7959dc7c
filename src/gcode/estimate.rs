//! Print time from a trapezoidal motion model on the exact moves.
//!
//! Every move is one piece of a chain at its intended speed (for a G5 written for a firmware
//! with the feed-rate defect, F x sqrt(min |B'| max |B'|), the speed it really runs at), with the
//! profile's acceleration (for such a G5, |B'| times it, as the defect scales the planner's
//! acceleration and junction speeds too). A curved move cruises at most at sqrt(a r_min) (the centripetal limit
//! Marlin's JD_HANDLE_SMALL_SEGMENTS applies to the short chords it breaks curves into); a
//! junction between moves gets the junction-deviation speed of the angle between their end
//! tangents. A chain starts and ends at rest and is planned with unlimited lookahead; moves
//! without XY motion (Z moves, retractions) end a chain and run on their own.
//!
//! This is the estimate the writer puts in `;TIME:`; [`super::planner::simulate`] is the
//! firmware-side check it is tested against.

use super::g5;
use super::planner::{MachineModel, junction_speed_sqr, trapezoid_time};
use super::program::{MoveKind, Program};
use crate::geom2d::Segment;

#[derive(Clone, Copy, Debug)]
struct Piece {
    len: f64,
    v: f64,
    /// Acceleration, mm/s^2.
    a: f64,
    /// Entry speed^2 limit (junction with the previous piece).
    entry2: f64,
    t_out: [f64; 2],
}

/// Accumulates moves and plans them chain by chain.
#[derive(Clone, Debug)]
pub struct Estimator {
    m: MachineModel,
    chain: Vec<Piece>,
    seconds: f64,
}

/// Cruise limit of a curve from its smallest radius of curvature.
fn curve_speed_limit(seg: &Segment, a: f64) -> f64 {
    let r = match seg {
        Segment::Line(_) => return f64::INFINITY,
        Segment::Arc(arc) => arc.radius,
        Segment::Cubic(c) => {
            let mut rmin = f64::INFINITY;
            for i in 0..=16 {
                let t = i as f64 / 16.0;
                let d1 = c.deriv(t);
                let d2 = c.deriv2(t);
                let k = crate::geom2d::cross(d1, d2).abs() / d1.hypot().powi(3).max(1e-300);
                if k > 0.0 {
                    rmin = rmin.min(1.0 / k);
                }
            }
            rmin
        }
    };
    (a * r).sqrt()
}

impl Estimator {
    pub fn new(m: MachineModel) -> Estimator {
        Estimator {
            m,
            chain: Vec::new(),
            seconds: 0.0,
        }
    }

    /// A move along `seg` at `speed` mm/s.
    pub fn path(&mut self, seg: &Segment, speed: f64) {
        self.path_scaled(seg, speed, 1.0);
    }

    /// A move along `seg` at `speed` mm/s that the planner runs in units `scale` times
    /// shorter than mm (a G5 under the feed-rate defect: scale = |B'|). Its acceleration,
    /// junction speed and curvature limit, which the planner computes in its own units, come
    /// out `scale` times larger in mm.
    pub fn path_scaled(&mut self, seg: &Segment, speed: f64, scale: f64) {
        let len = seg.length();
        if len.is_nan() || len <= 0.0 || speed.is_nan() || speed <= 0.0 {
            return;
        }
        let a = self.m.acceleration * scale;
        let v = speed.min(curve_speed_limit(seg, a));
        let t_in = seg.tangent(0.0);
        let t_out = seg.tangent(1.0);
        let entry2 = match self.chain.last() {
            None => 0.0,
            Some(p) => {
                let mm = len / scale;
                let j = junction_speed_sqr(
                    &p.t_out,
                    &[t_in.x, t_in.y],
                    self.m.acceleration,
                    &self.m,
                    mm,
                );
                (j * scale * scale).min(v * v).min(p.v * p.v)
            }
        };
        self.chain.push(Piece {
            len,
            v,
            a,
            entry2,
            t_out: [t_out.x, t_out.y],
        });
    }

    pub fn model(&self) -> &MachineModel {
        &self.m
    }

    /// A move without XY motion (Z, or E only) over `len` mm at `speed` mm/s.
    pub fn axis(&mut self, len: f64, speed: f64, e_only: bool) {
        self.stop();
        if len > 0.0 && speed > 0.0 {
            let a = if e_only {
                self.m.retract_acceleration
            } else {
                self.m.acceleration
            };
            self.seconds += trapezoid_time(len, 0.0, 0.0, speed, a);
        }
    }

    /// End the current chain (the machine comes to rest) and add its time.
    pub fn stop(&mut self) {
        let n = self.chain.len();
        if n == 0 {
            return;
        }
        // Backward: entry[i] <= exit[i]^2 + 2 a len, exit of the last = 0.
        let mut entry = vec![0.0; n + 1];
        entry[n] = 0.0;
        for i in (0..n).rev() {
            let lim = if i == 0 { 0.0 } else { self.chain[i].entry2 };
            entry[i] = lim.min(entry[i + 1] + 2.0 * self.chain[i].a * self.chain[i].len);
        }
        // Forward.
        let mut v0 = 0.0f64;
        for i in 0..n {
            let p = self.chain[i];
            let exit2 = entry[i + 1].min(v0 * v0 + 2.0 * p.a * p.len);
            let v1 = exit2.sqrt();
            self.seconds += trapezoid_time(p.len, v0, v1, p.v, p.a);
            v0 = v1;
        }
        self.chain.clear();
    }

    /// Seconds so far (the open chain planned to rest).
    pub fn seconds(&mut self) -> f64 {
        self.stop();
        self.seconds
    }
}

/// The planner's unit in mm for a move under `m`: |B'| (geometric mean) for a G5 with the
/// feed-rate defect, 1 otherwise.
pub fn planner_scale(kind: MoveKind, seg: Option<&Segment>, m: &MachineModel) -> f64 {
    match (kind, seg) {
        (MoveKind::Bezier, Some(Segment::Cubic(c))) if m.g5_feed_defect => {
            let (lo, hi) = g5::speed_range(c, 0.0, 1.0);
            (lo * hi).sqrt().max(1e-9)
        }
        _ => 1.0,
    }
}

/// The estimate for a parsed program (motion only).
pub fn estimate_program(p: &Program, m: &MachineModel) -> f64 {
    let mut est = Estimator::new(*m);
    est.moves(&p.moves);
    est.seconds()
}

impl Estimator {
    /// Add parsed moves.
    pub fn moves(&mut self, moves: &[super::program::Move]) {
        let m = self.m;
        let est = self;
        for mv in moves {
            let scale = planner_scale(mv.kind, mv.path.as_ref(), &m);
            let v = mv.feed / 60.0 * scale;
            match &mv.path {
                Some(seg) => est.path_scaled(seg, v, scale),
                None => {
                    let dz = (mv.to[2] - mv.from[2]).abs();
                    if dz > 0.0 {
                        est.axis(dz, v, false);
                    } else {
                        est.axis(mv.e.abs(), v, true);
                    }
                }
            }
        }
    }
}
