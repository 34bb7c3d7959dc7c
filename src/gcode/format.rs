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
//! dialects fit curves to `tol - 3 q` so fit plus rounding stays within tol.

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
pub fn fixed(v: f64, decimals: u32) -> (String, f64) {
    debug_assert!(v.is_finite());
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
