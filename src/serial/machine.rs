//! What a printer's state is after a run of G-code: position, modes, temperatures, fan, tool.
//!
//! Used to resume a print from a given line (re-heat, restore X Y Z and E, modes and feed rate)
//! and by the host to tell, from the printer's reported position, whether a garbled line ran.
//! Positions are logical millimetres (what `M114` reports and `G92` sets); `None` means unknown
//! (before the first move of that axis, or after homing it).

/// The parameters of a command after its first word: `G1 X10 E-2` -> [('X', Some(10)), ('E', Some(-2))].
/// A letter without a number (`G28 X`) gives `None`.
pub fn params(cmd: &str) -> Vec<(char, Option<f64>)> {
    let mut out = Vec::new();
    let mut chars = cmd.chars().peekable();
    while let Some(c) = chars.next() {
        if !c.is_ascii_alphabetic() {
            continue;
        }
        let mut num = String::new();
        while let Some(&d) = chars.peek() {
            if d.is_ascii_digit() || d == '.' || d == '-' || d == '+' {
                num.push(d);
                chars.next();
            } else {
                break;
            }
        }
        let v = num.parse::<f64>().ok().filter(|v| v.is_finite());
        out.push((c.to_ascii_uppercase(), v));
    }
    if !out.is_empty() {
        out.remove(0); // the command word
    }
    out
}

fn param(p: &[(char, Option<f64>)], letter: char) -> Option<f64> {
    p.iter().find(|(c, _)| *c == letter).and_then(|(_, v)| *v)
}

fn has(p: &[(char, Option<f64>)], letter: char) -> bool {
    p.iter().any(|(c, _)| *c == letter)
}

/// Printer state reconstructed from G-code.
#[derive(Clone, Debug, PartialEq)]
pub struct MachineState {
    /// Logical X, Y, Z, E in mm.
    pub pos: [Option<f64>; 4],
    /// G91 in force for X Y Z.
    pub rel_xyz: bool,
    /// E relative (M83, or G91).
    pub rel_e: bool,
    /// G20 in force.
    pub inches: bool,
    /// Last F, in the file's units per minute.
    pub feed: Option<f64>,
    /// Hotend targets by tool, °C.
    pub hotends: Vec<(u32, f64)>,
    /// Bed target, °C.
    pub bed: f64,
    /// Fan speed 0..255, if set.
    pub fan: Option<f64>,
    /// Active tool, if selected.
    pub tool: Option<u32>,
    /// Highest known Z reached, mm.
    pub max_z: Option<f64>,
    /// Last acceleration / speed / flow / pressure-advance settings, by command word.
    pub settings: Vec<(String, String)>,
}

impl Default for MachineState {
    fn default() -> Self {
        MachineState {
            pos: [None; 4],
            rel_xyz: false,
            rel_e: false,
            inches: false,
            feed: None,
            hotends: Vec::new(),
            bed: 0.0,
            fan: None,
            tool: None,
            max_z: None,
            settings: Vec::new(),
        }
    }
}

/// Commands whose last occurrence is replayed on resume.
const SETTINGS: [&str; 7] = ["M201", "M203", "M204", "M205", "M220", "M221", "M900"];

impl MachineState {
    pub fn new() -> MachineState {
        MachineState::default()
    }

