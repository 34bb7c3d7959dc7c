//! What the host will send, numbered and checked before anything goes out.
//!
//! A job is: an optional `G5` probe (a G5 with no parameters: Marlin's G5 then moves from the
//! current position to the current position with zero control offsets, which moves and extrudes
//! nothing; a firmware without BEZIER_CURVE_SUPPORT answers `Unknown command`), the resume prelude
//! when starting from a line (re-heat, restore position, E, modes, fan, feed rate), the file's
//! commands, and a final `M105` sentinel whose acceptance proves that the firmware took every
//! line before it. The Ctrl-C stop sequence (followed by another `M105` sentinel) is appended
//! when it is needed.
//!
//! Line `i` of the job is sent as `N<base + 1 + i>`; the handshake sets `M110 N<base>`. Every
//! line, with that number and its checksum, must fit Marlin's 95 characters: a longer one is
//! refused here, naming the file line, before anything is sent.

use crate::serial::machine::{MachineState, is_heat_wait};
use crate::serial::program::{Program, ProgramError};
use crate::serial::wire::{MAX_LINE, numbered};

/// Where a job line comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Origin {
    /// The parameterless G5 that tests BEZIER_CURVE_SUPPORT.
    G5Probe,
    /// Resume prelude (`--from-line`).
    Prelude,
    /// A command of the file.
    File,
    /// The final `M105`.
    Sentinel,
    /// Safe-stop sequence after Ctrl-C.
    Stop,
}

/// One line of the job.
#[derive(Clone, Debug, PartialEq)]
pub struct JobLine {
    pub text: String,
    pub origin: Origin,
    /// File line of a [`Origin::File`] command.
    pub file_line: Option<usize>,
    pub layer: Option<i64>,
    /// Logical X Y Z E after this line (unknown axes `None`).
    pub pos_after: [Option<f64>; 4],
    /// M109 / M190 and friends: long waits with temperature lines.
    pub heat_wait: bool,
    /// Running it twice in a row leaves the printer as running it once (settings, set-points,
    /// absolute moves: the second is a move to where the head already is). A relative move
    /// (G91, or E under M83) is not.
    pub repeat_harmless: bool,
}

/// How to build a job.
#[derive(Clone, Debug)]
pub struct JobOptions {
    /// `M110 N<line_base>`; the first line is `line_base + 1`. Non-zero so that a printer that
    /// restarted (and so expects line 1) can never accept one of this job's lines.
    pub line_base: i64,
    /// Probe G5 support first (when the file has G5 and `--force` is not given).
    pub g5_probe: bool,
    /// Start from this file line (1-based), with a resume prelude.
    pub from_line: Option<usize>,
    /// Commands run first when resuming (for example `G28 X Y` after a power cycle).
    pub resume_prelude: Vec<String>,
    /// Z clearance above the highest printed Z when moving back into position, mm.
    pub resume_lift: f64,
    /// Sent after Ctrl-C once the firmware has finished its buffer.
    pub stop_gcode: Vec<String>,
}

/// Default safe-stop sequence: wait for the moves, heaters and fan off, lift Z 10 mm.
pub const DEFAULT_STOP: &str = "M400|M104 S0|M140 S0|M107|G91|G1 Z10 F600|G90";

impl Default for JobOptions {
    fn default() -> Self {
        JobOptions {
            line_base: 100,
            g5_probe: false,
            from_line: None,
            resume_prelude: Vec::new(),
            resume_lift: 2.0,
            stop_gcode: split_sequence(DEFAULT_STOP),
        }
    }
}

/// Split a `|`- or newline-separated command sequence.
pub fn split_sequence(s: &str) -> Vec<String> {
    s.split(['|', '\n'])
        .map(|c| c.split(';').next().unwrap_or("").trim().to_string())
        .filter(|c| !c.is_empty())
        .collect()
}

