//! Replays every input in tests/fuzz_regressions/: inputs that once crashed, hung, ran slowly or
//! gave a vague error, found by cargo-fuzz (fuzz/) or the seeded mutation test
//! (tests/step_mutation.rs). Each must now load and slice, or fail with an error that names an
//! entity or a line, within 10 s and without any panic inside the library. The comment at the
//! top of each file says what it once did.

mod step_support;

use step_support::*;

#[test]
fn fuzz_regressions_fail_cleanly() {
    install_quiet_hook();
    // FUZZ_REGRESSIONS_DIR=fuzz/corpus/load_and_slice replays a whole fuzzing corpus the same way
    // (libFuzzer only notices crashes and timeouts; this also checks the messages).
    let dir = match std::env::var_os("FUZZ_REGRESSIONS_DIR") {
        Some(d) => std::path::PathBuf::from(d),
        None => std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_regressions"),
    };
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("tests/fuzz_regressions")
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            p.is_file()
                && (std::env::var_os("FUZZ_REGRESSIONS_DIR").is_some()
                    || p.extension().is_some_and(|x| x == "step"))
        })
        .collect();
    files.sort();
    assert!(
        files.len() >= 5,
        "regression inputs missing from {}",
        dir.display()
    );
    let mut bad = Vec::new();
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        let text = String::from_utf8_lossy(&std::fs::read(f).unwrap()).into_owned();
        match load_and_slice_within(text, name.clone(), 3, LIMIT) {
            Err(e) => bad.push(format!("{name}: {e}")),
            Ok((run, ms)) => {
                if files.len() < 100 || ms > 500.0 {
                    eprintln!("{name}: {:?} in {ms:.1} ms", run.outcome);
                }
                for p in problems(&run, ms) {
                    bad.push(format!("{name}: {p}"));
                }
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
