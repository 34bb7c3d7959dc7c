//! Exact scan conversion of closed contours by parallel lines (the basis of infill and skins).
//!
//! The contours are rotated so that the hatch lines are horizontal: line `j` is
//! y' = j * spacing + phase in the rotated frame. Every segment is split into pieces monotone in
//! y' (arcs at their top and bottom, cubics at the roots of y'(t)), and each piece reports a
//! crossing with every line in its half-open y' range [min, max), the rule that makes polygon
//! scan conversion watertight at shared vertices and tangent contacts. Crossing abscissae are
//! exact: linear for lines, closed form for arcs, a safeguarded Newton iteration for cubics.
//! Inside intervals follow from the winding number (material on the left of every contour).

use crate::geom2d::{Contour, Point, Segment, Vec2};

/// One crossing of a hatch line with a contour.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Crossing {
    /// Abscissa along the line (rotated frame).
    pub x: f64,
    /// The contour goes up (+y') here: the line leaves the material.
    pub up: bool,
    pub contour: u32,
    pub seg: u32,
    /// Parameter on that segment.
    pub t: f64,
}

/// Hatch lines over a range of line indices.
pub(crate) struct Frame {
    /// Direction of the lines.
    pub angle: f64,
    pub spacing: f64,
    pub phase: f64,
}

impl Frame {
    pub fn y_of(&self, j: i64) -> f64 {
        j as f64 * self.spacing + self.phase
    }
    /// Rotated frame point back to model coordinates.
    pub fn to_model(&self, x: f64, y: f64) -> Point {
        let (s, c) = self.angle.sin_cos();
        Point::new(c * x - s * y, s * x + c * y)
    }
    /// Range of line indices meeting the contours (inclusive), or None.
    pub fn line_range(&self, rotated: &[Contour]) -> Option<(i64, i64)> {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for c in rotated {
            let b = c.bbox();
            lo = lo.min(b.min.y);
            hi = hi.max(b.max.y);
        }
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return None;
        }
        let j0 = ((lo - self.phase) / self.spacing).ceil() as i64;
        let j1 = ((hi - self.phase) / self.spacing).floor() as i64;
        (j0 <= j1).then_some((j0, j1))
    }
}

/// `contours` rotated into the hatch frame (lines horizontal).
pub(crate) fn rotate_in(contours: &[Contour], angle: f64) -> Vec<Contour> {
    contours
        .iter()
        .map(|c| Contour::new(c.segments.iter().map(|s| s.rotated(-angle)).collect()))
        .collect()
}

/// Crossings of lines j0..=j1 with the rotated contours, per line, sorted by x.
pub(crate) fn scan(rotated: &[Contour], frame: &Frame, j0: i64, j1: i64) -> Vec<Vec<Crossing>> {
    let n = (j1 - j0 + 1).max(0) as usize;
    let mut lines: Vec<Vec<Crossing>> = vec![Vec::new(); n];
    let mut cuts = Vec::with_capacity(4);
    for (ci, c) in rotated.iter().enumerate() {
        let m = c.segments.len();
        if m == 0 {
            continue;
        }
        // y at the start of each segment = y at the end of the previous one (watertight).
        let mut y_prev = c.segments[m - 1].end().y;
        for (si, s) in c.segments.iter().enumerate() {
            cuts.clear();
            monotone_cuts(s, &mut cuts);
            let mut ta = 0.0;
            let mut ya = y_prev;
            for k in 0..=cuts.len() {
                let (tb, yb) = if k < cuts.len() {
                    (cuts[k], s.eval(cuts[k]).y)
                } else {
                    (1.0, s.end().y)
                };
                if ya != yb {
                    let (lo, hi) = if ya < yb { (ya, yb) } else { (yb, ya) };
                    let ja = (((lo - frame.phase) / frame.spacing).ceil() as i64).max(j0);
                    let jb = (((hi - frame.phase) / frame.spacing).ceil() as i64 - 1).min(j1);
                    for j in ja..=jb {
                        let y = frame.y_of(j);
                        if y < lo || y >= hi {
                            continue;
                        }
                        let (x, t) = solve_x(s, ta, tb, ya, yb, y);
                        lines[(j - j0) as usize].push(Crossing {
                            x,
                            up: yb > ya,
                            contour: ci as u32,
                            seg: si as u32,
                            t,
                        });
                    }
                }
                ta = tb;
                ya = yb;
            }
            y_prev = s.end().y;
        }
    }
    for l in lines.iter_mut() {
        l.sort_by(|a, b| a.x.total_cmp(&b.x));
    }
    lines
}

/// Inside intervals of one line, as pairs of crossing indices (enter, leave).
pub(crate) fn intervals(line: &[Crossing]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut w = 0i32;
    let mut enter = 0;
    for (k, c) in line.iter().enumerate() {
        let before = w;
        w += if c.up { -1 } else { 1 };
        if before <= 0 && w > 0 {
            enter = k;
        } else if before > 0 && w <= 0 {
            out.push((enter, k));
        }
    }
    out
}

