//! Shared by the STEP mutation test and the fuzz-regression replay: run one (possibly damaged)
//! STEP text through the loader and the slicer, and classify what happened.

#![allow(dead_code)]

use nurbslice::slice::{SliceOptions, Slicer};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Longest one input may take: 10 s in release builds (what the suite is sized for); an
/// unoptimised build is given ten times as long.
pub const LIMIT: std::time::Duration =
    std::time::Duration::from_secs(if cfg!(debug_assertions) { 100 } else { 10 });

/// Panics raised anywhere in the process since the hook was installed (caught or not).
pub static PANICS: AtomicUsize = AtomicUsize::new(0);
/// The last few panic messages with their locations.
pub static PANIC_MSGS: Mutex<Vec<String>> = Mutex::new(Vec::new());

thread_local! {
    /// Set while the library runs on this thread.
    static QUIET: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Count panics instead of printing them: a library that panics internally (and catches it)
/// would otherwise spray messages on stderr, which is itself a defect to count.
/// Panics of the test itself (its assertions) still print.
pub fn install_quiet_hook() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !QUIET.with(|q| q.get()) {
            return default(info);
        }
        PANICS.fetch_add(1, Ordering::SeqCst);
        let loc = info
            .location()
            .map(|l| format!("{}:{}", l.file(), l.line()))
            .unwrap_or_default();
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        if let Ok(mut v) = PANIC_MSGS.lock()
            && v.len() < 64
        {
            v.push(format!("{loc}: {msg}"));
        }
    }));
}

#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Outcome {
    /// Loaded and every probed layer sliced (or was empty).
    Sliced,
    /// Loaded, but no probed layer has a contour (or the model has no z range).
    Empty,
    /// Loaded; a layer gave an error (named).
    SliceError(String),
    /// The loader refused the file with this kind of error.
    LoadError(String),
}

/// What one input did.
#[derive(Debug)]
pub struct Run {
    pub outcome: Outcome,
    /// Messages that name neither an entity ('#') nor a line ('line').
    pub vague: Vec<String>,
    /// Panics raised inside the library during this run (caught by its own catch_unwind).
    pub internal_panics: usize,
    /// A panic that escaped the library (message).
    pub escaped: Option<String>,
    /// Errors whose text says "internal failure".
    pub internal_failures: Vec<String>,
    pub layers: usize,
    /// Contours found over all probed layers.
    pub contours: usize,
}

fn names_place(msg: &str) -> bool {
    msg.contains('#') || msg.contains("line")
}

/// Error kind for statistics: the message with numbers, ids and quoted text removed.
pub fn kind_of(msg: &str) -> String {
    // Drop "path: " and "entity #n (line l): " prefixes and the entity type.
    let mut s = msg.to_string();
    if let Some(i) = s.find("): ") {
        s = s[i + 3..].to_string();
    } else if let Some(i) = s.rfind("#")
        && let Some(j) = s[i..].find(": ")
    {
        s = s[i + j + 2..].to_string();
    }
    let mut out = String::new();
    let mut prev_space = false;
    let mut quote = false;
    for c in s.chars() {
        if c == '\'' {
            quote = !quote;
            continue;
        }
        if quote {
            continue;
        }
        let c = if c.is_ascii_digit() || c == '-' || c == '.' || c == '#' {
            'N'
        } else {
            c
        };
        if c == 'N' && out.ends_with('N') {
            continue;
        }
        if c == ' ' {
            if prev_space {
                continue;
            }
            prev_space = true;
        } else {
            prev_space = false;
        }
        out.push(c);
    }
    out.chars().take(70).collect()
}

/// Load `text` and, if it loads, slice it at a few heights; nothing that happens escapes.
pub fn load_and_slice(text: &str, name: &str, layers: usize) -> Run {
    let before = PANICS.load(Ordering::SeqCst);
    let mut run = Run {
        outcome: Outcome::Sliced,
        vague: Vec::new(),
        internal_panics: 0,
        escaped: None,
        internal_failures: Vec::new(),
        layers: 0,
        contours: 0,
    };
    QUIET.with(|q| q.set(true));
    let r = catch_unwind(AssertUnwindSafe(|| {
        let mut vague = Vec::new();
        let mut internal = Vec::new();
        let mut sliced_layers = 0;
        let mut contours = 0;
        let outcome = match nurbslice::step::load_str(text, name) {
            Err(e) => {
                let msg = e.to_string();
                if !names_place(&e.error.to_string()) {
                    vague.push(msg.clone());
                }
                if msg.contains("internal failure") {
                    internal.push(msg.clone());
                }
                Outcome::LoadError(kind_of(&e.error.to_string()))
            }
            Ok(model) => {
                for w in &model.warnings {
                    if !names_place(w) {
                        vague.push(format!("warning: {w}"));
                    }
                }
                let slicer = Slicer::new(&model);
                let (lo, hi) = slicer.z_range();
                let mut outcome = Outcome::Sliced;
                if lo.is_finite() && hi.is_finite() && hi >= lo {
                    let opts = SliceOptions::default();
                    for k in 0..layers {
                        let z = lo + (hi - lo) * (k as f64 + 0.37) / layers as f64;
                        sliced_layers += 1;
                        match slicer.section(z, &opts) {
                            Ok(s) => contours += s.iter().map(|s| s.contours.len()).sum::<usize>(),
                            Err(e) => {
                                let msg = e.to_string();
                                if !names_place(&msg) {
                                    vague.push(msg.clone());
                                }
                                if msg.contains("internal failure") {
                                    internal.push(msg.clone());
                                }
                                outcome = Outcome::SliceError(kind_of(&e.message));
                            }
                        }
                    }
                }
                if outcome == Outcome::Sliced && contours == 0 {
                    outcome = Outcome::Empty;
                }
                outcome
            }
        };
        (outcome, vague, internal, sliced_layers, contours)
    }));
    QUIET.with(|q| q.set(false));
    match r {
        Ok((o, v, i, l, c)) => {
            run.contours = c;
            run.outcome = o;
            run.vague = v;
            run.internal_failures = i;
            run.layers = l;
        }
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            run.escaped = Some(msg);
            run.outcome = Outcome::LoadError("escaped panic".into());
        }
    }
    run.internal_panics =
        PANICS.load(Ordering::SeqCst) - before - usize::from(run.escaped.is_some());
    run
}

/// `load_and_slice` on a thread of its own, given at most `limit`: Err when it runs over (the
/// thread is left behind; the test fails anyway).
pub fn load_and_slice_within(
    text: String,
    name: String,
    layers: usize,
    limit: std::time::Duration,
) -> Result<(Run, f64), String> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let t = std::time::Instant::now();
        let run = load_and_slice(&text, &name, layers);
        let _ = tx.send((run, t.elapsed().as_secs_f64() * 1e3));
    });
    rx.recv_timeout(limit)
        .map_err(|_| format!("still running after {limit:?}"))
}

/// Problems with one run: escaped or internal panics, vague messages, over 10 s.
pub fn problems(run: &Run, ms: f64) -> Vec<String> {
    let mut bad = Vec::new();
    if let Some(m) = &run.escaped {
        bad.push(format!("panic escaped: {m}"));
    }
    if run.internal_panics > 0 || !run.internal_failures.is_empty() {
        bad.push(format!(
            "{} internal panic(s): {:?}",
            run.internal_panics, run.internal_failures
        ));
    }
    for v in &run.vague {
        bad.push(format!("names no entity or line: {v}"));
    }
    if ms > LIMIT.as_secs_f64() * 1e3 {
        bad.push(format!("took {ms:.0} ms (limit {LIMIT:?})"));
    }
    bad
}
