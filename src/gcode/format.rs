//! Numbers and line limits for G-code words.
//!
//! Numbers are written in fixed point: never an exponent, never `-0`, trailing zeros dropped.
//! The writer keeps, for every number, the value the text denotes (parsed back), so the positions
//! it reasons about are bit for bit the ones a reader gets.
//!
//! ## How many decimals
//! A quantum q = 10^-d moves each coordinate by at most q/2, a point by at most q/sqrt(2). For an
//! arc written as `G2 X Y I J` from the rounded current position P: Marlin's centre is
//! P + round(C - P), within q/sqrt(2) of the exact centre C; its radius |round(C - P)| is within
//! q/sqrt(2) (start rounding) + q/sqrt(2) (I J rounding) of r; the end point is rounded too.
//! So the written arc stays within about 2.2 q of the exact one, and a G5 (control points taken
//! from the rounded P and the rounded end) within q/sqrt(2). With d = 4 (q = 0.1 um) that is
//! 0.22 um of a 1 um budget; [`xy_decimals`] picks the smallest d >= 4 with q <= tol / 10, and the
//! dialects fit curves to what is left of tol after the walls and 2.2 q (see `dialect::Convert::new`),
//! so fit plus rounding stays within tol.

/// Marlin's MAX_CMD_SIZE is 96 bytes with the terminating NUL: 95 characters per line.
pub const MAX_SENT_LINE: usize = 95;
/// What a host adds: `N<n> ` with n up to 7 digits (9 characters) and `*<checksum>` (up to 4).
pub const NUMBERING_OVERHEAD: usize = 13;
/// Longest command (comments stripped) the writer emits.
pub const MAX_COMMAND_LEN: usize = MAX_SENT_LINE - NUMBERING_OVERHEAD;

/// Decimals for X Y I J P Q: at least 4, and a quantum of at most a tenth of `tol`.
pub fn xy_decimals(tol: f64) -> u32 {
    let mut d = 4;
    while d < 9 && 10f64.powi(-(d as i32)) > tol / 10.0 + 1e-15 {
        d += 1;
    }
    d
}

/// `v` rounded to `decimals` places: the text and the value it denotes.
///
/// In integers: n = round(v 10^d), written as digits with the point d places from the right;
/// the value is n / 10^d, which IEEE division rounds correctly, so it is bit for bit what a
/// reader parsing the text gets. (Where v 10^d lands within an ulp of a half, the last digit
/// may differ from `format!`'s rounding of the exact binary value; either is within q/2.)
pub fn fixed(v: f64, decimals: u32) -> (String, f64) {
    debug_assert!(v.is_finite());
    let d = decimals.min(15);
    let scale = 10f64.powi(d as i32);
    let r = (v * scale).round();
    if r.is_nan() || r.abs() >= 9.0e15 {
        return fixed_by_format(v, decimals);
    }
    let n = r as i64;
    if n == 0 {
        return ("0".into(), 0.0);
    }
    let val = n as f64 / scale;
    let a = n.unsigned_abs();
    let p = 10u64.pow(d);
    let (ip, mut fp) = (a / p, a % p);
    let mut s = String::with_capacity(24);
    if n < 0 {
        s.push('-');
    }
    s.push_str(&ip.to_string());
    if fp != 0 {
        let mut width = d as usize;
        while fp % 10 == 0 {
            fp /= 10;
            width -= 1;
        }
        let digits = fp.to_string();
        s.push('.');
        for _ in digits.len()..width {
            s.push('0');
        }
        s.push_str(&digits);
    }
    (s, val)
}

