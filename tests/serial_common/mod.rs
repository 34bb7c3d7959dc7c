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
    print_gcode_e(seed, layers, moves_per_layer, g5, false)
}

/// As [`print_gcode`], with relative extrusion (M83, as PrusaSlicer writes) when `rel_e`.
pub fn print_gcode_e(
    seed: u64,
    layers: usize,
    moves_per_layer: usize,
    g5: bool,
    rel_e: bool,
) -> String {
    let mut rng = Rng::new(seed);
    let mut s = String::new();
    s.push_str(";FLAVOR:Marlin\n;LAYER_COUNT:");
    s.push_str(&layers.to_string());
    s.push_str("\nM140 S60\nM104 S210\nM190 S60\nM109 S210\nG28\nG90\n");
    s.push_str(if rel_e { "M83\n" } else { "M82\n" });
    s.push_str("G92 E0\n");
    s.push_str("G1 Z0.3 F600\nG1 X10 Y10 F6000 ; travel\n\n");
    let mut e = 0.0f64;
    let mut last_e = 0.0f64;
    let mut ev = |e: f64| -> String {
        let v = if rel_e { e - last_e } else { e };
        last_e = e;
        format!("{v:.5}")
    };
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
                    "G5 I{:.3} J{:.3} P{:.3} Q{:.3} X{nx:.3} Y{ny:.3} E{}\n",
                    (nx - x) / 3.0,
                    0.5,
                    -(nx - x) / 3.0,
                    -0.5,
                    ev(e)
                )),
                (5, _) => {
                    // a half circle: centre midway, endpoint exact
                    let (cx, cy) = ((x + nx) / 2.0, (y + ny) / 2.0);
                    let (ex, ey) = (2.0 * cx - x, 2.0 * cy - y);
                    s.push_str(&format!(
                        "G2 X{ex:.3} Y{ey:.3} I{:.3} J{:.3} E{} ; arc\n",
                        cx - x,
                        cy - y,
                        ev(e)
                    ));
                    x = ex;
                    y = ey;
                    continue;
                }
                (6, _) => {
                    e -= 0.8;
                    s.push_str(&format!(
                        "G1 E{} F2400\nG0 X{nx:.3} Y{ny:.3} F9000\n",
                        ev(e)
                    ));
                    e += 0.8;
                    s.push_str(&format!("G1 E{} F2400\n", ev(e)));
                }
                _ => s.push_str(&format!("G1 X{nx:.3} Y{ny:.3} E{} F1800\n", ev(e))),
            }
            x = nx;
            y = ny;
        }
    }
    s.push_str("M107\nM104 S0\nM140 S0\nG91\nG1 Z5 F600\nG90\nM84\n");
    s
}