/// Inside intervals of one line as x ranges.
pub(crate) fn interval_xs(line: &[Crossing]) -> Vec<(f64, f64)> {
    intervals(line)
        .into_iter()
        .map(|(a, b)| (line[a].x, line[b].x))
        .collect()
}

/// Parameters splitting `s` into pieces monotone in y.
fn monotone_cuts(s: &Segment, out: &mut Vec<f64>) {
    match s {
        Segment::Line(_) => {}
        Segment::Arc(a) => {
            for ang in [std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2] {
                if let Some(t) = a.param_of_angle(ang)
                    && t > 1e-12
                    && t < 1.0 - 1e-12
                {
                    out.push(t);
                }
            }
        }
        Segment::Cubic(c) => {
            let (y0, y1, y2, y3) = (c.p[0].y, c.p[1].y, c.p[2].y, c.p[3].y);
            let (a, b, cc) = (y1 - y0, y2 - y1, y3 - y2);
            for t in kurbo::common::solve_quadratic(a, 2.0 * (b - a), a - 2.0 * b + cc) {
                if t > 1e-12 && t < 1.0 - 1e-12 {
                    out.push(t);
                }
            }
        }
    }
    out.sort_by(f64::total_cmp);
}

/// x and parameter where the monotone piece [ta, tb] of `s` (y from ya to yb) reaches y.
fn solve_x(s: &Segment, ta: f64, tb: f64, ya: f64, yb: f64, y: f64) -> (f64, f64) {
    match s {
        Segment::Line(l) => {
            let t = ((y - ya) / (yb - ya)).clamp(0.0, 1.0);
            let p = l.from.lerp(l.to, t);
            (p.x, t)
        }
        Segment::Arc(a) => {
            let dy = y - a.center.y;
            let mid = s.eval(0.5 * (ta + tb));
            let side = if mid.x >= a.center.x { 1.0 } else { -1.0 };
            let x = a.center.x + side * (a.radius * a.radius - dy * dy).max(0.0).sqrt();
            let ang = Vec2::new(x - a.center.x, dy).atan2();
            let t = a
                .param_of_angle(ang)
                .filter(|t| *t >= ta - 1e-9 && *t <= tb + 1e-9)
                .unwrap_or(if (y - ya).abs() < (y - yb).abs() {
                    ta
                } else {
                    tb
                })
                .clamp(ta, tb);
            (x, t)
        }
        Segment::Cubic(c) => {
            let (mut lo, mut hi) = (ta, tb);
            let inc = yb > ya;
            let mut t = ta + (tb - ta) * ((y - ya) / (yb - ya)).clamp(0.0, 1.0);
            for _ in 0..60 {
                let f = c.eval(t).y - y;
                if f.abs() < 1e-14 {
                    break;
                }
                if (f < 0.0) == inc {
                    lo = t;
                } else {
                    hi = t;
                }
                let d = c.deriv(t).y;
                let nt = if d != 0.0 { t - f / d } else { f64::NAN };
                t = if nt > lo && nt < hi {
                    nt
                } else {
                    0.5 * (lo + hi)
                };
                if hi - lo < 1e-15 {
                    break;
                }
            }
            (c.eval(t).x, t)
        }
    }
}

/// Intersection of two sorted lists of disjoint intervals.
pub(crate) fn intersect(a: &[(f64, f64)], b: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let (mut i, mut k) = (0, 0);
    while i < a.len() && k < b.len() {
        let lo = a[i].0.max(b[k].0);
        let hi = a[i].1.min(b[k].1);
        if lo < hi {
            out.push((lo, hi));
        }
        if a[i].1 < b[k].1 { i += 1 } else { k += 1 }
    }
    out
}

/// Complement of a sorted list of disjoint intervals (over the whole line).
pub(crate) fn complement(a: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(a.len() + 1);
    let mut x = f64::NEG_INFINITY;
    for &(lo, hi) in a {
        if lo > x {
            out.push((x, lo));
        }
        x = x.max(hi);
    }
    out.push((x, f64::INFINITY));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::toolpath::fixtures;

    /// Sum over lines of inside length x spacing approximates the area (Cavalieri).
    #[test]
    fn scan_area_matches_exact_area() {
        for regs in [
            fixtures::disc(10.0),
            fixtures::plate_with_holes(60.0, 40.0, 4, 3, 3.0),
            fixtures::blob_with_holes(),
        ] {
            let cs: Vec<Contour> = regs.iter().flat_map(|r| r.contours().cloned()).collect();
            let area: f64 = regs.iter().map(|r| r.area()).sum();
            for angle in [0.0, 0.785, -1.1] {
                let f = Frame {
                    angle,
                    spacing: 0.01,
                    phase: 0.005,
                };
                let rot = rotate_in(&cs, angle);
                let (j0, j1) = f.line_range(&rot).unwrap();
                let lines = scan(&rot, &f, j0, j1);
                let a: f64 = lines
                    .iter()
                    .map(|l| interval_xs(l).iter().map(|(x0, x1)| x1 - x0).sum::<f64>())
                    .sum::<f64>()
                    * 0.01;
                assert!((a - area).abs() / area < 1e-4, "{a} vs {area}");
            }
        }
    }
}
