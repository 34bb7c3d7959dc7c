//! Shared by the serial tests: a print file generator and the exactly-once oracle.
#![allow(dead_code)]

use nurbslice::serial::faults::Rng;
use nurbslice::serial::host::ErrorKind;
use nurbslice::serial::job::{Job, JobOptions, Origin};
use nurbslice::serial::machine::repeat_is_harmless;
use nurbslice::serial::program::Program;
use nurbslice::serial::sim::SimRun;

/// A plausible print: heat, home, layers of extruding moves (absolute E, so every move is
/// distinct and changes the position), arcs, optional G5, fan, retractions, end code.
pub fn print_gcode(seed: u64, layers: usize, moves_per_layer: usize, g5: bool) -> String {
    let mut rng = Rng::new(seed);
    let mut s = String::new();
    s.push_str(";FLAVOR:Marlin\n;LAYER_COUNT:");
    s.push_str(&layers.to_string());
    s.push_str("\nM140 S60\nM104 S210\nM190 S60\nM109 S210\nG28\nG90\nM82\nG92 E0\n");
    s.push_str("G1 Z0.3 F600\nG1 X10 Y10 F6000 ; travel\n\n");
    let mut e = 0.0f64;
    let (mut x, mut y) = (10.0f64, 10.0f64);
    for layer in 0..layers {
        s.push_str(&format!(";LAYER:{layer}\n"));
        s.push_str(&format!("G1 Z{:.2} F600\n", 0.3 + 0.2 * layer as f64));
        if layer == 1 {
            s.push_str("M106 S255\n");
        }
        for k in 0..moves_per_layer {
            let nx = 10.0 + rng.unit() * 180.0;
            let ny = 10.0 + rng.unit() * 180.0;
            let d = ((nx - x).powi(2) + (ny - y).powi(2)).sqrt();
            e += d * 0.033;
            match (k % 7, g5) {
                (3, true) => s.push_str(&format!(
                    "G5 I{:.3} J{:.3} P{:.3} Q{:.3} X{nx:.3} Y{ny:.3} E{e:.5}\n",
                    (nx - x) / 3.0,
                    0.5,
                    -(nx - x) / 3.0,
                    -0.5
                )),
                (5, _) => {
                    // a half circle: centre midway, endpoint exact
                    let (cx, cy) = ((x + nx) / 2.0, (y + ny) / 2.0);
                    let (ex, ey) = (2.0 * cx - x, 2.0 * cy - y);
                    s.push_str(&format!(
                        "G2 X{ex:.3} Y{ey:.3} I{:.3} J{:.3} E{e:.5} ; arc\n",
                        cx - x,
                        cy - y
                    ));
                    x = ex;
                    y = ey;
                    continue;
                }
                (6, _) => {
                    e -= 0.8;
                    s.push_str(&format!("G1 E{e:.5} F2400\nG0 X{nx:.3} Y{ny:.3} F9000\n"));
                    e += 0.8;
                    s.push_str(&format!("G1 E{e:.5} F2400\n"));
                }
                _ => s.push_str(&format!("G1 X{nx:.3} Y{ny:.3} E{e:.5} F1800\n")),
            }
            x = nx;
            y = ny;
        }
    }
    s.push_str("M107\nM104 S0\nM140 S0\nG91\nG1 Z5 F600\nG90\nM84\n");
    s
}

pub fn program(text: &str) -> Program {
    Program::parse("test.gcode", text.as_bytes()).expect("test file parses")
}

pub fn job(text: &str, opts: &JobOptions) -> Job {
    Job::new(&program(text), opts).expect("job builds")
}

