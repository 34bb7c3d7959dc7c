//! G-code reader: rebuilds the exact path with Marlin 2.1's semantics.
//!
//! - `G0`/`G1` lines; `G2`/`G3` in I J form (centre = current position + (I, J), radius |(I, J)|,
//!   the angle of X Y decides where it ends; X Y within 1e-6 of the start = full circle) and in R
//!   form (R < 0 = the long way, |R| below half the chord = a semicircle, as Marlin does); `G5`
//!   with b1 = start + (I, J), b2 = end + (P, Q), omitted words = 0.
//! - `G90`/`G91` set X Y Z *and E* absolute/relative (as Marlin does), `M82`/`M83` E only; `G92`
//!   sets positions; `G20`/`G21` inches/mm; `G28` homes the named axes (all when none) to 0.
//! - `;` comments and `( )` comments; `N<n>` line numbers; `*<checksum>` is checked (XOR of the
//!   bytes before `*`).
//! - Comments that carry structure are read: `;LAYER_CHANGE`, `;LAYER:n`, `;Z:`, `;HEIGHT:`,
//!   `;TYPE:`, `;WIDTH:`, `;PLACEMENT:`, header `;KEY:value` lines and `; key = value` dumps.
//!
//! Motion and state commands are read strictly (a malformed number, a repeated word, a value out
//! of range is an error naming the line); other commands (`M104 S210`, `M117 text`, ...) are
//! counted and otherwise skipped. Nothing panics on any input.

use super::format::NUMBERING_OVERHEAD;
use super::program::{Counts, Feature, Layer, Move, MoveKind, Program};
use crate::geom2d::{Arc, Cubic, Point, Segment, Vec2};
use std::f64::consts::TAU;

/// A line the reader could not accept.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("G-code line {line}: {msg}: `{text}`")]
pub struct ParseError {
    /// 1-based line number.
    pub line: usize,
    /// The line (cut to 200 characters).
    pub text: String,
    pub msg: String,
}

/// Largest |coordinate| (X Y Z I J P Q R) accepted, mm.
pub const MAX_COORD: f64 = 1e5;
/// Largest |E| accepted, mm.
pub const MAX_E: f64 = 1e7;
/// Largest F accepted, mm/min.
pub const MAX_FEED: f64 = 1e8;

/// Parse a whole program.
pub fn parse(text: &str) -> Result<Program, ParseError> {
    parse_bytes(text.as_bytes())
}

/// Parse a whole program from bytes (invalid UTF-8 is an error naming the line).
pub fn parse_bytes(data: &[u8]) -> Result<Program, ParseError> {
    let mut st = State::new();
    let mut pieces: Vec<&[u8]> = data.split(|&b| b == b'\n').collect();
    if pieces.len() > 1 && pieces.last().is_some_and(|l| l.is_empty()) {
        pieces.pop(); // the final newline ends the last line
    }
    let n = pieces.len();
    for (i, raw) in pieces.into_iter().enumerate() {
        let ln = i + 1;
        let line = match std::str::from_utf8(raw) {
            Ok(s) => s,
            Err(_) => {
                return Err(err(ln, &String::from_utf8_lossy(raw), "not valid UTF-8"));
            }
        };
        st.line(ln, line).map_err(|m| err(ln, line, &m))?;
    }
    st.prog.lines = n;
    st.prog.end = [st.pos[0], st.pos[1], st.pos[2]];
    Ok(st.prog)
}

fn err(line: usize, text: &str, msg: &str) -> ParseError {
    let t = text.trim_end_matches('\r');
    let text = if t.chars().count() > 200 {
        let cut: String = t.chars().take(200).collect();
        format!("{cut}...")
    } else {
        t.to_string()
    };
    ParseError {
        line,
        text,
        msg: msg.to_string(),
    }
}

