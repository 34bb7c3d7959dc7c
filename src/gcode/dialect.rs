//! From exact segments to the primitives a dialect may write (before rounding).
//!
//! | input | `marlin` | `arcs` | `lines` |
//! |---|---|---|---|
//! | line | G1 | G1 | G1 |
//! | arc | G2/G3 | G2/G3 | chords within `fit_tol` |
//! | cubic | G5 pieces with speed ratio <= [`g5::SPEED_RATIO_TARGET`]: the cubic itself, else exact splits or refitted cubics within `fit_tol`, whichever are fewer (else tangent arcs) | tangent arcs within `fit_tol` | chords within `fit_tol` |
//!
//! A cubic whose control points lie within `fit_tol / 10` of its chord is a line in every
//! dialect. Travel moves never use G5 (Marlin's junction maths misbehaves on G5 blocks without
//! E): their cubics become arcs, or chords in `lines`.

use super::g5;
use crate::config::Dialect;
use crate::geom2d::{Segment, cubic_to_arcs};

/// How a dialect converts segments.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Convert {
    pub dialect: Dialect,
    /// Budget for fitting (arcs for cubics, chords for curves), mm: the tolerance minus the
    /// rounding allowance.
    pub fit_tol: f64,
}

/// What [`convert`] did with a cubic.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ConvertNotes {
    /// Cubics that could not be split into speed-uniform G5 pieces and were refitted as arcs.
    pub refitted: usize,
    /// Cubics replaced by refitted speed-uniform G5 pieces (within `fit_tol`).
    pub refitted_g5: usize,
}

impl Convert {
    /// The conversion the writer uses for `s` with coordinates written to `decimals` places.
    /// The tolerance is a budget shared along the pipeline: walls along free-form curves reach
    /// the writer within 0.425 of it (biarcs tol/8 + refit 0.3 tol, see
    /// [`crate::toolpath`]'s offset), and rounding to the quantum q adds at most 2.2 q (see
    /// [`super::format`]), so the writer's own fitting gets 0.575 tol - 2.2 q: the three add up
    /// to the tolerance (at the default 1 um and q = 0.1 um the fitting gets 0.355 um).
    pub fn new(s: &crate::config::Settings, decimals: u32) -> Convert {
        let q = 10f64.powi(-(decimals as i32));
        Convert {
            dialect: s.dialect,
            fit_tol: (0.575 * s.tolerance - 2.2 * q).max(s.tolerance * 0.15),
        }
    }

    /// Append the primitives for `seg` to `out`.
    pub fn segment(&self, seg: &Segment, travel: bool, out: &mut Vec<Segment>) -> ConvertNotes {
        let mut notes = ConvertNotes::default();
        match (seg, self.dialect) {
            (Segment::Line(_), _) => out.push(*seg),
            (Segment::Arc(_), Dialect::Lines) => self.chords(seg, out),
            (Segment::Arc(_), _) => out.push(*seg),
            (Segment::Cubic(c), d) => {
                if c.is_straight(self.fit_tol * 0.1) {
                    out.push(Segment::line(c.p[0], c.p[3]));
                } else if d == Dialect::Lines {
                    self.chords(seg, out);
                } else if d == Dialect::Arcs || travel {
                    cubic_to_arcs(c, self.fit_tol, out);
                } else {
                    self.g5(c, out, &mut notes);
                }
            }
        }
        notes
    }

    /// G5 pieces for `c`: the exact pieces when one suffices; otherwise whichever of exact
    /// splitting and refitting ([`g5::refit_uniform`]) needs fewer (exact on a tie); tangent
    /// arcs when neither works.
    fn g5(&self, c: &crate::geom2d::Cubic, out: &mut Vec<Segment>, notes: &mut ConvertNotes) {
        let long =
            |v: &Vec<crate::geom2d::Cubic>| v.iter().all(|p| p.length() >= g5::MIN_G5_LENGTH);
        let exact = g5::split_uniform(c, g5::SPEED_RATIO_TARGET, g5::MAX_PIECES).filter(long);
        if let Some(e) = &exact
            && e.len() == 1
        {
            out.push(Segment::Cubic(e[0]));
            return;
        }
        let limit = exact.as_ref().map_or(g5::MAX_PIECES, |e| e.len() - 1);
        let fit = g5::refit_uniform(c, self.fit_tol, g5::SPEED_RATIO_TARGET, limit).filter(long);
        match (exact, fit) {
            (_, Some(f)) => {
                notes.refitted_g5 += 1;
                out.extend(f.into_iter().map(Segment::Cubic));
            }
            (Some(e), None) => out.extend(e.into_iter().map(Segment::Cubic)),
            (None, None) => {
                notes.refitted += 1;
                cubic_to_arcs(c, self.fit_tol, out);
            }
        }
    }

    fn chords(&self, seg: &Segment, out: &mut Vec<Segment>) {
        let mut prev = seg.start();
        seg.flatten(self.fit_tol, &mut |p| {
            out.push(Segment::line(prev, p));
            prev = p;
        });
    }
}