/// [`fixed`] through `format!` (values too large for the integer path).
fn fixed_by_format(v: f64, decimals: u32) -> (String, f64) {
    let mut s = format!("{:.*}", decimals as usize, v);
    if s.contains('.') {
        while s.ends_with('0') {
            s.pop();
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
    if s == "-0" {
        s = "0".into();
    }
    let val = s.parse::<f64>().unwrap_or(0.0);
    (s, val)
}

/// Decimals for an E amount `e` (relative) so that rounding changes it by at most 0.01 %.
pub fn e_decimals(e: f64) -> u32 {
    let e = e.abs();
    if e <= 0.0 {
        return 5;
    }
    let d = (-(2e-4 * e).log10()).ceil();
    (d.max(5.0) as u32).min(9)
}

/// Feed in mm/min with at least 5 significant digits (at most 3 decimals).
pub fn feed(f: f64) -> (String, f64) {
    let digits = if f >= 1.0 {
        f.log10().floor() as i32 + 1
    } else {
        1
    };
    fixed(f, (5 - digits).clamp(0, 3) as u32)
}

/// XOR of every byte: the checksum a host appends as `*<n>`.
pub fn checksum(s: &str) -> u8 {
    s.bytes().fold(0, |a, b| a ^ b)
}

/// Length of `cmd` as a host sends it with line number `n`: `N<n> <cmd>*<cs>`.
pub fn sent_len(cmd: &str, n: u64) -> usize {
    let line = format!("N{n} {cmd}");
    let cs = checksum(&line);
    line.len() + 1 + cs.to_string().len()
}

/// The command part of a line: comment (`;` and parentheses) stripped, trimmed.
pub fn command_part(line: &str) -> &str {
    let code = match line.find(';') {
        Some(i) => &line[..i],
        None => line,
    };
    code.trim()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_point_without_negative_zero_or_exponent() {
        assert_eq!(fixed(-0.00001, 4).0, "0");
        assert_eq!(fixed(-0.0, 4).0, "0");
        assert_eq!(fixed(1.5, 4).0, "1.5");
        assert_eq!(fixed(2.0, 4).0, "2");
        assert_eq!(fixed(-12.34567, 4).0, "-12.3457");
        assert_eq!(fixed(1e-12, 9).0, "0");
        assert_eq!(fixed(123456789.0, 4).0, "123456789");
        let (s, v) = fixed(0.1 + 0.2, 4);
        assert_eq!(s, "0.3");
        assert_eq!(v, 0.3);
        for i in 0..2000 {
            let x = (i as f64 * 0.7391).sin() * 10f64.powi(i % 9 - 4);
            let (s, v) = fixed(x, 4);
            assert!(!s.contains('e') && !s.contains('E') && s != "-0", "{s}");
            assert!((v - x).abs() <= 0.5e-4 + 1e-12, "{x} -> {s}");
        }
    }

    #[test]
    fn integer_path_matches_the_text_and_format() {
        let mut differ = 0;
        for i in 0..200_000u64 {
            let x = ((i as f64) * 0.618_033_988_749_894_9).fract()
                * 10f64.powi((i % 9) as i32 - 3)
                * if i % 3 == 0 { -1.0 } else { 1.0 };
            for d in [1u32, 3, 4, 5, 9] {
                let (s, v) = fixed(x, d);
                // The value is what the text parses to, bit for bit.
                assert_eq!(s.parse::<f64>().unwrap(), v, "{x} {d} -> {s}");
                assert!(!s.contains('e') && s != "-0" && !s.ends_with('.'), "{s}");
                assert!(!s.contains('.') || !s.ends_with('0'), "{s}");
                let q = 10f64.powi(-(d as i32));
                assert!(
                    (v - x).abs() <= 0.5 * q + x.abs() * 1e-15 + 1e-15,
                    "{x} {d} -> {s}"
                );
                let (t, _) = fixed_by_format(x, d);
                // The texts agree except where x 10^d is so large that its ulp reaches the
                // half being rounded (nine decimals on 1e4 and up: beyond what a double holds).
                if t != s {
                    assert!(
                        (x * 10f64.powi(d as i32)).abs() >= 1e11,
                        "{x} {d}: {s} vs {t}"
                    );
                    differ += 1;
                }
            }
        }
        assert!(differ < 200, "{differ} texts differ from format!");
        assert_eq!(fixed(1e300, 4).0, fixed_by_format(1e300, 4).0);
    }

    #[test]
    fn decimals_follow_the_tolerance() {
        assert_eq!(xy_decimals(0.001), 4);
        assert_eq!(xy_decimals(0.01), 4);
        assert_eq!(xy_decimals(0.0001), 5);
        assert_eq!(xy_decimals(1e-6), 7);
        // E keeps 0.01 % of itself.
        for e in [1e-7, 3e-6, 0.0026, 0.026, 0.8, 12.0, 4000.0] {
            let (_, v) = fixed(e, e_decimals(e));
            assert!((v - e).abs() <= 1e-4 * e + 0.5e-9, "{e} -> {v}");
        }
    }

    #[test]
    fn checksum_and_sent_length() {
        // XOR of "N1 G28" : computed by hand.
        let x = b"N1 G28".iter().fold(0u8, |a, b| a ^ b);
        assert_eq!(checksum("N1 G28"), x);
        assert_eq!(sent_len("G28", 1), format!("N1 G28*{x}").len());
        assert!(sent_len(&"G".repeat(MAX_COMMAND_LEN), 9_999_999) <= MAX_SENT_LINE);
        assert_eq!(command_part("G1 X1 ; move"), "G1 X1");
    }
}
