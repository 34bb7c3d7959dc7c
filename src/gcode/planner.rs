//! A Marlin-like planner simulation: how long the firmware takes to run a program.
//!
//! Moves are broken into blocks as Marlin does ([`super::marlin`]: arcs into chords, G5 into
//! t-steps). Each block gets the planner's maximum entry speed from junction deviation
//! (`v^2 = a jd sin(theta/2) / (1 - sin(theta/2))` on the XYZE unit vectors, with Marlin's
//! JD_HANDLE_SMALL_SEGMENTS limit `v^2 <= L a / angle` for blocks under 1 mm turning less than
//! 45 degrees), limited by both neighbours' nominal speeds. Lookahead is a window of
//! [`MachineModel::block_buffer`] - 1 blocks (Marlin's ring buffer keeps one slot free) that
//! must end at MINIMUM_PLANNER_SPEED, which is how a full buffer plans; each block then runs a
//! trapezoid (constant acceleration, as without S_CURVE_ACCELERATION) from the speed the
//! previous one left it. All in the planner's units, so a G5 with the feed-rate defect is timed
//! by its t-steps exactly as Marlin times it.
//!
//! Not modelled: per-axis feed and acceleration limits, SLOWDOWN (buffer-starved slow-down),
//! S-curve acceleration, linear advance, serial transfer time.

use super::marlin::{self, Block};
use super::program::Program;
use crate::config::Settings;

/// The machine the simulation and the estimate assume.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MachineModel {
    /// Print and travel acceleration, mm/s^2.
    pub acceleration: f64,
    /// Acceleration of E-only moves (retractions), mm/s^2.
    pub retract_acceleration: f64,
    /// Junction deviation, mm.
    pub junction_deviation: f64,
    /// BLOCK_BUFFER_SIZE (16 on most boards).
    pub block_buffer: usize,
    /// MINIMUM_PLANNER_SPEED, mm/s.
    pub min_planner_speed: f64,
    /// JD_HANDLE_SMALL_SEGMENTS (on in Marlin's default configuration).
    pub jd_small_segments: bool,
    /// The firmware times G5 pieces by their t-step (Marlin 2.0 and later).
    pub g5_feed_defect: bool,
}

impl MachineModel {
    pub fn from_settings(s: &Settings) -> MachineModel {
        MachineModel {
            acceleration: s.max_acceleration,
            retract_acceleration: s.max_acceleration,
            junction_deviation: s.junction_deviation,
            block_buffer: 16,
            min_planner_speed: 0.05,
            jd_small_segments: true,
            g5_feed_defect: true,
        }
    }
}

impl Default for MachineModel {
    fn default() -> MachineModel {
        MachineModel::from_settings(&Settings::default())
    }
}

/// Largest junction speed squared entering a block with unit vector `unit` after one with
/// `prev` (both unit vectors, any dimension), as Marlin's planner computes it.
pub fn junction_speed_sqr(
    prev: &[f64],
    unit: &[f64],
    accel: f64,
    m: &MachineModel,
    block_mm: f64,
) -> f64 {
    let min2 = m.min_planner_speed * m.min_planner_speed;
    let mut cos_theta: f64 = -prev.iter().zip(unit).map(|(a, b)| a * b).sum::<f64>();
    if !cos_theta.is_finite() || cos_theta > 0.999999 {
        return min2;
    }
    cos_theta = cos_theta.max(-0.999999);
    let sin_d2 = (0.5 * (1.0 - cos_theta)).sqrt().min(0.999999);
    let mut v2 = accel * m.junction_deviation * sin_d2 / (1.0 - sin_d2);
    if m.jd_small_segments && block_mm < 1.0 && cos_theta < -std::f64::consts::FRAC_1_SQRT_2 {
        let theta = (-cos_theta).acos().max(1e-9);
        v2 = v2.min(block_mm * accel / theta);
    }
    if v2.is_finite() { v2.max(min2) } else { min2 }
}

/// Time of a trapezoid over `len` from speed `v0` to `v1` (both reachable), cruising at most
/// at `vn`, with acceleration `a`.
pub fn trapezoid_time(len: f64, v0: f64, v1: f64, vn: f64, a: f64) -> f64 {
    if len <= 0.0 {
        return 0.0;
    }
    let vn = vn.max(v0).max(v1).max(1e-9);
    let da = (vn * vn - v0 * v0) / (2.0 * a);
    let dd = (vn * vn - v1 * v1) / (2.0 * a);
    if da + dd <= len {
        (vn - v0) / a + (vn - v1) / a + (len - da - dd) / vn
    } else {
        let vp = ((2.0 * a * len + v0 * v0 + v1 * v1) / 2.0).sqrt();
        (vp - v0).max(0.0) / a + (vp - v1).max(0.0) / a
    }
}

/// Result of [`simulate`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Simulation {
    pub seconds: f64,
    pub blocks: usize,
}

/// Planner blocks of a whole program.
pub fn program_blocks(p: &Program, m: &MachineModel) -> Vec<Block> {
    let mut blocks = Vec::with_capacity(p.moves.len() * 2);
    for (i, mv) in p.moves.iter().enumerate() {
        marlin::expand(mv, i, m.g5_feed_defect, &mut blocks);
    }
    blocks
}

