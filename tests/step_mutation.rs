//! Seeded mutation test of the STEP loader and the slicer behind it: thousands of damaged copies
//! of the small fixtures (bytes flipped, lines cut, deleted, duplicated or swapped, references
//! renumbered, made dangling or cyclic, numbers made NaN, huge, negative or zero, strings broken,
//! entity names changed, lists truncated, the file cut short). Each goes through `load_str` and,
//! if it loads, through the slicer at a few heights.
//!
//! Asserted for every mutation: no panic escapes; the library raises no panic internally either
//! (its own catch_unwind would turn one into an "internal failure" error, counted and reported);
//! no mutation takes more than 10 s (a watchdog thread catches hangs); every error names an
//! entity (`#n`) or a line.
//!
//! `STEP_MUTATIONS=n` overrides the count (default 3000 in release, 400 in debug builds);
//! `STEP_MUTATION_SEED=s` the seed. A failing mutation is written to the temp directory.

mod step_support;

use std::collections::BTreeMap;
use std::sync::mpsc;
use std::time::{Duration, Instant};
use step_support::*;

/// xorshift64*: small, seeded, no dependency.
pub struct Rng(u64);
impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    pub fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.below(v.len())]
    }
}

/// Small fixtures (the two 100+ kB ones would dominate the run time).
const FIXTURES: [&str; 13] = [
    "box.step",
    "box_holes.step",
    "cone.step",
    "cylinder.step",
    "extruded_spline.step",
    "inch_part.step",
    "loft.step",
    "revolve_spline.step",
    "sphere.step",
    "tilted_cylinder.step",
    "torus.step",
    "void_box.step",
    "assembly_nested.step",
];

/// Fixtures the slicer currently sections to nothing (reported to the slicer's owner: a sphere
/// bounded by one VERTEX_LOOP has no edge to sample, so its z range is empty).
const KNOWN_EMPTY: [&str; 1] = ["sphere.step"];

const NUMBERS: [&str; 24] = [
    "NaN",
    "nan",
    "inf",
    "1E400",
    "-1E400",
    "1E308",
    "-1E308",
    "1E-320",
    "0.",
    "0",
    "-0.",
    "-1.",
    "-1",
    "1E30",
    "2147483647",
    "9223372036854775807",
    "99999999999999999999",
    "1000000",
    "100000000",
    "-5",
    "3",
    "7E-13",
    "1.E",
    "6.28318530718",
];

const GARBAGE: [&str; 16] = [
    "", "$", "*", "(", ")", ",", ";", "'", "#", "#0", "=", ".T.", ".U.", "\u{e9}", "/*", "\\X2\\",
];

/// Byte spans of interesting tokens in the text.
#[derive(Default)]
struct Tokens {
    /// `#n` references (not the instance id at the start of a definition): (start, end, n).
    refs: Vec<(usize, usize, u64)>,
    /// Instance definitions `#n =`: (start of line, n).
    defs: Vec<(usize, u64)>,
    /// Numbers inside parameters.
    nums: Vec<(usize, usize)>,
    /// Keywords followed by '('.
    names: Vec<(usize, usize)>,
    /// Quoted strings (including quotes).
    strings: Vec<(usize, usize)>,
    /// '(' positions.
    lists: Vec<usize>,
}