/// The oracle. Rebuilds the sequence of commands that had an effect on the printer, from the
/// emulator's executed list: numbered lines map to job lines (a line replaced by the host's
/// `M105` filler counts as nothing), unnumbered known commands other than the host's own probes
/// (`M105`, `M114`) are garbled lines Marlin ran unchecked. That sequence must be exactly the job's
/// lines in order, each once, up to some point; the point must be the end for a completed run,
/// and must agree with the resume line the host reported otherwise.
///
/// `inflation` is how far (in file commands) the reported resume line may be ahead of the first
/// command that did not run: plain `ok`s carry no line number, so a duplicated `ok` cannot be told
/// from a real one; pass the number of duplicated oks for plain-ok runs, 0 otherwise.
pub fn check(run: &SimRun, inflation: usize) -> Result<String, String> {
    let base = run.original.line_base;
    let original = &run.original.lines;
    let fin = &run.job.lines;
    let replaced: Vec<usize> = match &run.result {
        Ok(s) => s.stats.replaced.clone(),
        Err(e) => e.stats.replaced.clone(),
    };
    let mut effective: Vec<String> = Vec::new();
    let mut seq: Vec<usize> = Vec::new(); // job indices, in order of execution
    for e in run.link.printer.executed() {
        match e.n {
            Some(n) if n == base => continue, // the handshake's M110
            Some(n) if n > base => {
                let i = (n - base - 1) as usize;
                if i >= fin.len() {
                    return Err(format!("executed line N{n} beyond the job"));
                }
                if e.text != fin[i].text {
                    return Err(format!(
                        "N{n} ran `{}` but the job line is `{}`",
                        e.text, fin[i].text
                    ));
                }
                if replaced.contains(&i) {
                    continue;
                }
                seq.push(i);
                effective.push(fin[i].text.clone());
            }
            Some(n) => return Err(format!("a line numbered {n} below the job ran: `{}`", e.text)),
            None => {
                if !e.known || e.text == "M105" || e.text == "M114" {
                    continue;
                }
                // ran unchecked: it must be a garbled job line the host then replaced, or the
                // next line, when repeating it is harmless (the host sends it again)
                let next = seq.last().map_or(0, |&l| l + 1);
                let r = match replaced.iter().find(|&&r| original[r].text == e.text) {
                    Some(&r) => r,
                    None if next < original.len()
                        && original[next].text == e.text
                        && repeat_is_harmless(&e.text) =>
                    {
                        next
                    }
                    None => {
                        return Err(format!(
                            "`{}` ran unchecked (garbled line) and the host did not account for it",
                            e.text
                        ));
                    }
                };
                seq.push(r);
                effective.push(e.text.clone());
            }
        }
    }
    // A line the host could not place (the printer's position cannot tell whether it ran) is
    // sent again when repeating it changes nothing: such an immediate repeat is allowed.
    let mut harmless_repeats = 0;
    let mut k = 1;
    while k < seq.len() {
        let i = seq[k];
        let still = |a: [Option<f64>; 4], b: [Option<f64>; 4]| {
            (0..4).all(|j| match (a[j], b[j]) {
                (Some(x), Some(y)) => (x - y).abs() < 0.006,
                (None, None) => true,
                _ => false,
            })
        };
        let no_move = i > 0 && still(original[i - 1].pos_after, original[i].pos_after);
        if seq[k - 1] == i && no_move && repeat_is_harmless(&original[i].text) {
            seq.remove(k);
            effective.remove(k);
            harmless_repeats += 1;
        } else {
            k += 1;
        }
    }
    // exactly once, in order
    for (k, &i) in seq.iter().enumerate() {
        if i != k {
            let what = if seq[..k].contains(&i) {
                "twice"
            } else {
                "out of order"
            };
            return Err(format!(
                "job line {i} (`{}`) ran {what} at position {k}; sequence so far {:?}",
                original.get(i).map(|l| l.text.as_str()).unwrap_or("?"),
                &seq[..=k]
            ));
        }
        let want = if replaced.contains(&i) {
            &original[i].text
        } else {
            &fin[i].text
        };
        if &effective[k] != want {
            return Err(format!("job line {i}: ran `{}`, expected `{want}`", effective[k]));
        }
    }
    let ran = seq.len();
    let file_lines_ran: Vec<usize> = seq
        .iter()
        .filter_map(|&i| (fin[i].origin == Origin::File).then(|| fin[i].file_line.unwrap_or(0)))
        .collect();
    let first_not_run = fin[ran.min(fin.len())..]
        .iter()
        .find(|l| l.origin == Origin::File)
        .and_then(|l| l.file_line);
    match &run.result {
        Ok(s) => {
            if ran != fin.len() {
                return Err(format!(
                    "host reported {:?} but only {ran} of {} job lines ran",
                    s.outcome,
                    fin.len()
                ));
            }
            if let nurbslice::serial::host::Outcome::Stopped { resume_line } = &s.outcome {
                // every file line before the resume line ran, none after
                let expect = original
                    .iter()
                    .find(|l| l.origin == Origin::File && !file_lines_ran.contains(&l.file_line.unwrap_or(0)))
                    .and_then(|l| l.file_line);
                if *resume_line != expect {
                    return Err(format!("stopped: resume line {resume_line:?}, first not run {expect:?}"));
                }
            }
            Ok(format!("completed, {ran} lines, {harmless_repeats} harmless repeats"))
        }
        Err(e) => {
            match &e.resume {
                None => {
                    if !file_lines_ran.is_empty() && e.kind != ErrorKind::G5Unsupported {
                        // no resume line is only right when the whole file ran
                        if first_not_run.is_some() {
                            return Err(format!(
                                "error without resume line but file line {first_not_run:?} did not run: {}",
                                e.message
                            ));
                        }
                    }
                    if e.kind == ErrorKind::G5Unsupported && !file_lines_ran.is_empty() {
                        return Err("G5 refusal after file lines ran".into());
                    }
                }
                Some(h) => {
                    let Some(first) = first_not_run else {
                        return Err(format!("resume line {} but every file line ran", h.line));
                    };
                    // the resume line may be earlier than the first line not run only within the
                    // range it declares as sent-but-unconfirmed
                    if h.line > first {
                        let ahead = original
                            .iter()
                            .filter(|l| {
                                l.origin == Origin::File
                                    && l.file_line.is_some_and(|f| f >= first && f < h.line)
                            })
                            .count();
                        if ahead > inflation {
                            return Err(format!(
                                "resume line {} but file line {first} never ran ({ahead} lines skipped): {}",
                                h.line, e.message
                            ));
                        }
                    }
                    if h.line < first {
                        let last_ran = file_lines_ran.last().copied().unwrap_or(0);
                        match h.sent_until {
                            Some(u) if u >= last_ran => {}
                            _ => {
                                return Err(format!(
                                    "resume line {} but lines up to {last_ran} ran and the host \
                                     declared sent-unconfirmed only up to {:?}: {}",
                                    h.line, h.sent_until, e.message
                                ));
                            }
                        }
                    }
                }
            }
            if e.message.is_empty() {
                return Err("empty error message".into());
            }
            Ok(format!("stopped ({:?}) after {ran} lines: {}", e.kind, e.message))
        }
    }
}