/// A numbered, checked job.
#[derive(Clone, Debug)]
pub struct Job {
    pub name: String,
    pub line_base: i64,
    pub lines: Vec<JobLine>,
    pub stop: Vec<String>,
    /// Number of file commands in the job.
    pub file_commands: usize,
    /// Layer count for progress, if known.
    pub layer_count: Option<i64>,
    /// The file line the job starts at.
    pub start_line: usize,
    /// G5 commands in the part of the file sent.
    pub g5_count: usize,
}

fn num(v: f64) -> String {
    let s = format!("{v:.5}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

/// The commands that put a printer back into the state `st` describes.
pub fn resume_prelude(st: &MachineState, opts: &JobOptions) -> Vec<String> {
    let mut out: Vec<String> = opts.resume_prelude.clone();
    if let Some(t) = st.tool {
        out.push(format!("T{t}"));
    }
    let single = st.hotends.len() == 1 && st.hotends[0].0 == st.tool.unwrap_or(0);
    let hot = |w: &str, t: u32, s: f64| {
        if single {
            format!("{w} S{}", num(s))
        } else {
            format!("{w} T{t} S{}", num(s))
        }
    };
    if st.bed > 0.0 {
        out.push(format!("M140 S{}", num(st.bed)));
    }
    for &(t, s) in st.hotends.iter().filter(|h| h.1 > 0.0) {
        out.push(hot("M104", t, s));
    }
    if st.bed > 0.0 {
        out.push(format!("M190 S{}", num(st.bed)));
    }
    for &(t, s) in st.hotends.iter().filter(|h| h.1 > 0.0) {
        out.push(hot("M109", t, s));
    }
    out.push("G21".into());
    out.push("G90".into());
    out.push("M82".into());
    let [x, y, z, e] = st.pos;
    if let Some(mz) = st.max_z {
        out.push(format!("G0 Z{} F600", num(mz + opts.resume_lift)));
    }
    match (x, y) {
        (Some(x), Some(y)) => out.push(format!("G0 X{} Y{} F6000", num(x), num(y))),
        (Some(x), None) => out.push(format!("G0 X{} F6000", num(x))),
        (None, Some(y)) => out.push(format!("G0 Y{} F6000", num(y))),
        (None, None) => {}
    }
    if let Some(z) = z {
        out.push(format!("G0 Z{} F600", num(z)));
    }
    if let Some(e) = e {
        out.push(format!("G92 E{}", num(e)));
    }
    if st.rel_xyz {
        out.push("G91".into());
        if !st.rel_e {
            out.push("M82".into());
        }
    } else if st.rel_e {
        out.push("M83".into());
    }
    if st.inches {
        out.push("G20".into());
    }
    match st.fan {
        Some(f) if f > 0.0 => out.push(format!("M106 S{}", num(f))),
        Some(_) => out.push("M107".into()),
        None => {}
    }
    for (_, s) in &st.settings {
        out.push(s.clone());
    }
    if let Some(f) = st.feed {
        out.push(format!("G1 F{}", num(f)));
    }
    out
}

impl Job {
    /// Build and check a job.
    pub fn new(program: &Program, opts: &JobOptions) -> Result<Job, ProgramError> {
        let err = |line: usize, message: String| ProgramError {
            name: program.name.clone(),
            line,
            message,
        };
        let first = match opts.from_line {
            None => 0,
            Some(l) if l == 0 || l > program.total_lines.max(1) => {
                return Err(err(
                    0,
                    format!(
                        "--from-line {l} is outside the file (lines 1 to {})",
                        program.total_lines
                    ),
                ));
            }
            Some(l) => program
                .first_at_or_after(l)
                .ok_or_else(|| err(l, "there is no command on or after this line".to_string()))?,
        };
        let mut st = MachineState::new();
        for c in &program.commands[..first] {
            st.apply(&c.text);
        }
        let resume_state = st.clone();
        let mut lines = Vec::new();
        let mut push = |text: String, origin: Origin, file_line, layer, st: &mut MachineState| {
            let repeat_harmless = st.repeat_harmless(&text);
            st.apply(&text);
            lines.push(JobLine {
                repeat_harmless,
                heat_wait: is_heat_wait(&text),
                text,
                origin,
                file_line,
                layer,
                pos_after: st.pos,
            });
        };
        let rest = &program.commands[first..];
        let g5_count = rest
            .iter()
            .filter(|c| crate::serial::program::is_g5(&c.text))
            .count();
        if opts.g5_probe && g5_count > 0 {
            push("G5".into(), Origin::G5Probe, None, None, &mut st);
        }
        if opts.from_line.is_some() {
            for t in resume_prelude(&resume_state, opts) {
                push(t, Origin::Prelude, None, None, &mut st);
            }
        }
        for c in rest {
            push(c.text.clone(), Origin::File, Some(c.line), c.layer, &mut st);
        }
        push("M105".into(), Origin::Sentinel, None, None, &mut st);
        let job = Job {
            name: program.name.clone(),
            line_base: opts.line_base,
            stop: opts.stop_gcode.clone(),
            file_commands: rest.len(),
            layer_count: program.layer_count,
            start_line: rest.first().map_or(1, |c| c.line),
            g5_count,
            lines,
        };
        for (i, l) in job.lines.iter().enumerate() {
            let wire = numbered(job.n_of(i), &l.text);
            if wire.len() > MAX_LINE {
                let what = match l.origin {
                    Origin::File => String::new(),
                    Origin::Prelude => " (resume prelude)".to_string(),
                    _ => " (sender line)".to_string(),
                };
                return Err(err(
                    l.file_line.unwrap_or(0),
                    format!(
                        "this line{what} is {} characters once numbered (`{wire}`); Marlin keeps \
                         only {MAX_LINE} (MAX_CMD_SIZE 96), cuts the rest with the checksum and \
                         then asks for the line again forever. Nothing was sent. Shorten it \
                         (fewer decimals, drop unneeded words).",
                        wire.len()
                    ),
                ));
            }
        }
        let max_n = job.n_of(job.lines.len() + job.stop.len() + 1);
        for s in &job.stop {
            let wire = numbered(max_n, s);
            if wire.len() > MAX_LINE {
                return Err(err(
                    0,
                    format!(
                        "stop sequence command `{s}` is too long once numbered ({} > {MAX_LINE} characters)",
                        wire.len()
                    ),
                ));
            }
        }
        Ok(job)
    }

    /// The line number job line `i` is sent with.
    pub fn n_of(&self, i: usize) -> i64 {
        self.line_base + 1 + i as i64
    }

    /// The exact bytes of job line `i` (with newline).
    pub fn wire(&self, i: usize) -> String {
        let mut w = numbered(self.n_of(i), &self.lines[i].text);
        w.push('\n');
        w
    }

    /// Append the stop sequence and a final `M105` after the first `upto` lines (dropping lines
    /// not yet sent).
    pub fn truncate_and_stop(&mut self, upto: usize) {
        // The state at the cut, to know where the stop moves go.
        let mut st = MachineState::new();
        for l in &self.lines[..upto.min(self.lines.len())] {
            st.apply(&l.text);
        }
        self.lines.truncate(upto);
        // The stop sequence, then a sentinel `M105` as at the end of a job: its `ok T:` cannot be
        // a duplicated or stray bare `ok`, so its acceptance proves the whole sequence was taken.
        let stop = self.stop.iter().map(|s| (s.clone(), Origin::Stop));
        for (s, origin) in stop.chain([("M105".to_string(), Origin::Sentinel)]) {
            let repeat_harmless = st.repeat_harmless(&s);
            st.apply(&s);
            self.lines.push(JobLine {
                repeat_harmless,
                heat_wait: is_heat_wait(&s),
                text: s,
                origin,
                file_line: None,
                layer: None,
                pos_after: st.pos,
            });
        }
    }

    /// Index of the first file command at or after job line `i`, with its file line.
    pub fn file_line_from(&self, i: usize) -> Option<usize> {
        self.lines[i.min(self.lines.len())..]
            .iter()
            .find(|l| l.origin == Origin::File)
            .and_then(|l| l.file_line)
    }
}
