//! What the firmware says, line by line.
//!
//! Lines are cut at `\n` or `\r`, capped at [`MAX_REPLY`] bytes (the rest of an over-long line is
//! dropped) and decoded lossily, so binary garbage from a wrong baud rate or a noisy cable is just
//! an unrecognised line.

/// Longest reply line kept, bytes.
pub const MAX_REPLY: usize = 512;

/// Temperatures from `T:210.00 /210.00 B:60.00 /60.00` (current / target).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Temps {
    pub hotend: Option<(f64, f64)>,
    pub bed: Option<(f64, f64)>,
}

/// One line from the firmware.
#[derive(Clone, Debug, PartialEq)]
pub enum Reply {
    /// `ok`, with the ADVANCED_OK fields `N` (line), `P` (planner free), `B` (queue free) when
    /// present, and whether it carried temperatures (the answer to M105).
    Ok {
        n: Option<i64>,
        p: Option<i64>,
        b: Option<i64>,
        temps: Option<Temps>,
    },
    /// `Resend: n` (Marlin) or `rs n` (other firmware).
    Resend(i64),
    /// `Error:...`; `fatal` for a halted printer (kill, thermal protection, stop).
    Error { text: String, fatal: bool },
    /// `echo:busy: processing` (or paused for user / input).
    Busy,
    /// `start`: the firmware has just booted.
    Start,
    /// `wait`: Marlin's NO_TIMEOUTS idle report: nothing queued, nothing arriving.
    Wait,
    /// A temperature report without `ok` (auto-report, or the once-a-second line of M109/M190).
    /// `waiting` when it has the `W:` field heater waits print.
    Temperature { temps: Temps, waiting: bool },
    /// `echo:Unknown command: "..."`, with the command.
    Unknown(String),
    /// `X:.. Y:.. Z:.. E:..` from M114.
    Position([f64; 4]),
    /// `//action:...` for the host.
    Action(String),
    /// Anything else (echo lines, banners, garbage).
    Other(String),
}

fn number_after(text: &str, key: &str) -> Option<f64> {
    let i = text.find(key)?;
    let rest = text[i + key.len()..].trim_start();
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == '+'))
        .unwrap_or(rest.len());
    rest[..end].parse::<f64>().ok().filter(|v| v.is_finite())
}

/// Temperatures in a line, if it has ` T:` or ` B:` fields.
pub fn parse_temps(text: &str) -> Option<Temps> {
    let padded = format!(" {text}");
    let pair = |key: &str| -> Option<(f64, f64)> {
        let i = padded.find(key)?;
        let rest = &padded[i + key.len()..];
        let cur = number_after(rest, "")?;
        let mut toks = rest.split_whitespace();
        let first = toks.next().unwrap_or("");
        let target_text = match first.split_once('/') {
            Some((_, t)) => Some(t),
            None => toks.next().and_then(|t| t.strip_prefix('/')),
        };
        let target = target_text
            .and_then(|t| t.parse::<f64>().ok())
            .filter(|v| v.is_finite())
            .unwrap_or(0.0);
        Some((cur, target))
    };
    let t = Temps {
        hotend: pair(" T:").or_else(|| pair(" T0:")),
        bed: pair(" B:"),
    };
    (t.hotend.is_some() || t.bed.is_some()).then_some(t)
}

fn strict_int(s: &str) -> Option<i64> {
    let s = s.trim();
    if s.is_empty() || !s.chars().all(|c| c.is_ascii_digit()) {
        return None;
    }
    s.parse().ok()
}

/// Parse one line (without its end-of-line).
pub fn parse(line: &str) -> Reply {
    let t = line.trim();
    let lower = t.to_ascii_lowercase();
    if t == "ok" || lower.starts_with("ok ") {
        let rest = &t[2..];
        let mut n = None;
        let mut p = None;
        let mut b = None;
        for tok in rest.split_whitespace() {
            let mut ch = tok.chars();
            let key = ch.next();
            let val = ch.as_str();
            let int = if !val.is_empty() && val.chars().all(|c| c.is_ascii_digit() || c == '-') {
                val.parse::<i64>().ok()
            } else {
                None
            };
            match (key, int) {
                (Some('N'), Some(v)) => n = Some(v),
                (Some('P'), Some(v)) => p = Some(v),
                (Some('B'), Some(v)) => b = Some(v),
                _ => {}
            }
        }
        let temps = if rest.contains("T:") || rest.contains("B:") {
            parse_temps(rest)
        } else {
            None
        };
        return Reply::Ok { n, p, b, temps };
    }
    for prefix in ["resend:", "rs "] {
        if let Some(rest) = lower.strip_prefix(prefix) {
            let rest = rest.trim_start();
            let rest = rest.strip_prefix('n').unwrap_or(rest);
            return match strict_int(rest) {
                Some(v) => Reply::Resend(v),
                None => Reply::Other(t.to_string()),
            };
        }
    }
    if lower.starts_with("error:") || lower.starts_with("!!") {
        let fatal = [
            "halted",
            "kill",
            "stopped",
            "thermal",
            "maxtemp",
            "mintemp",
            "heating failed",
            "runaway",
        ]
        .iter()
        .any(|k| lower.contains(k));
        return Reply::Error {
            text: t.to_string(),
            fatal,
        };
    }
    if lower.starts_with("echo:busy:") || lower == "busy: processing" {
        return Reply::Busy;
    }
    if t == "start" {
        return Reply::Start;
    }
    if t == "wait" {
        return Reply::Wait;
    }
    if let Some(i) = t.find("Unknown command:") {
        let rest = t[i + "Unknown command:".len()..].trim();
        let cmd = rest.trim_matches('"').to_string();
        return Reply::Unknown(cmd);
    }
    if let Some(rest) = t.strip_prefix("//action:") {
        return Reply::Action(rest.trim().to_string());
    }
    // M114: `X:10.00 Y:5.00 Z:0.20 E:3.00 Count X:...` (also found after garbage on the line)
    if let Some(i) = t.find("X:") {
        let p = &t[i..];
        if p.contains(" Y:")
            && p.contains(" Z:")
            && p.contains(" E:")
            && !lower.starts_with("ok")
            && let (Some(x), Some(y), Some(z), Some(e)) = (
                number_after(p, "X:"),
                number_after(p, " Y:"),
                number_after(p, " Z:"),
                number_after(p, " E:"),
            )
        {
            return Reply::Position([x, y, z, e]);
        }
    }
    if (t.starts_with("T:") || t.starts_with("T0:") || t.starts_with("B:"))
        && let Some(temps) = parse_temps(t)
    {
        return Reply::Temperature {
            temps,
            waiting: t.contains(" W:"),
        };
    }
    Reply::Other(t.to_string())
}

/// Splits a byte stream into lines with bounded memory.
#[derive(Debug, Default)]
pub struct LineReader {
    buf: Vec<u8>,
    overflow: bool,
}

impl LineReader {
    pub fn new() -> LineReader {
        LineReader::default()
    }

    /// Feed bytes; complete non-empty lines are appended to `out`.
    pub fn feed(&mut self, bytes: &[u8], out: &mut Vec<String>) {
        for &b in bytes {
            if b == b'\n' || b == b'\r' {
                if !self.buf.is_empty() {
                    out.push(String::from_utf8_lossy(&self.buf).into_owned());
                }
                self.buf.clear();
                self.overflow = false;
            } else if self.buf.len() < MAX_REPLY {
                self.buf.push(b);
            } else {
                self.overflow = true;
            }
        }
    }
}
