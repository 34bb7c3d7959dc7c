//! The numbered line format of the host protocol: `N<n> <command>*<checksum>`.
//!
//! Marlin (Marlin/src/gcode/queue.cpp) checks that `n` is the last line number + 1, then XORs every
//! byte before the last `*` and compares with the decimal number after it. Its line buffer holds
//! `MAX_CMD_SIZE - 1` = 95 characters; anything longer is cut, the checksum with it.

/// Longest line (without the newline) Marlin keeps whole: `MAX_CMD_SIZE` (96) - 1.
pub const MAX_LINE: usize = 95;

/// XOR of all bytes: the checksum Marlin computes over everything before the `*`.
pub fn checksum(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0u8, |a, b| a ^ b)
}

/// The text of a numbered line without its newline: `N<n> <command>*<checksum>`.
pub fn numbered(n: i64, command: &str) -> String {
    let body = format!("N{n} {command}");
    let cs = checksum(body.as_bytes());
    format!("{body}*{cs}")
}