/// True when `a` is `b` with exactly one bit flipped.
pub fn one_bit_from(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .map(|(x, y)| (x ^ y).count_ones())
            .sum::<u32>()
            == 1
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
    let replaced_text: Vec<(usize, String)> = match &run.result {
        Ok(s) => s.stats.replaced.clone(),
        Err(e) => e.stats.replaced.clone(),
    };
    let replaced: Vec<usize> = replaced_text.iter().map(|r| r.0).collect();
    let was = |i: usize| -> &str {
        replaced_text
            .iter()
            .find(|r| r.0 == i)
            .map(|r| r.1.as_str())
            .unwrap_or_else(|| fin.get(i).map_or("", |l| l.text.as_str()))
    };
    // the text each job line had before any replacement
    let original_texts: Vec<String> = (0..fin.len()).map(|i| was(i).to_string()).collect();
    let declared_unconfirmed = |i: usize| -> bool {
        let (Err(e), Some(f)) = (&run.result, fin[i].file_line) else {
            return false;
        };
        e.resume
            .as_ref()
            .is_some_and(|h| h.line <= f && h.sent_until.is_some_and(|u| u >= f))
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
                let is_replaced = replaced.contains(&i);
                if is_replaced && e.text == original_texts[i] {
                    // it ran under its number after all (accepted before the host's check):
                    // the filler sent later under the same number was then refused
                    seq.push(i);
                    effective.push(original_texts[i].clone());
                    continue;
                }
                if e.text != fin[i].text {
                    return Err(format!(
                        "N{n} ran `{}` but the job line is `{}`",
                        e.text, fin[i].text
                    ));
                }
                if is_replaced {
                    continue; // the filler
                }
                seq.push(i);
                effective.push(fin[i].text.clone());
            }
            Some(n) => {
                return Err(format!(
                    "a line numbered {n} below the job ran: `{}`",
                    e.text
                ));
            }
            None => {
                let code = nurbslice::serial::program::command_code(&e.text);
                if seq.is_empty() && e.text == format!("M110 N{base}") {
                    // the handshake, its `N` garbled into `n`: run unchecked, it sets the same
                    // line number as the numbered one (the host sends M110 only before the job)
                    continue;
                }
                if !e.known
                    || code == Some(('M', 105))
                    || code == Some(('M', 114))
                    || one_bit_from(&e.text, "M114")
                {
                    // nothing happened, or the host's own queries (one may arrive garbled: an
                    // unnumbered M114 is not checked; none of its one-bit neighbours moves)
                    continue;
                }
                // ran unchecked: it must be a garbled job line the host then replaced, or the
                // next line, when repeating it is harmless (the host sends it again)
                let next = seq.last().map_or(0, |&l| l + 1);
                // (several job lines may have the same text: the next one in order first)
                let replaced_as = |r: usize| replaced.contains(&r) && original_texts[r] == e.text;
                let r = match (next < fin.len() && replaced_as(next))
                    .then_some(next)
                    .or_else(|| {
                        replaced
                            .iter()
                            .copied()
                            .find(|&r| replaced_as(r) && !seq.contains(&r))
                    }) {
                    Some(r) => r,
                    None if next < fin.len()
                        && original_texts[next] == e.text
                        && fin[next].repeat_harmless =>
                    {
                        next
                    }
                    // the next line, garbled, ran in order, and the run stopped (port gone, ...)
                    // before the host could find out: fine if the host declared it sent but
                    // unconfirmed (checked with the resume line below, like a numbered line
                    // that ran without its `ok`)
                    None if next < fin.len()
                        && original_texts[next] == e.text
                        && declared_unconfirmed(next) =>
                    {
                        next
                    }
                    // a garbled retransmission of the line that just ran under its number (the
                    // host went back to a line the firmware already had, which it does only for
                    // lines harmless to repeat): an immediate repeat, removed below as harmless
                    None if seq.last().is_some_and(|&l| {
                        original_texts[l] == e.text && fin[l].repeat_harmless
                    }) =>
                    {
                        next - 1
                    }
                    None => {
                        // A garbled line that Marlin ran unchecked ahead of lines it was still
                        // missing (window mode): no host can prevent that. Acceptable only when
                        // it cannot matter (a setting repeated later in its place).
                        let harmless_setting = fin.iter().any(|l| {
                            l.text == e.text
                                && l.repeat_harmless
                                && !nurbslice::serial::program::command_code(&l.text)
                                    .is_some_and(|c| matches!(c, ('G', 0..=5)))
                        });
                        if harmless_setting {
                            continue;
                        }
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
        let no_move = i > 0 && still(fin[i - 1].pos_after, fin[i].pos_after);
        let harmless =
            fin[i].repeat_harmless || (no_move && repeat_is_harmless(&original_texts[i]));
        if seq[k - 1] == i && harmless {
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
                original_texts.get(i).map(|t| t.as_str()).unwrap_or("?"),
                &seq[..=k]
            ));
        }
        let want = &original_texts[i];
        if &effective[k] != want {
            return Err(format!(
                "job line {i}: ran `{}`, expected `{want}`",
                effective[k]
            ));
        }
    }
    let ran = seq.len();
    let file_lines_ran: Vec<usize> = seq
        .iter()
        .filter(|&&i| fin[i].origin == Origin::File)
        .map(|&i| fin[i].file_line.unwrap_or(0))
        .collect();
    let first_not_run = fin[ran.min(fin.len())..]
        .iter()
        .find(|l| l.origin == Origin::File)
        .and_then(|l| l.file_line);
    match &run.result {
        Ok(s) => {
            // The final M105 sentinel does nothing on the printer: whether it ran under its
            // number or garbled (unchecked, answered the same way) changes nothing printed.
            let sentinel_only = ran + 1 == fin.len()
                && fin
                    .last()
                    .is_some_and(|l| l.origin == Origin::Sentinel && l.text == "M105");
            if ran != fin.len() && !sentinel_only {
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
                    .find(|l| {
                        l.origin == Origin::File
                            && !file_lines_ran.contains(&l.file_line.unwrap_or(0))
                    })
                    .and_then(|l| l.file_line);
                if *resume_line != expect {
                    return Err(format!(
                        "stopped: resume line {resume_line:?}, first not run {expect:?}"
                    ));
                }
            }
            Ok(format!(
                "completed, {ran} lines, {harmless_repeats} harmless repeats"
            ))
        }
        Err(e) => {
            match &e.resume {
                None => {
                    if !file_lines_ran.is_empty() && e.kind != ErrorKind::G5Unsupported {
                        // no resume line is only right when the whole file ran (or, with
                        // duplicated plain oks, when at most `inflation` file lines did not)
                        let not_run = first_not_run.map_or(0, |f| {
                            original
                                .iter()
                                .filter(|l| {
                                    l.origin == Origin::File && l.file_line.is_some_and(|x| x >= f)
                                })
                                .count()
                        });
                        if first_not_run.is_some() && not_run > inflation {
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
                        // fine if the host declared those lines sent but unconfirmed
                        let last_ran = file_lines_ran.last().copied().unwrap_or(0);
                        if h.sent_until.is_some_and(|u| u >= last_ran) && h.line <= last_ran {
                            return Ok(format!(
                                "stopped ({:?}) after {ran} lines, the rest ran from the buffer",
                                e.kind
                            ));
                        }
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
            Ok(format!(
                "stopped ({:?}) after {ran} lines: {}",
                e.kind, e.message
            ))
        }
    }
}