struct State {
    prog: Program,
    pos: [f64; 4],
    abs_xyz: bool,
    abs_e: bool,
    units: f64,
    feed: f64,
    feature: Feature,
    width: Option<f64>,
    /// The open layer was opened by `;LAYER_CHANGE` and `;LAYER:n` may still name it.
    layer_nameable: bool,
}

/// Words of one command: value per letter (A..Z), None when absent.
struct Words {
    v: [Option<f64>; 26],
}

impl Words {
    fn get(&self, c: char) -> Option<f64> {
        self.v[(c as u8 - b'A') as usize]
    }
    fn has(&self, c: char) -> bool {
        self.get(c).is_some()
    }
}

/// Commands whose parameters are free text.
fn free_text(letter: char, num: f64) -> bool {
    letter == 'M'
        && matches!(
            num as i64,
            0 | 1 | 16 | 23 | 28 | 30 | 32 | 33 | 117 | 118 | 808 | 928
        )
}

fn parse_number(b: &[u8], i: &mut usize) -> Result<f64, String> {
    let start = *i;
    if *i < b.len() && (b[*i] == b'+' || b[*i] == b'-') {
        *i += 1;
    }
    let mut digits = 0;
    while *i < b.len() && b[*i].is_ascii_digit() {
        *i += 1;
        digits += 1;
    }
    if *i < b.len() && b[*i] == b'.' {
        *i += 1;
        while *i < b.len() && b[*i].is_ascii_digit() {
            *i += 1;
            digits += 1;
        }
    }
    if digits == 0 {
        return Err("expected a number".into());
    }
    if *i - start > 40 {
        return Err("number too long".into());
    }
    let s = std::str::from_utf8(&b[start..*i]).map_err(|_| "bad number".to_string())?;
    let v: f64 = s.parse().map_err(|_| format!("bad number `{s}`"))?;
    if !v.is_finite() {
        return Err(format!("number out of range `{s}`"));
    }
    Ok(v)
}

/// Split `code` (comments, N and checksum removed) into the command and its words.
fn tokenize(code: &str, strict: bool) -> Result<Option<(char, f64, Words)>, String> {
    let b = code.as_bytes();
    let mut i = 0;
    let skip_ws = |i: &mut usize| {
        while *i < b.len() && (b[*i] == b' ' || b[*i] == b'\t') {
            *i += 1;
        }
    };
    skip_ws(&mut i);
    if i >= b.len() {
        return Ok(None);
    }
    let letter = (b[i] as char).to_ascii_uppercase();
    if !matches!(letter, 'G' | 'M' | 'T') {
        return Err(format!(
            "expected a command (G, M or T), found `{}`",
            b[i] as char
        ));
    }
    i += 1;
    let num = parse_number(b, &mut i).map_err(|e| format!("command {letter}: {e}"))?;
    if num < 0.0 {
        return Err(format!("command {letter}{num} is negative"));
    }
    let mut words = Words { v: [None; 26] };
    if free_text(letter, num) {
        return Ok(Some((letter, num, words)));
    }
    loop {
        skip_ws(&mut i);
        if i >= b.len() {
            break;
        }
        let c = b[i];
        if !c.is_ascii_alphabetic() {
            if strict {
                return Err(format!("unexpected character `{}`", c as char));
            }
            break;
        }
        let w = c.to_ascii_uppercase() as char;
        i += 1;
        let v = match parse_number(b, &mut i) {
            Ok(v) => v,
            Err(e) => {
                if strict {
                    return Err(format!("word {w}: {e}"));
                }
                break;
            }
        };
        if i < b.len() && !(b[i] == b' ' || b[i] == b'\t' || b[i].is_ascii_alphabetic()) {
            if strict {
                return Err(format!("unexpected character `{}` after {w}", b[i] as char));
            }
            break;
        }
        let slot = &mut words.v[(w as u8 - b'A') as usize];
        if slot.is_some() {
            if strict {
                return Err(format!("word {w} given twice"));
            }
            continue;
        }
        *slot = Some(v);
    }
    Ok(Some((letter, num, words)))
}