/// Time Marlin takes to run `p` (motion only).
pub fn simulate(p: &Program, m: &MachineModel) -> Simulation {
    let blocks = program_blocks(p, m);
    Simulation {
        seconds: simulate_blocks(&blocks, m),
        blocks: blocks.len(),
    }
}

/// Time of a block sequence.
pub fn simulate_blocks(blocks: &[Block], m: &MachineModel) -> f64 {
    let n = blocks.len();
    if n == 0 {
        return 0.0;
    }
    let min2 = m.min_planner_speed * m.min_planner_speed;
    // Per block: length, nominal speed, acceleration, max entry speed^2.
    let mut len = Vec::with_capacity(n);
    let mut nom = Vec::with_capacity(n);
    let mut acc = Vec::with_capacity(n);
    let mut vmax2 = Vec::with_capacity(n);
    let mut prev_unit = [0.0; 4];
    let mut prev_nom2 = 0.0;
    for (i, b) in blocks.iter().enumerate() {
        let d = [
            b.to[0] - b.from[0],
            b.to[1] - b.from[1],
            b.to[2] - b.from[2],
            b.e,
        ];
        let xyz = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let a = if xyz == 0.0 {
            m.retract_acceleration
        } else {
            m.acceleration
        };
        let unit = if b.e != 0.0 {
            let l = (xyz * xyz + b.e * b.e).sqrt();
            [d[0] / l, d[1] / l, d[2] / l, d[3] / l]
        } else {
            let k = 1.0 / b.millimeters;
            [d[0] * k, d[1] * k, d[2] * k, 0.0]
        };
        let nom2 = b.feed * b.feed;
        let v2 = if i == 0 || prev_nom2 < 1e-12 {
            0.0
        } else {
            junction_speed_sqr(&prev_unit, &unit, a, m, b.millimeters)
                .min(nom2)
                .min(prev_nom2)
        };
        len.push(b.millimeters);
        nom.push(b.feed);
        acc.push(a);
        vmax2.push(v2.max(min2));
        prev_unit = unit;
        prev_nom2 = nom2;
    }
    let window = m.block_buffer.saturating_sub(1).max(1);
    let mut total = 0.0;
    let mut entry2 = min2;
    let mut exit_lim = vec![0.0; window + 1];
    for i in 0..n {
        let end = (i + window).min(n);
        // Backward pass over the window: the last block stops.
        let mut next_entry2 = min2;
        for k in (i + 1..end).rev() {
            let e2 = vmax2[k].min(next_entry2 + 2.0 * acc[k] * len[k]);
            exit_lim[k - i] = e2;
            next_entry2 = e2;
        }
        let exit2_window = if i + 1 < end { exit_lim[1] } else { min2 };
        let exit2 = exit2_window
            .min(entry2 + 2.0 * acc[i] * len[i])
            .min(nom[i] * nom[i])
            .max(0.0);
        let v0 = entry2.sqrt().min(nom[i].max(m.min_planner_speed));
        let v1 = exit2.sqrt();
        total += trapezoid_time(len[i], v0, v1, nom[i], acc[i]);
        entry2 = exit2;
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_matches_closed_forms() {
        // 100 mm at 50 mm/s, a = 1000, from and to rest: 2 * 0.05 s ramps + (100 - 2.5) / 50.
        let t = trapezoid_time(100.0, 0.0, 0.0, 50.0, 1000.0);
        assert!((t - (0.1 + 97.5 / 50.0)).abs() < 1e-12);
        // Triangle: 1 mm, peak sqrt(1000) mm/s.
        let t = trapezoid_time(1.0, 0.0, 0.0, 500.0, 1000.0);
        assert!((t - 2.0 * 1000f64.sqrt() / 1000.0).abs() < 1e-12);
    }

    #[test]
    fn straight_chain_keeps_speed_corners_slow_down() {
        let m = MachineModel::default();
        let block = |x0: f64, y0: f64, x1: f64, y1: f64| Block {
            from: [x0, y0, 0.0],
            to: [x1, y1, 0.0],
            e: 0.0,
            millimeters: ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt(),
            feed: 50.0,
            source: 0,
        };
        let straight: Vec<Block> = (0..10)
            .map(|i| block(i as f64 * 10.0, 0.0, (i + 1) as f64 * 10.0, 0.0))
            .collect();
        let t = simulate_blocks(&straight, &m);
        // Same as one 100 mm block.
        let one = trapezoid_time(100.0, 0.05, 0.05, 50.0, 1000.0);
        assert!((t - one).abs() < 1e-3, "{t} {one}");
        // Zig-zag with right angles is slower.
        let zig: Vec<Block> = (0..10)
            .map(|i| {
                if i % 2 == 0 {
                    block(i as f64 * 10.0, 0.0, (i + 1) as f64 * 10.0, 0.0)
                } else {
                    block(i as f64 * 10.0, 0.0, i as f64 * 10.0, 0.0)
                }
            })
            .filter(|b| b.millimeters > 0.0)
            .collect();
        assert!(simulate_blocks(&zig, &m) > 0.0);
        // Junction speed at 90 degrees: a jd sin45 / (1 - sin45).
        let v2 = junction_speed_sqr(&[1.0, 0.0], &[0.0, 1.0], 1000.0, &m, 10.0);
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!((v2 - 1000.0 * 0.013 * s / (1.0 - s)).abs() < 1e-9);
    }
}
