//! A G-code file as the host streams it: the commands with their file line numbers.
//!
//! Comments are removed the way Marlin removes them (from `;` to the end of the line), blank lines
//! dropped, line numbers and checksums a previous host left in the file removed, `M110` dropped (the
//! host owns the numbering). Layer markers in comments (`;LAYER:n` from Cura and our writer,
//! `;LAYER_CHANGE` from PrusaSlicer) are kept as the layer of each command.

use std::fmt;
use std::path::Path;

/// One command of the file.
#[derive(Clone, Debug, PartialEq)]
pub struct Command {
    /// 1-based line number in the file.
    pub line: usize,
    /// The command without comment, surrounding blanks, line number or checksum.
    pub text: String,
    /// Layer index from the last layer marker before it, if any.
    pub layer: Option<i64>,
}

/// A parsed G-code file.
#[derive(Clone, Debug, Default)]
pub struct Program {
    /// File name used in messages.
    pub name: String,
    pub commands: Vec<Command>,
    /// Number of lines in the file.
    pub total_lines: usize,
    /// `;LAYER_COUNT:` if the file has it, else the number of layers seen.
    pub layer_count: Option<i64>,
    /// Number of G5 (cubic Bezier) commands.
    pub g5_count: usize,
    /// Non-fatal remarks (dropped M110, ...).
    pub warnings: Vec<String>,
}

/// Why a file cannot be streamed.
#[derive(Debug, Clone, PartialEq)]
pub struct ProgramError {
    pub name: String,
    /// 1-based line, 0 when the whole file is concerned.
    pub line: usize,
    pub message: String,
}

impl fmt::Display for ProgramError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.name, self.message)
        } else {
            write!(f, "{}:{}: {}", self.name, self.line, self.message)
        }
    }
}

impl std::error::Error for ProgramError {}

/// First word of a command split into letter (upper case) and integer code: `G1` -> ('G', 1).
pub fn command_code(text: &str) -> Option<(char, u32)> {
    let mut chars = text.trim_start().chars();
    let letter = chars.next()?.to_ascii_uppercase();
    let rest = chars.as_str();
    let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    if digits.is_empty() {
        return None;
    }
    Some((letter, digits.parse().ok()?))
}

/// True for a G5 (cubic Bezier) command.
pub fn is_g5(text: &str) -> bool {
    command_code(text) == Some(('G', 5))
}

impl Program {
    /// Read and parse a file.
    pub fn from_file(path: &Path) -> Result<Program, ProgramError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| ProgramError {
            name: name.clone(),
            line: 0,
            message: format!("cannot read the file: {e}"),
        })?;
        Program::parse(&name, &bytes)
    }

    /// Parse G-code bytes; `name` is used in messages.
    pub fn parse(name: &str, bytes: &[u8]) -> Result<Program, ProgramError> {
        let mut prog = Program {
            name: name.to_string(),
            ..Program::default()
        };
        let err = |line: usize, message: String| ProgramError {
            name: name.to_string(),
            line,
            message,
        };
        let mut layer: Option<i64> = None;
        let mut layer_changes: i64 = 0;
        let mut layers_seen: i64 = 0;
        let mut dropped_m110 = 0usize;
        let mut lines = bytes.split(|&b| b == b'\n').peekable();
        let mut number = 0usize;
        while let Some(raw) = lines.next() {
            if lines.peek().is_none() && raw.is_empty() {
                break; // final newline
            }
            number += 1;
            let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
            let (code, comment) = match raw.iter().position(|&b| b == b';') {
                Some(i) => (&raw[..i], Some(&raw[i + 1..])),
                None => (raw, None),
            };
            if let Some(c) = comment {
                let c = String::from_utf8_lossy(c);
                let c = c.trim();
                if let Some(v) = c.strip_prefix("LAYER:") {
                    if let Ok(v) = v.trim().parse::<i64>() {
                        layer = Some(v);
                        layers_seen += 1;
                    }
                } else if c == "LAYER_CHANGE" {
                    layer = Some(layer_changes);
                    layer_changes += 1;
                    layers_seen += 1;
                } else if let Some(v) = c.strip_prefix("LAYER_COUNT:") {
                    prog.layer_count = v.trim().parse().ok();
                }
            }
            if let Some(&b) = code
                .iter()
                .find(|&&b| (b < 0x20 && b != b'\t' && b != b'\r') || b == 0x7f)
            {
                return Err(err(
                    number,
                    format!("control character 0x{b:02x} in a command: this is not G-code text"),
                ));
            }
            if code.contains(&b'\\') {
                return Err(err(
                    number,
                    "a backslash in a command: Marlin treats it as an escape and drops it, so the \
                     checksum cannot be made to match on every firmware version; remove it"
                        .to_string(),
                ));
            }
            let text = std::str::from_utf8(code)
                .map_err(|_| err(number, "the command is not valid UTF-8 text".to_string()))?;
            let text = strip_number_and_checksum(text.trim());
            if text.is_empty() || text == "%" {
                continue;
            }
            if command_code(text) == Some(('M', 110)) {
                dropped_m110 += 1;
                continue;
            }
            if is_g5(text) {
                prog.g5_count += 1;
            }
            prog.commands.push(Command {
                line: number,
                text: text.to_string(),
                layer,
            });
        }
        prog.total_lines = number;
        if prog.layer_count.is_none() && layers_seen > 0 {
            prog.layer_count = Some(layers_seen);
        }
        if dropped_m110 > 0 {
            prog.warnings.push(format!(
                "{name}: dropped {dropped_m110} M110 command(s): the sender numbers the lines itself"
            ));
        }
        Ok(prog)
    }

    /// Index of the first command on or after file line `line`.
    pub fn first_at_or_after(&self, line: usize) -> Option<usize> {
        self.commands.iter().position(|c| c.line >= line)
    }
}

/// Remove a leading `N<digits>` and a trailing `*<digits>` left by a previous host.
fn strip_number_and_checksum(text: &str) -> &str {
    let Some(rest) = text.strip_prefix('N') else {
        return text;
    };
    let digits = rest.len() - rest.trim_start_matches(|c: char| c.is_ascii_digit()).len();
    if digits == 0 {
        return text;
    }
    let mut t = rest[digits..].trim_start();
    if let Some(star) = t.rfind('*') {
        let tail = &t[star + 1..];
        if !tail.is_empty() && tail.chars().all(|c| c.is_ascii_digit()) {
            t = t[..star].trim_end();
        }
    }
    t
}