    /// Apply one command (without comment or line number).
    pub fn apply(&mut self, cmd: &str) {
        let Some((letter, code)) = crate::serial::program::command_code(cmd) else {
            return;
        };
        let p = params(cmd);
        let unit = if self.inches { 25.4 } else { 1.0 };
        match (letter, code) {
            ('G', 0..=3) | ('G', 5) => {
                for (i, axis) in ['X', 'Y', 'Z', 'E'].into_iter().enumerate() {
                    if let Some(v) = param(&p, axis) {
                        let rel = if i == 3 { self.rel_e } else { self.rel_xyz };
                        self.pos[i] = if rel {
                            self.pos[i].map(|c| c + v * unit)
                        } else {
                            Some(v * unit)
                        };
                    }
                }
                if let Some(f) = param(&p, 'F') {
                    self.feed = Some(f);
                }
                if let Some(z) = self.pos[2] {
                    self.max_z = Some(self.max_z.map_or(z, |m| m.max(z)));
                }
            }
            ('G', 20) => self.inches = true,
            ('G', 21) => self.inches = false,
            ('G', 28) => {
                let any = ['X', 'Y', 'Z'].iter().any(|&a| has(&p, a));
                for (i, axis) in ['X', 'Y', 'Z'].into_iter().enumerate() {
                    if !any || has(&p, axis) {
                        self.pos[i] = None;
                    }
                }
            }
            ('G', 90) => {
                self.rel_xyz = false;
                self.rel_e = false;
            }
            ('G', 91) => {
                self.rel_xyz = true;
                self.rel_e = true;
            }
            ('G', 92) => {
                let any = ['X', 'Y', 'Z', 'E'].iter().any(|&a| has(&p, a));
                for (i, axis) in ['X', 'Y', 'Z', 'E'].into_iter().enumerate() {
                    if !any {
                        self.pos[i] = Some(0.0);
                    } else if has(&p, axis) {
                        self.pos[i] = Some(param(&p, axis).unwrap_or(0.0) * unit);
                    }
                }
            }
            ('M', 82) => self.rel_e = false,
            ('M', 83) => self.rel_e = true,
            ('M', 104) | ('M', 109) => {
                let tool = param(&p, 'T').map(|t| t as u32).or(self.tool).unwrap_or(0);
                if let Some(t) = param(&p, 'S').or_else(|| param(&p, 'R')) {
                    match self.hotends.iter_mut().find(|(k, _)| *k == tool) {
                        Some(h) => h.1 = t,
                        None => {
                            self.hotends.push((tool, t));
                            self.hotends.sort_by_key(|h| h.0);
                        }
                    }
                }
            }
            ('M', 140) | ('M', 190) => {
                if let Some(t) = param(&p, 'S').or_else(|| param(&p, 'R')) {
                    self.bed = t;
                }
            }
            ('M', 106) => {
                if param(&p, 'P').unwrap_or(0.0) == 0.0 {
                    self.fan = Some(param(&p, 'S').unwrap_or(255.0));
                }
            }
            ('M', 107) => {
                if param(&p, 'P').unwrap_or(0.0) == 0.0 {
                    self.fan = Some(0.0);
                }
            }
            ('T', n) => self.tool = Some(n),
            _ => {
                let word = format!("{letter}{code}");
                if SETTINGS.contains(&word.as_str()) {
                    match self.settings.iter_mut().find(|(k, _)| *k == word) {
                        Some(s) => s.1 = cmd.to_string(),
                        None => self.settings.push((word, cmd.to_string())),
                    }
                }
            }
        }
    }
}

impl MachineState {
    /// True when running `cmd` twice in a row, in this state, leaves the printer as running it
    /// once: [`repeat_is_harmless`] commands, except moves that are relative on an axis they
    /// name (G91 for X Y Z, M83 or G91 for E).
    pub fn repeat_harmless(&self, cmd: &str) -> bool {
        if !repeat_is_harmless(cmd) {
            return false;
        }
        match crate::serial::program::command_code(cmd) {
            Some(('G', 0..=3)) | Some(('G', 5)) => {
                let p = params(cmd);
                let xyz = ['X', 'Y', 'Z'].iter().any(|&a| has(&p, a));
                let e = has(&p, 'E');
                let code = crate::serial::program::command_code(cmd);
                // Run again from its own end point, an arc starts and ends at the same point:
                // Marlin draws a full circle around a centre offset by I J from there. A G5 with
                // control offsets draws a loop back to where it is. Neither is a no-op, even
                // with absolute coordinates.
                let arc = matches!(code, Some(('G', 2 | 3)));
                let loop_curve =
                    code == Some(('G', 5)) && ['I', 'J', 'P', 'Q'].iter().any(|&a| has(&p, a));
                !((xyz && self.rel_xyz) || (e && self.rel_e) || arc || loop_curve)
            }
            _ => true,
        }
    }
}

/// True for commands that wait for a heater (their answer can take minutes, with temperature lines).
pub fn is_heat_wait(cmd: &str) -> bool {
    matches!(
        crate::serial::program::command_code(cmd),
        Some(('M', 109)) | Some(('M', 190)) | Some(('M', 191)) | Some(('M', 116))
    )
}

/// True when running the command a second time leaves the printer as it was after the first:
/// settings, absolute set-points, waits, re-homing. (Moves are judged by their positions, not
/// here: an absolute move to where the head already is qualifies, a relative one does not.)
pub fn repeat_is_harmless(cmd: &str) -> bool {
    match crate::serial::program::command_code(cmd) {
        Some(('G', c)) => matches!(c, 0..=5 | 10 | 11 | 17..=21 | 28 | 90 | 91 | 92),
        Some(('M', c)) => matches!(
            c,
            17 | 18
                | 73
                | 82
                | 83
                | 84
                | 104..=107
                | 109
                | 114
                | 115
                | 117
                | 118
                | 140
                | 141
                | 155
                | 190
                | 191
                | 201
                | 203..=209
                | 220
                | 221
                | 400
                | 900
        ),
        Some(('T', _)) => true,
        _ => false,
    }
}