/// Marlin's NEAR() for positions.
fn near(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-6
}

impl State {
    fn new() -> State {
        State {
            prog: Program::default(),
            pos: [0.0; 4],
            abs_xyz: true,
            abs_e: true,
            units: 1.0,
            feed: 1500.0,
            feature: Feature::Unknown,
            width: None,
            layer_nameable: false,
        }
    }

    fn open_layer(&mut self, index: Option<i64>, line: usize) {
        let index = index.unwrap_or(self.prog.layers.len() as i64);
        self.prog.layers.push(Layer {
            index,
            z: None,
            height: None,
            line,
            first_move: self.prog.moves.len(),
        });
    }

    fn comment(&mut self, c: &str, ln: usize) {
        let c = c.trim();
        if c == "LAYER_CHANGE" {
            self.open_layer(None, ln);
            self.layer_nameable = true;
            return;
        }
        if let Some((k, v)) = c.split_once(':') {
            let v = v.trim();
            match k {
                "LAYER" => {
                    let Ok(n) = v.parse::<i64>() else { return };
                    let reuse = self.layer_nameable
                        && self
                            .prog
                            .layers
                            .last()
                            .is_some_and(|l| l.first_move == self.prog.moves.len());
                    if reuse {
                        self.prog.layers.last_mut().unwrap().index = n;
                    } else {
                        self.open_layer(Some(n), ln);
                    }
                    self.layer_nameable = false;
                    return;
                }
                "Z" => {
                    if let (Ok(z), Some(l)) = (v.parse::<f64>(), self.prog.layers.last_mut())
                        && z.is_finite()
                    {
                        l.z = Some(z);
                    }
                    return;
                }
                "HEIGHT" => {
                    if let (Ok(h), Some(l)) = (v.parse::<f64>(), self.prog.layers.last_mut())
                        && h.is_finite()
                    {
                        l.height = Some(h);
                    }
                    return;
                }
                "TYPE" => {
                    self.feature = Feature::from_comment(v);
                    return;
                }
                "WIDTH" => {
                    self.width = v.parse::<f64>().ok().filter(|w| w.is_finite() && *w > 0.0);
                    return;
                }
                "PLACEMENT" => {
                    let mut p = [0.0; 3];
                    let mut ok = 0;
                    for w in v.split_whitespace() {
                        let (a, num) = w.split_at(w.chars().next().map_or(0, |c| c.len_utf8()));
                        let idx = match a {
                            "X" => 0,
                            "Y" => 1,
                            "Z" => 2,
                            _ => continue,
                        };
                        if let Ok(x) = num.parse::<f64>()
                            && x.is_finite()
                        {
                            p[idx] = x;
                            ok += 1;
                        }
                    }
                    if ok == 3 {
                        self.prog.placement = Some(p);
                    }
                    return;
                }
                _ => {}
            }
            let key_ok = !k.is_empty()
                && k.len() <= 40
                && k.chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == ' ');
            if key_ok && self.prog.layers.is_empty() {
                self.prog.header.push((k.trim().to_string(), v.to_string()));
            }
            return;
        }
        if let Some((k, v)) = c.split_once(" = ") {
            let k = k.trim();
            if !k.is_empty()
                && k.len() <= 64
                && k.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
            {
                self.prog.settings.push((k.to_string(), v.to_string()));
            }
        }
    }

    fn line(&mut self, ln: usize, raw: &str) -> Result<(), String> {
        let raw = raw.strip_suffix('\r').unwrap_or(raw);
        let (code_full, comment) = match raw.find(';') {
            Some(k) => (&raw[..k], Some(&raw[k + 1..])),
            None => (raw, None),
        };
        if let Some(c) = comment {
            self.comment(c, ln);
        }
        // Checksum: XOR of the bytes before '*'.
        let mut code = code_full;
        if let Some(star) = code.find('*') {
            let cs_text = code[star + 1..].trim();
            if cs_text.is_empty()
                || cs_text.len() > 3
                || !cs_text.bytes().all(|b| b.is_ascii_digit())
            {
                return Err(format!("bad checksum `*{cs_text}`"));
            }
            let want: u32 = cs_text.parse().map_err(|_| "bad checksum".to_string())?;
            let got = super::format::checksum(&code[..star]) as u32;
            if want != got {
                return Err(format!(
                    "checksum mismatch (line says {want}, bytes give {got})"
                ));
            }
            code = &code[..star];
        }
        // ( ) comments.
        let mut cleaned = String::new();
        let code: &str = if code.contains('(') || code.contains(')') {
            let mut depth = false;
            for ch in code.chars() {
                match ch {
                    '(' if !depth => depth = true,
                    ')' if depth => depth = false,
                    '(' | ')' => return Err("unbalanced parentheses".into()),
                    _ if !depth => cleaned.push(ch),
                    _ => {}
                }
            }
            if depth {
                return Err("unclosed `(` comment".into());
            }
            &cleaned
        } else {
            code
        };
        if code
            .bytes()
            .any(|b| b.is_ascii_control() && b != b'\t' || !b.is_ascii())
        {
            return Err("control or non-ASCII character in a command".into());
        }
        let mut code = code.trim();
        // Line number.
        if let Some(rest) = code.strip_prefix(['N', 'n']) {
            let digits = rest.bytes().take_while(|b| b.is_ascii_digit()).count();
            if digits == 0 {
                return Err("N without a line number".into());
            }
            code = rest[digits..].trim_start();
        }
        if code.is_empty() {
            return Ok(());
        }
        let sent = code.len() + NUMBERING_OVERHEAD;
        if sent > self.prog.max_sent_line.0 {
            self.prog.max_sent_line = (sent, ln);
        }
        // Which commands are read strictly: peek at the command word.
        let peek = tokenize(code, false)?;
        let Some((letter, num, _)) = peek else {
            return Ok(());
        };
        let n = num as i64;
        let whole = num.fract() == 0.0;
        let strict = whole
            && ((letter == 'G' && matches!(n, 0..=3 | 5 | 20 | 21 | 28 | 90..=92))
                || (letter == 'M' && matches!(n, 82 | 83)));
        if !strict {
            self.prog.counts.other += 1;
            return Ok(());
        }
        let (_, _, w) = tokenize(code, true)?.expect("non-empty");
        match (letter, n) {
            ('G', 0..=3) | ('G', 5) => self.motion(ln, n, &w),
            ('G', 20) => {
                self.units = 25.4;
                self.prog.counts.other += 1;
                Ok(())
            }
            ('G', 21) => {
                self.units = 1.0;
                self.prog.counts.other += 1;
                Ok(())
            }
            ('G', 28) => {
                let any = w.has('X') || w.has('Y') || w.has('Z');
                for (k, c) in ['X', 'Y', 'Z'].into_iter().enumerate() {
                    if !any || w.has(c) {
                        self.pos[k] = 0.0;
                    }
                }
                self.prog.counts.other += 1;
                Ok(())
            }
            ('G', 90) | ('G', 91) => {
                self.abs_xyz = n == 90;
                self.abs_e = n == 90;
                self.prog.counts.other += 1;
                Ok(())
            }
            ('G', 92) => {
                for (k, c) in ['X', 'Y', 'Z', 'E'].into_iter().enumerate() {
                    if let Some(v) = w.get(c) {
                        let v = v * self.units;
                        check_range(c, v)?;
                        self.pos[k] = v;
                    }
                }
                self.prog.counts.other += 1;
                Ok(())
            }
            ('M', 82) | ('M', 83) => {
                self.abs_e = n == 82;
                self.prog.counts.other += 1;
                Ok(())
            }
            _ => unreachable!("strict set"),
        }
    }

    fn motion(&mut self, ln: usize, g: i64, w: &Words) -> Result<(), String> {
        for c in ['X', 'Y', 'Z', 'I', 'J', 'P', 'Q', 'R', 'E'] {
            if let Some(v) = w.get(c) {
                check_range(c, v * self.units)?;
            }
        }
        if let Some(f) = w.get('F') {
            let f = f * self.units;
            if !(f > 0.0 && f <= MAX_FEED) {
                return Err(format!("feed F{f} out of range"));
            }
            self.feed = f;
        }
        let from = self.pos;
        let mut to = from;
        for (k, c) in ['X', 'Y', 'Z'].into_iter().enumerate() {
            if let Some(v) = w.get(c) {
                let v = v * self.units;
                to[k] = if self.abs_xyz { v } else { from[k] + v };
                check_range(c, to[k])?;
            }
        }
        let mut de = 0.0;
        if let Some(v) = w.get('E') {
            let v = v * self.units;
            if self.abs_e {
                de = v - from[3];
                to[3] = v;
            } else {
                de = v;
                to[3] = from[3] + v;
            }
            check_range('E', to[3])?;
        }
        let a = Point::new(from[0], from[1]);
        let b = Point::new(to[0], to[1]);
        let mut offsets = [0.0; 4];
        let (kind, path) = match g {
            0 | 1 => (
                if g == 0 {
                    MoveKind::Rapid
                } else {
                    MoveKind::Linear
                },
                if a != b {
                    Some(Segment::line(a, b))
                } else {
                    None
                },
            ),
            2 | 3 => {
                let cw = g == 2;
                if w.has('P') {
                    return Err("G2/G3 P (full circles) is not supported".into());
                }
                let ij = w.has('I') || w.has('J');
                let off = if let Some(r) = w.get('R') {
                    if ij {
                        return Err("G2/G3 mixes R with I/J".into());
                    }
                    let r = r * self.units;
                    r_offset(a, b, r, cw)
                } else {
                    Vec2::new(
                        w.get('I').unwrap_or(0.0) * self.units,
                        w.get('J').unwrap_or(0.0) * self.units,
                    )
                };
                if off.x == 0.0 && off.y == 0.0 {
                    return Err("G2/G3 needs a non-zero I/J or R".into());
                }
                offsets[0] = off.x;
                offsets[1] = off.y;
                match marlin_arc(a, b, off, cw) {
                    Some(arc) => (
                        if cw {
                            MoveKind::ArcCw
                        } else {
                            MoveKind::ArcCcw
                        },
                        Some(Segment::Arc(arc)),
                    ),
                    None => {
                        // Marlin returns without moving (angle or length too small): the
                        // position, E included, stays where it was.
                        if (to[2] - from[2]).abs() < 1e-4 {
                            self.count(g);
                            return Ok(());
                        }
                        (
                            if cw {
                                MoveKind::ArcCw
                            } else {
                                MoveKind::ArcCcw
                            },
                            None,
                        )
                    }
                }
            }
            5 => {
                let i = w.get('I').unwrap_or(0.0) * self.units;
                let j = w.get('J').unwrap_or(0.0) * self.units;
                let p = w.get('P').unwrap_or(0.0) * self.units;
                let q = w.get('Q').unwrap_or(0.0) * self.units;
                offsets = [i, j, p, q];
                let c = Cubic::new(a, a + Vec2::new(i, j), b + Vec2::new(p, q), b);
                let degenerate = c.p.iter().all(|p| *p == a);
                (
                    MoveKind::Bezier,
                    if degenerate {
                        None
                    } else {
                        Some(Segment::Cubic(c))
                    },
                )
            }
            _ => unreachable!(),
        };
        self.count(g);
        self.pos = to;
        let layer = self.prog.layers.len().checked_sub(1);
        self.prog.moves.push(Move {
            line: ln,
            kind,
            from: [from[0], from[1], from[2]],
            to: [to[0], to[1], to[2]],
            path,
            e: de,
            feed: self.feed,
            feature: self.feature,
            width: self.width,
            layer,
            offsets,
        });
        Ok(())
    }

    fn count(&mut self, g: i64) {
        let c: &mut Counts = &mut self.prog.counts;
        match g {
            0 => c.g0 += 1,
            1 => c.g1 += 1,
            2 => c.g2 += 1,
            3 => c.g3 += 1,
            _ => c.g5 += 1,
        }
    }
}