fn tokens(b: &[u8]) -> Tokens {
    let mut t = Tokens::default();
    let data = b.windows(5).position(|w| w == b"DATA;").unwrap_or(0);
    let mut i = data;
    let mut at_def = true;
    while i < b.len() {
        let c = b[i];
        match c {
            b'\'' => {
                let s = i;
                i += 1;
                while i < b.len() && b[i] != b'\'' {
                    i += 1;
                }
                t.strings.push((s, (i + 1).min(b.len())));
                i += 1;
                continue;
            }
            b'#' => {
                let s = i;
                i += 1;
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
                let n: u64 = std::str::from_utf8(&b[s + 1..i])
                    .ok()
                    .and_then(|x| x.parse().ok())
                    .unwrap_or(0);
                if at_def {
                    t.defs.push((s, n));
                    at_def = false;
                } else {
                    t.refs.push((s, i, n));
                }
                continue;
            }
            b';' => at_def = true,
            b'(' => t.lists.push(i),
            b'0'..=b'9' | b'-' | b'+' if i > 0 && matches!(b[i - 1], b'(' | b',' | b' ') => {
                let s = i;
                i += 1;
                while i < b.len() && matches!(b[i], b'0'..=b'9' | b'.' | b'E' | b'e' | b'-' | b'+')
                {
                    i += 1;
                }
                t.nums.push((s, i));
                continue;
            }
            b'A'..=b'Z' => {
                let s = i;
                while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                    i += 1;
                }
                if b.get(i) == Some(&b'(') {
                    t.names.push((s, i));
                }
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    t
}

fn line_starts(b: &[u8]) -> Vec<usize> {
    let mut v = vec![0];
    v.extend(
        b.iter()
            .enumerate()
            .filter(|(_, c)| **c == b'\n')
            .map(|(i, _)| i + 1),
    );
    v
}

fn splice(b: &mut Vec<u8>, s: usize, e: usize, with: &[u8]) {
    b.splice(s..e, with.iter().copied());
}

const ENTITY_NAMES: [&str; 24] = [
    "CARTESIAN_POINT",
    "DIRECTION",
    "VECTOR",
    "LINE",
    "CIRCLE",
    "ELLIPSE",
    "B_SPLINE_CURVE_WITH_KNOTS",
    "B_SPLINE_SURFACE_WITH_KNOTS",
    "PLANE",
    "CYLINDRICAL_SURFACE",
    "CONICAL_SURFACE",
    "TOROIDAL_SURFACE",
    "SPHERICAL_SURFACE",
    "EDGE_CURVE",
    "ORIENTED_EDGE",
    "EDGE_LOOP",
    "FACE_BOUND",
    "ADVANCED_FACE",
    "CLOSED_SHELL",
    "MANIFOLD_SOLID_BREP",
    "AXIS2_PLACEMENT_3D",
    "TRIMMED_CURVE",
    "SURFACE_OF_REVOLUTION",
    "OFFSET_SURFACE",
];

/// One mutation of `b`; returns its description.
fn mutate_once(b: &mut Vec<u8>, rng: &mut Rng) -> String {
    if b.is_empty() {
        b.extend_from_slice(b"ISO-10303-21;");
        return "refill".into();
    }
    let t = tokens(b);
    let lines = line_starts(b);
    let line_span = |k: usize| (lines[k], lines.get(k + 1).copied().unwrap_or(b.len()));
    match rng.below(16) {
        0 => {
            let p = rng.below(b.len());
            let v = match rng.below(3) {
                0 => b[p] ^ (1 << rng.below(8)),
                1 => *rng.pick(b"#()',;=.$*0123456789E-"),
                _ => rng.next() as u8,
            };
            b[p] = v;
            format!("byte {p} -> {v:#04x}")
        }
        1 => {
            let k = rng.below(lines.len());
            let (s, e) = line_span(k);
            let cut = s + rng.below(e - s + 1);
            b.drain(cut..e);
            format!("cut line {} at byte {cut}", k + 1)
        }
        2 => {
            let k = rng.below(lines.len());
            let (s, e) = line_span(k);
            b.drain(s..e);
            format!("delete line {}", k + 1)
        }
        3 => {
            let k = rng.below(lines.len());
            let (s, e) = line_span(k);
            let l = b[s..e].to_vec();
            splice(b, s, s, &l);
            format!("duplicate line {}", k + 1)
        }
        4 => {
            let (k1, k2) = (rng.below(lines.len()), rng.below(lines.len()));
            let (a, c) = (k1.min(k2), k1.max(k2));
            let (s1, e1) = line_span(a);
            let (s2, e2) = line_span(c);
            if a == c {
                return "swap nothing".into();
            }
            let l1 = b[s1..e1].to_vec();
            let l2 = b[s2..e2].to_vec();
            splice(b, s2, e2, &l1);
            splice(b, s1, e1, &l2);
            format!("swap lines {} and {}", a + 1, c + 1)
        }
        5 | 6 => {
            // Renumber a reference: another entity, itself-ish, dangling or absurd.
            if t.refs.is_empty() || t.defs.is_empty() {
                return "no refs".into();
            }
            let &(s, e, old) = rng.pick(&t.refs);
            let new = match rng.below(5) {
                0 | 1 => rng.pick(&t.defs).1,
                // The entity that holds the reference, or the one before: cycles.
                2 => t
                    .defs
                    .iter()
                    .rev()
                    .find(|d| d.0 < s)
                    .map(|d| d.1 + rng.below(2) as u64)
                    .unwrap_or(1),
                3 => t.defs.iter().map(|d| d.1).max().unwrap_or(0) + 1 + rng.below(1000) as u64,
                _ => *rng.pick(&[0, u64::MAX, 4_294_967_296]),
            };
            splice(b, s, e, format!("#{new}").as_bytes());
            format!("ref #{old} at {s} -> #{new}")
        }
        7 | 8 => {
            if t.nums.is_empty() {
                return "no numbers".into();
            }
            let &(s, e) = rng.pick(&t.nums);
            let old = String::from_utf8_lossy(&b[s..e]).into_owned();
            let new = if rng.below(4) == 0 {
                // Negate or scale the number in place.
                match rng.below(3) {
                    0 => format!("-{old}"),
                    1 => format!("{old}E9"),
                    _ => format!("{}", rng.below(40)),
                }
            } else {
                rng.pick(&NUMBERS).to_string()
            };
            splice(b, s, e, new.as_bytes());
            format!("number {old} at {s} -> {new}")
        }
        9 => {
            if t.strings.is_empty() {
                return "no strings".into();
            }
            let &(s, e) = rng.pick(&t.strings);
            match rng.below(3) {
                0 => {
                    b.remove(e.saturating_sub(1).min(b.len() - 1));
                    format!("string at {s}: closing quote removed")
                }
                1 => {
                    splice(b, s + 1, s + 1, b"\\X2\\00");
                    format!("string at {s}: broken escape")
                }
                _ => {
                    splice(b, s + 1, s + 1, b"'");
                    format!("string at {s}: stray quote")
                }
            }
        }
        10 | 11 => {
            if t.names.is_empty() {
                return "no names".into();
            }
            let &(s, e) = rng.pick(&t.names);
            let old = String::from_utf8_lossy(&b[s..e]).into_owned();
            let new = match rng.below(3) {
                0 => rng.pick(&ENTITY_NAMES).to_string(),
                1 => {
                    let &(s2, e2) = rng.pick(&t.names);
                    String::from_utf8_lossy(&b[s2..e2]).into_owned()
                }
                _ => format!("{old}X"),
            };
            splice(b, s, e, new.as_bytes());
            format!("name {old} at {s} -> {new}")
        }
        12 | 13 => {
            // Truncate or empty a list: keep its first k elements.
            if t.lists.is_empty() {
                return "no lists".into();
            }
            let s = *rng.pick(&t.lists);
            let mut depth = 0;
            let mut commas = Vec::new();
            let mut end = None;
            for (i, &c) in b.iter().enumerate().skip(s) {
                match c {
                    b'(' => depth += 1,
                    b')' => {
                        depth -= 1;
                        if depth == 0 {
                            end = Some(i);
                            break;
                        }
                    }
                    b',' if depth == 1 => commas.push(i),
                    _ => {}
                }
            }
            let Some(end) = end else {
                return "unclosed list".into();
            };
            let cut = if commas.is_empty() || rng.below(3) == 0 {
                s + 1
            } else {
                *rng.pick(&commas)
            };
            b.drain(cut..end);
            format!("list at {s} truncated at {cut}")
        }
        14 => {
            let p = rng.below(b.len());
            let g = rng.pick(&GARBAGE);
            splice(b, p, p, g.as_bytes());
            format!("insert {g:?} at {p}")
        }
        _ => {
            let p = rng.below(b.len());
            b.truncate(p);
            format!("truncate at {p}")
        }
    }
}

fn mutate(src: &[u8], rng: &mut Rng) -> (String, String) {
    let mut b = src.to_vec();
    let n = 1 + rng.below(3);
    let mut what = Vec::new();
    for _ in 0..n {
        what.push(mutate_once(&mut b, rng));
    }
    (String::from_utf8_lossy(&b).into_owned(), what.join("; "))
}

fn env_usize(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

struct Done {
    index: usize,
    desc: String,
    ms: f64,
    run: Run,
}

#[test]
fn step_mutations_fail_cleanly() {
    install_quiet_hook();
    let count = env_usize(
        "STEP_MUTATIONS",
        if cfg!(debug_assertions) { 400 } else { 3000 },
    ) as usize;
    let seed = env_usize("STEP_MUTATION_SEED", 0x5eed_57e9);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/fixtures");
    let sources: Vec<(String, Vec<u8>)> = FIXTURES
        .iter()
        .map(|f| (f.to_string(), std::fs::read(dir.join(f)).expect("fixture")))
        .collect();

    // Mutations run in a worker; this thread is the watchdog.
    let (tx, rx) = mpsc::channel::<Result<Done, (usize, String, String)>>();
    let worker = std::thread::spawn(move || {
        let mut rng = Rng(seed | 1);
        for index in 0..count {
            let (fname, src) = &sources[index % sources.len()];
            let (text, desc) = mutate(src, &mut rng);
            let desc = format!("{fname}: {desc}");
            // Announce first, so a hang can be named and its input saved.
            if tx.send(Err((index, desc.clone(), text.clone()))).is_err() {
                return;
            }
            let t = Instant::now();
            let run = load_and_slice(&text, fname, 3);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            if tx
                .send(Ok(Done {
                    index,
                    desc,
                    ms,
                    run,
                }))
                .is_err()
            {
                return;
            }
        }
    });

    let limit = Duration::from_secs(10);
    let save = |index: usize, text: &str| {
        let p = std::env::temp_dir().join(format!("step_mutation_{index}.step"));
        let _ = std::fs::write(&p, text);
        p
    };
    let mut current: Option<(usize, String, String)> = None;
    let (mut loaded, mut sliced_layers, mut max_ms, mut total_ms) =
        (0usize, 0usize, 0.0f64, 0.0f64);
    let mut slowest = String::new();
    let mut kinds: BTreeMap<Outcome, usize> = BTreeMap::new();
    let mut problems: Vec<String> = Vec::new();
    let mut internal = 0usize;
    let mut done = 0usize;
    let started = Instant::now();
    loop {
        match rx.recv_timeout(limit) {
            Ok(Err(start)) => current = Some(start),
            Ok(Ok(d)) => {
                done += 1;
                let text = current.take().map(|c| c.2).unwrap_or_default();
                total_ms += d.ms;
                if d.ms > max_ms {
                    max_ms = d.ms;
                    slowest = d.desc.clone();
                }
                sliced_layers += d.run.layers;
                if !matches!(d.run.outcome, Outcome::LoadError(_)) {
                    loaded += 1;
                }
                *kinds.entry(d.run.outcome.clone()).or_default() += 1;
                let mut bad = Vec::new();
                if let Some(m) = &d.run.escaped {
                    bad.push(format!("panic escaped: {m}"));
                }
                if d.run.internal_panics > 0 || !d.run.internal_failures.is_empty() {
                    internal += 1;
                    bad.push(format!(
                        "{} internal panic(s): {:?}",
                        d.run.internal_panics, d.run.internal_failures
                    ));
                }
                for v in &d.run.vague {
                    bad.push(format!("names no entity or line: {v}"));
                }
                if d.ms > limit.as_secs_f64() * 1e3 {
                    bad.push(format!("took {:.0} ms", d.ms));
                }
                if !bad.is_empty() {
                    let p = save(d.index, &text);
                    problems.push(format!(
                        "mutation {} ({}) [{}]: {}",
                        d.index,
                        d.desc,
                        p.display(),
                        bad.join(" | ")
                    ));
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
            Err(mpsc::RecvTimeoutError::Timeout) => {
                let (i, desc, text) = current.clone().unwrap_or_default();
                let p = save(i, &text);
                panic!(
                    "mutation {i} ({desc}) still running after {limit:?} (hang?); input saved to {}",
                    p.display()
                );
            }
        }
    }
    worker.join().expect("worker");
    assert_eq!(done, count);

    let msgs = PANIC_MSGS.lock().map(|v| v.clone()).unwrap_or_default();
    eprintln!(
        "step mutations: {count} (seed {seed:#x}), loaded {loaded}, layers sliced {sliced_layers}, internal failures {internal}, max {max_ms:.1} ms ({slowest}), mean {:.2} ms, wall {:.1} s",
        total_ms / count as f64,
        started.elapsed().as_secs_f64()
    );
    let mut by_count: Vec<_> = kinds.iter().collect();
    by_count.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
    for (k, n) in &by_count {
        eprintln!("  {n:5}  {k:?}");
    }
    for m in msgs.iter().take(10) {
        eprintln!("  panic raised: {m}");
    }
    for p in problems.iter().take(40) {
        eprintln!("PROBLEM {p}");
    }
    assert!(
        problems.is_empty(),
        "{} of {count} mutations misbehaved (first: {})",
        problems.len(),
        problems[0]
    );
}

#[test]
fn unmutated_fixtures_load_and_slice() {
    install_quiet_hook();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/fixtures");
    for f in FIXTURES {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        let t = Instant::now();
        let run = load_and_slice(&text, f, 3);
        eprintln!(
            "{f}: {:?} {} layers, {} contours, {:.1} ms, vague {:?}",
            run.outcome,
            run.layers,
            run.contours,
            t.elapsed().as_secs_f64() * 1e3,
            run.vague
        );
        if KNOWN_EMPTY.contains(&f) {
            assert_eq!(run.outcome, Outcome::Empty, "{f}");
            eprintln!("  {f}: known slicer gap, sections are empty");
        } else {
            assert_eq!(run.outcome, Outcome::Sliced, "{f}");
            assert!(run.contours >= 3, "{f}: {run:?}");
        }
        assert!(
            run.vague.is_empty() && run.internal_panics == 0 && run.escaped.is_none(),
            "{f}: {run:?}"
        );
    }
}