fn check_range(c: char, v: f64) -> Result<(), String> {
    let lim = if c == 'E' { MAX_E } else { MAX_COORD };
    if !v.is_finite() || v.abs() > lim {
        return Err(format!("{c}{v} out of range (|{c}| <= {lim})"));
    }
    Ok(())
}

/// Marlin's R form: the centre offset from the start.
fn r_offset(p1: Point, p2: Point, r: f64, cw: bool) -> Vec2 {
    if r == 0.0 || p1 == p2 {
        return Vec2::ZERO;
    }
    let d2 = (p2 - p1) * 0.5;
    let e = if cw ^ (r < 0.0) { -1.0 } else { 1.0 };
    let len = d2.hypot();
    let h2 = (r - len) * (r + len);
    let h = if h2 >= 0.0 { h2.sqrt() } else { 0.0 };
    let s = Vec2::new(-d2.y, d2.x);
    d2 + s / len * e * h
}

/// The arc Marlin's plan_arc follows from `a` with centre offset `off` towards `b`; None when it
/// does not move (zero angle, or under 0.0001 mm).
pub(crate) fn marlin_arc(a: Point, b: Point, off: Vec2, cw: bool) -> Option<Arc> {
    let center = a + off;
    let rvec = -off;
    let radius = rvec.hypot();
    let rt = b - center;
    let sweep = if near(a.x, b.x) && near(a.y, b.y) {
        if cw { -TAU } else { TAU }
    } else {
        let mut ang = (rvec.x * rt.y - rvec.y * rt.x).atan2(rvec.x * rt.x + rvec.y * rt.y);
        if ang == 0.0 {
            return None;
        }
        if ang > 0.0 && cw {
            ang -= TAU;
        } else if ang < 0.0 && !cw {
            ang += TAU;
        }
        ang
    };
    if radius * sweep.abs() < 1e-4 {
        return None;
    }
    Some(Arc::new(center, radius, rvec.y.atan2(rvec.x), sweep))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn g5_control_points_follow_marlin_signs() {
        // The note's check: from (0,0), G5 I0 J3 P0 Q-3 X1 Y1 has b1 = (0,3), b2 = (1,-2).
        let p = parse("G1 X0 Y0\nG5 I0 J3 P0 Q-3 X1 Y1 E1\n").unwrap();
        let Some(Segment::Cubic(c)) = p.moves[1].path else {
            panic!()
        };
        assert_eq!(c.p[1], Point::new(0.0, 3.0));
        assert_eq!(c.p[2], Point::new(1.0, -2.0));
        assert_eq!(p.counts.g5, 1);
    }

    #[test]
    fn arcs_full_circles_and_r_form() {
        let p =
            parse("G1 X10 Y0\nG3 X10 Y0 I-10 J0 E1\nG2 X0 Y10 I-10 J0\nG3 X10 Y0 R-10\n").unwrap();
        let Some(Segment::Arc(a)) = p.moves[1].path else {
            panic!()
        };
        assert!((a.sweep - TAU).abs() < 1e-12 && (a.radius - 10.0).abs() < 1e-12);
        let Some(Segment::Arc(b)) = p.moves[2].path else {
            panic!()
        };
        // Clockwise from angle 0 to angle 90 degrees: the long way, -270 degrees.
        assert!((b.sweep + 1.5 * std::f64::consts::PI).abs() < 1e-12);
        let Some(Segment::Arc(c)) = p.moves[3].path else {
            panic!()
        };
        // R < 0: over 180 degrees.
        assert!(c.sweep.abs() > std::f64::consts::PI);
        assert!((c.to() - Point::new(10.0, 0.0)).hypot() < 1e-9);
    }

    #[test]
    fn modes_units_and_g92() {
        let p = parse(
            "G21\nG90\nM83\nG1 X1 Y1 E0.5\nG92 E0\nM82\nG1 X2 E1\nG1 X3 E1.5\nG91\nG1 X1 E0.2\nG20\nG1 X1\n",
        )
        .unwrap();
        let e: Vec<f64> = p.moves.iter().map(|m| m.e).collect();
        assert_eq!(e, vec![0.5, 1.0, 0.5, 0.2, 0.0]);
        assert_eq!(p.moves[3].to[0], 4.0);
        assert!((p.moves[4].to[0] - 29.4).abs() < 1e-12);
    }

    #[test]
    fn checksums_line_numbers_and_comments() {
        let cmd = "N12 G1 X5 Y5";
        let cs = super::super::format::checksum(cmd);
        let p = parse(&format!("{cmd}*{cs} ; ok\nG1 (inline) X6\n")).unwrap();
        assert_eq!(p.moves.len(), 2);
        let e = parse(&format!("G28\n{cmd}*{}\n", cs ^ 1)).unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.msg.contains("checksum"));
        assert_eq!(e.text, format!("{cmd}*{}", cs ^ 1));
    }

    #[test]
    fn malformed_lines_are_clear_errors() {
        for (src, frag) in [
            ("G1 X1.2.3", "unexpected"),
            ("G1 X", "number"),
            ("G1 X1 X2", "twice"),
            ("G2 X1 Y1", "non-zero"),
            ("X10 Y10", "command"),
            ("G1 X99999999999", "range"),
            ("G1 F0 X1", "feed"),
            ("G1 X1 #", "unexpected"),
            ("G1 (X1", "unclosed"),
        ] {
            match parse(&format!("G28\n{src}\n")) {
                Err(e) => {
                    assert_eq!(e.line, 2, "{src}");
                    assert_eq!(e.text, src);
                    assert!(e.msg.contains(frag), "{src}: {}", e.msg);
                }
                Ok(_) => panic!("{src} parsed"),
            }
        }
        // No exponents in G-code: `X1e5` is X1 and E5.
        let p = parse("G1 X1e5\n").unwrap();
        assert_eq!((p.moves[0].to[0], p.moves[0].e), (1.0, 5.0));
        // Unknown commands and free text are fine.
        assert!(parse("M117 Printing 50% #1\nM862.3 P \"MK3S\"\nT0\nG4 S1\n").is_ok());
        assert!(parse_bytes(b"G1 X1\n\xff\xfe\n").unwrap_err().line == 2);
    }

    #[test]
    fn layers_from_either_slicer_style() {
        let p = parse(
            ";FLAVOR:Marlin\n;LAYER_CHANGE\n;Z:0.2\n;HEIGHT:0.2\n;LAYER:0\nG1 X1 E1\n;LAYER:1\nG1 X2 E1\n;LAYER_CHANGE\n;Z:0.6\nG1 X3 E1\n",
        )
        .unwrap();
        assert_eq!(p.layers.len(), 3);
        assert_eq!(p.layers[0].index, 0);
        assert_eq!(p.layers[0].z, Some(0.2));
        assert_eq!(p.layers[1].index, 1);
        assert_eq!(p.layers[2].z, Some(0.6));
        assert_eq!(p.header_value("FLAVOR"), Some("Marlin"));
        assert_eq!(p.layer_moves(1).len(), 1);
    }
}
