//! The host against the emulated Marlin on a simulated clock: clean runs, each fault alone.

mod serial_common;

use std::time::Duration;

use nurbslice::serial::emulator::MarlinConfig;
use nurbslice::serial::faults::Faults;
use nurbslice::serial::host::{ErrorKind, Outcome};
use nurbslice::serial::job::{JobOptions, Origin};
use nurbslice::serial::sim::{SimSetup, simulate};
use serial_common::{check, job, print_gcode, print_gcode_e};

fn setup(advanced: bool) -> SimSetup {
    SimSetup {
        marlin: MarlinConfig {
            advanced_ok: advanced,
            ..MarlinConfig::default()
        },
        ..SimSetup::default()
    }
}

#[test]
fn clean_run_plain_ok_executes_every_line_once() {
    let j = job(&print_gcode(1, 5, 20, false), &JobOptions::default());
    let run = simulate(&j, &setup(false));
    let verdict = check(&run, 0).unwrap();
    let s = run.result.as_ref().unwrap();
    assert_eq!(s.outcome, Outcome::Completed, "{verdict}");
    assert!(!s.stats.advanced_ok);
    assert_eq!(s.stats.resend_requests, 0);
    // every file command ran, numbered, in order
    let ran: Vec<&str> = run
        .link
        .printer
        .executed()
        .iter()
        .filter(|e| e.n.is_some_and(|n| n > j.line_base))
        .map(|e| e.text.as_str())
        .collect();
    let want: Vec<&str> = j.lines.iter().map(|l| l.text.as_str()).collect();
    assert_eq!(ran, want);
}

#[test]
fn clean_run_advanced_ok_uses_a_window() {
    // long enough for the window, which opens after HostConfig::window_after clean lines, to
    // show
    let j = job(&print_gcode(2, 30, 40, false), &JobOptions::default());
    let plain = simulate(&j, &setup(false));
    let adv = simulate(&j, &setup(true));
    check(&plain, 0).unwrap();
    check(&adv, 0).unwrap();
    assert!(adv.result.as_ref().unwrap().stats.advanced_ok);
    assert_eq!(
        adv.link.printer.stats.rx_overflow_bytes, 0,
        "window must respect the RX buffer"
    );
    assert!(
        adv.sim_time < plain.sim_time,
        "windowed {:?} should beat one-in-flight {:?}",
        adv.sim_time,
        plain.sim_time
    );
}

fn with_faults(advanced: bool, faults: Faults, seed: u64) -> SimSetup {
    SimSetup {
        faults,
        seed,
        ..setup(advanced)
    }
}

fn std_job() -> nurbslice::serial::job::Job {
    job(&print_gcode(7, 6, 25, false), &JobOptions::default())
}

fn completes(run: &nurbslice::serial::sim::SimRun, inflation: usize) {
    let v = check(run, inflation).unwrap_or_else(|e| panic!("oracle: {e}"));
    match &run.result {
        Ok(s) => assert_eq!(s.outcome, Outcome::Completed, "{v}"),
        Err(e) => panic!("expected completion, got {e}"),
    }
}

#[test]
fn corrupted_bytes_to_printer_are_resent() {
    for advanced in [false, true] {
        let f = Faults {
            flip_to_printer: 0.15,
            ..Faults::default()
        };
        let run = simulate(&std_job(), &with_faults(advanced, f, 11));
        completes(&run, 0);
        let s = run.result.as_ref().unwrap();
        assert!(run.link.counts.flips_to_printer > 10);
        assert!(
            s.stats.resend_requests > 0,
            "flipped lines must be asked again"
        );
        assert!(run.link.printer.stats.checksum_errors + run.link.printer.stats.line_errors > 0);
    }
}

#[test]
fn corrupted_bytes_to_host_are_survived() {
    for advanced in [false, true] {
        let f = Faults {
            flip_to_host: 0.1,
            ..Faults::default()
        };
        let run = simulate(&std_job(), &with_faults(advanced, f, 12));
        completes(&run, 0);
        assert!(run.link.counts.flips_to_host > 10);
    }
}

#[test]
fn dropped_lines_both_ways_recover_by_timeout_probe() {
    for advanced in [false, true] {
        let f = Faults {
            drop_to_printer: 0.03,
            drop_to_host: 0.03,
            ..Faults::default()
        };
        let run = simulate(&std_job(), &with_faults(advanced, f, 13));
        completes(&run, 0);
        let s = run.result.as_ref().unwrap();
        assert!(run.link.counts.drops_to_printer + run.link.counts.drops_to_host > 5);
        if !advanced {
            assert!(
                s.stats.timeouts > 0,
                "one line in flight: a loss shows only as a silence"
            );
        }
    }
}

#[test]
fn duplicated_ok_never_duplicates_a_command() {
    for advanced in [false, true] {
        let f = Faults {
            dup_ok: 0.1,
            flip_to_printer: 0.05,
            ..Faults::default()
        };
        let run = simulate(&std_job(), &with_faults(advanced, f, 14));
        assert!(run.link.counts.dup_oks > 10);
        completes(&run, 0);
    }
}

#[test]
fn spurious_resend_is_harmless() {
    for advanced in [false, true] {
        let f = Faults {
            spurious_resend: 0.05,
            ..Faults::default()
        };
        let run = simulate(&std_job(), &with_faults(advanced, f, 15));
        assert!(run.link.counts.spurious_resends > 5);
        completes(&run, 0);
    }
}

#[test]
fn garbage_from_the_printer_is_ignored() {
    let f = Faults {
        garbage_to_host: 0.1,
        ..Faults::default()
    };
    let run = simulate(&std_job(), &with_faults(false, f, 16));
    assert!(run.link.counts.garbage > 10);
    completes(&run, 0);
}

#[test]
fn firmware_that_says_ok_after_resend() {
    let f = Faults {
        flip_to_printer: 0.15,
        ..Faults::default()
    };
    let mut s = with_faults(false, f, 17);
    s.marlin.ok_after_resend = true;
    let run = simulate(&std_job(), &s);
    completes(&run, 0);
}

#[test]
fn reset_mid_print_stops_with_the_resume_line() {
    for advanced in [false, true] {
        let f = Faults {
            reset_after: Some(60),
            ..Faults::default()
        };
        let run = simulate(&std_job(), &with_faults(advanced, f, 18));
        check(&run, 0).unwrap();
        let e = run.result.as_ref().unwrap_err();
        assert_eq!(e.kind, ErrorKind::Reset, "{e}");
        let r = e.resume.as_ref().expect("a resume line");
        // the reset came after the 60th command (59 job lines + the M110): the first file line
        // that did not run is the one to resume from
        let ran: Vec<_> = run
            .link
            .printer
            .executed()
            .iter()
            .filter(|x| x.n.is_some())
            .collect();
        assert_eq!(ran.len(), 60);
        let want = run.job.lines[59].file_line.unwrap();
        assert_eq!(r.line, want, "{e}");
        assert!(e.message.contains("restarted"));
        assert!(e.message.contains(&format!("test.gcode:{want}")));
    }
}

#[test]
fn reset_without_start_line_is_still_caught() {
    // `start` lost on the way: the requests below the numbering base give it away
    let f = Faults {
        reset_after: Some(40),
        drop_to_host: 0.0,
        ..Faults::default()
    };
    let mut s = with_faults(false, f, 19);
    s.marlin.boot_time = Duration::from_millis(10);
    let mut run_ok = false;
    for seed in 0..20 {
        s.seed = seed;
        let run = simulate(&std_job(), &s);
        check(&run, 0).unwrap();
        let e = run.result.as_ref().unwrap_err();
        assert_eq!(e.kind, ErrorKind::Reset);
        run_ok = true;
    }
    assert!(run_ok);
}

#[test]
fn port_vanishing_stops_with_the_resume_line() {
    for advanced in [false, true] {
        let f = Faults {
            vanish_after: Some(80),
            ..Faults::default()
        };
        let run = simulate(&std_job(), &with_faults(advanced, f, 20));
        check(&run, 0).unwrap();
        let e = run.result.as_ref().unwrap_err();
        assert_eq!(e.kind, ErrorKind::Link, "{e}");
        assert!(e.resume.is_some());
    }
}

#[test]
fn thirty_second_busy_period_needs_no_wall_time() {
    for advanced in [false, true] {
        let f = Faults {
            slow_command: Some((70, Duration::from_secs(30))),
            ..Faults::default()
        };
        let wall = std::time::Instant::now();
        let run = simulate(&std_job(), &with_faults(advanced, f, 21));
        completes(&run, 0);
        let s = run.result.as_ref().unwrap();
        assert_eq!(
            s.stats.timeouts, 0,
            "busy: processing must keep the link alive"
        );
        assert!(run.sim_time >= Duration::from_secs(30));
        assert!(wall.elapsed() < Duration::from_secs(10));
    }
}

#[test]
fn silent_printer_is_given_up_after_bounded_probes() {
    let f = Faults {
        slow_command: Some((50, Duration::from_secs(100_000))),
        ..Faults::default()
    };
    let mut s = with_faults(false, f, 22);
    s.marlin.busy_interval = Duration::from_secs(1_000_000); // no keepalive at all
    let run = simulate(&std_job(), &s);
    check(&run, 0).unwrap();
    let e = run.result.as_ref().unwrap_err();
    assert_eq!(e.kind, ErrorKind::NoAnswer, "{e}");
    assert_eq!(e.stats.timeouts as u32, s.host.max_timeouts + 1);
    assert!(e.message.contains("stopped answering"));
    assert!(e.resume.is_some());
}

#[test]
fn long_heat_wait_with_temperature_lines_is_not_a_timeout() {
    let text = "M104 S0\nM109 S240\nG1 X5 Y5\nM190 S100\nG1 X6 Y6\n";
    let j = job(text, &JobOptions::default());
    let mut s = setup(false);
    s.marlin.heat_rate = 1.0; // 220 s to heat
    let run = simulate(&j, &s);
    completes(&run, 0);
    assert!(run.sim_time > Duration::from_secs(200));
    assert_eq!(run.result.as_ref().unwrap().stats.timeouts, 0);
}

#[test]
fn auto_reported_temperatures_do_not_hide_a_lost_line() {
    let text = "M155 S1\nG1 X1\nG1 X2\nG1 X3\nG1 X4\nG1 X5\n";
    let j = job(text, &JobOptions::default());
    // lose the first transmission of `G1 X2`
    let f = Faults {
        drop_exact: vec![j.n_of(2)],
        ..Faults::default()
    };
    let run = simulate(&j, &with_faults(false, f, 23));
    completes(&run, 0);
    let s = run.result.as_ref().unwrap();
    assert_eq!(
        s.stats.timeouts, 1,
        "the once-a-second reports must not reset the timeout"
    );
    assert!(run.sim_time >= Duration::from_secs(30));
}

/// Job indices of lines that move the head (so the position tells whether they ran).
fn moving_lines(j: &nurbslice::serial::job::Job) -> Vec<usize> {
    (1..j.lines.len())
        .filter(|&i| {
            let (a, b) = (j.lines[i - 1].pos_after, j.lines[i].pos_after);
            (0..4).any(|k| match (a[k], b[k]) {
                (Some(x), Some(y)) => (x - y).abs() > 0.01,
                _ => false,
            }) && (0..4).all(|k| a[k].is_some() == b[k].is_some())
        })
        .collect()
}

#[test]
fn garbled_line_number_that_runs_unchecked_is_not_run_twice() {
    // Flip bit 5 of the first byte of a line: `N123 G1 ...` becomes `n123 G1 ...`, which
    // Marlin's case-insensitive parser runs without any check, while its line counter stays.
    // With relative extrusion running it again would extrude twice: the host must find out
    // from the position that it ran, and send a harmless M105 under its number.
    let j = job(
        &print_gcode_e(7, 6, 25, false, true),
        &JobOptions::default(),
    );
    let moving = moving_lines(&j);
    for advanced in [false, true] {
        for &idx in &[
            moving[0],
            moving[5],
            moving[20],
            moving[40],
            moving[moving.len() - 1],
        ] {
            assert!(!j.lines[idx].repeat_harmless, "{}", j.lines[idx].text);
            let f = Faults {
                flip_exact: vec![(j.n_of(idx), 0, 5)],
                ..Faults::default()
            };
            let run = simulate(&j, &with_faults(advanced, f, 24));
            let v = check(&run, 0).unwrap_or_else(|e| panic!("line {idx}: {e}"));
            let unchecked: Vec<_> = run
                .link
                .printer
                .executed()
                .iter()
                .filter(|e| e.n.is_none() && e.known && e.text != "M105" && e.text != "M114")
                .collect();
            assert_eq!(
                unchecked.len(),
                1,
                "the flip must make Marlin run a line unchecked"
            );
            assert_eq!(unchecked[0].text, j.lines[idx].text);
            let s = run
                .result
                .as_ref()
                .unwrap_or_else(|e| panic!("line {idx}: {e}"));
            assert_eq!(s.outcome, Outcome::Completed);
            assert_eq!(
                s.stats.replaced,
                vec![(idx, j.lines[idx].text.clone())],
                "{v}"
            );
        }
    }
}

#[test]
fn garbled_absolute_move_is_sent_again_as_a_harmless_repeat() {
    // Absolute X Y E: if the garbled copy ran, the second run is a move to where the head is.
    let j = std_job();
    let idx = moving_lines(&j)[10];
    assert!(j.lines[idx].repeat_harmless);
    let f = Faults {
        flip_exact: vec![(j.n_of(idx), 0, 5)],
        ..Faults::default()
    };
    let run = simulate(&j, &with_faults(false, f, 26));
    let v = check(&run, 0).unwrap();
    assert!(v.contains("1 harmless repeats"), "{v}");
    assert!(run.result.as_ref().unwrap().stats.replaced.is_empty());
}

#[test]
fn garbled_line_that_cannot_be_placed_is_repeated_only_when_harmless() {
    // `G1 Z0.30 F600` right after `G1 Z0.3`: the position cannot tell whether it ran.
    let j = std_job();
    let idx = j
        .lines
        .iter()
        .position(|l| l.text == "G1 Z0.30 F600")
        .unwrap();
    let f = Faults {
        flip_exact: vec![(j.n_of(idx), 0, 5)],
        ..Faults::default()
    };
    let run = simulate(&j, &with_faults(false, f, 25));
    let v = check(&run, 0).unwrap();
    assert!(v.contains("1 harmless repeats"), "{v}");
}

fn g5_job(force: bool) -> nurbslice::serial::job::Job {
    job(
        &print_gcode(8, 3, 20, true),
        &JobOptions {
            g5_probe: !force,
            ..JobOptions::default()
        },
    )
}

#[test]
fn g5_file_is_refused_when_the_printer_lacks_bezier_support() {
    let j = g5_job(false);
    assert_eq!(j.lines[0].text, "G5", "the probe is a parameterless G5");
    let run = simulate(&j, &setup(false)); // Marlin default: BEZIER_CURVE_SUPPORT off
    check(&run, 0).unwrap();
    let e = run.result.as_ref().unwrap_err();
    assert_eq!(e.kind, ErrorKind::G5Unsupported);
    assert!(e.message.contains("arcs"), "{e}");
    assert!(e.message.contains("--force"), "{e}");
    // nothing from the file ran: only the probe, which Marlin did not know
    let ran: Vec<_> = run
        .link
        .printer
        .executed()
        .iter()
        .filter(|x| x.n.is_some_and(|n| n > j.line_base))
        .collect();
    assert_eq!(ran.len(), 1);
    assert_eq!(ran[0].text, "G5");
    assert!(!ran[0].known);
}

#[test]
fn g5_file_streams_when_the_printer_has_bezier_support() {
    let j = g5_job(false);
    let mut s = setup(true);
    s.marlin.bezier = true;
    let run = simulate(&j, &s);
    completes(&run, 0);
    // the probe moved nothing: position before and after it are the same in the emulator
    let ex = run.link.printer.executed();
    assert!(ex.iter().any(|e| e.text == "G5" && e.known));
    assert!(ex.iter().filter(|e| e.text.starts_with("G5 ")).count() > 5);
    assert_eq!(run.result.as_ref().unwrap().stats.unknown_commands, 0);
}

#[test]
fn g5_file_with_force_is_sent_and_the_skips_are_reported() {
    let j = g5_job(true);
    assert_ne!(j.lines[0].text, "G5");
    let mut s = setup(false);
    s.host.force_g5 = true;
    let run = simulate(&j, &s);
    completes(&run, 0);
    let sum = run.result.as_ref().unwrap();
    assert_eq!(sum.stats.unknown_commands, j.g5_count);
    assert!(sum.warnings.iter().any(|w| w.contains("G5")));
}

#[test]
fn ctrl_c_finishes_the_buffer_runs_the_stop_sequence_and_names_the_resume_line() {
    for advanced in [false, true] {
        let j = std_job();
        let mut s = setup(advanced);
        s.ctrl_c_after = Some(50);
        s.faults.flip_to_printer = 0.05;
        let run = simulate(&j, &s);
        check(&run, 0).unwrap();
        let sum = run.result.as_ref().unwrap();
        let Outcome::Stopped { resume_line } = sum.outcome else {
            panic!("{:?}", sum.outcome)
        };
        let resume = resume_line.unwrap();
        let ex = run.link.printer.executed();
        // the file ran exactly up to the line before the resume line, then the stop sequence
        let file_ran: Vec<usize> = ex
            .iter()
            .filter_map(|e| e.n)
            .filter(|&n| n > j.line_base)
            .filter_map(|n| run.job.lines.get((n - j.line_base - 1) as usize))
            .filter_map(|l| l.file_line)
            .collect();
        assert!(file_ran.len() >= 50);
        assert!(file_ran.iter().all(|&l| l < resume));
        let next_cmd = j
            .lines
            .iter()
            .find(|l| l.file_line == Some(resume))
            .unwrap();
        assert!(
            !ex.iter()
                .any(|e| e.n.is_some() && e.text == next_cmd.text && e.n > Some(j.line_base))
        );
        // the stop sequence, then the sentinel M105 that proves it was all taken
        let tail: Vec<&str> = ex.iter().rev().take(8).map(|e| e.text.as_str()).collect();
        assert_eq!(
            tail,
            vec![
                "M105",
                "G90",
                "G1 Z10 F600",
                "G91",
                "M107",
                "M140 S0",
                "M104 S0",
                "M400"
            ]
        );
    }
}

#[test]
fn resume_from_a_line_reheats_and_restores_position_and_e() {
    let text = print_gcode(9, 4, 20, false);
    let prog = serial_common::program(&text);
    let target = prog.commands[60].line;
    let opts = JobOptions {
        from_line: Some(target),
        ..JobOptions::default()
    };
    let j = nurbslice::serial::job::Job::new(&prog, &opts).unwrap();
    // the scan of the file up to the line
    let mut st = nurbslice::serial::machine::MachineState::new();
    for c in &prog.commands[..60] {
        st.apply(&c.text);
    }
    let [x, y, z, e] = st.pos.map(|v| v.unwrap());
    let pre: Vec<&str> = j
        .lines
        .iter()
        .take_while(|l| l.origin == nurbslice::serial::job::Origin::Prelude)
        .map(|l| l.text.as_str())
        .collect();
    assert!(
        pre.contains(&"M190 S60") && pre.contains(&"M109 S210"),
        "{pre:?}"
    );
    let fmt = |v: f64| {
        let s = format!("{v:.5}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    };
    assert!(
        pre.contains(&format!("G0 X{} Y{} F6000", fmt(x), fmt(y)).as_str()),
        "{pre:?}"
    );
    assert!(
        pre.contains(&format!("G0 Z{} F600", fmt(z)).as_str()),
        "{pre:?}"
    );
    assert!(
        pre.contains(&format!("G92 E{}", fmt(e)).as_str()),
        "{pre:?}"
    );
    assert!(pre.contains(&"M106 S255"), "{pre:?}");
    // heating before moving, lift before XY, XY before Z
    let at = |p: &str| pre.iter().position(|l| l.starts_with(p)).unwrap();
    assert!(at("M109") < at("G0 Z"));
    assert!(
        at("G0 Z") < at("G0 X")
            && at("G0 X") < pre.iter().rposition(|l| l.starts_with("G0 Z")).unwrap()
    );
    // the first file command sent is the one on the target line
    let first_file = j
        .lines
        .iter()
        .find(|l| l.origin == nurbslice::serial::job::Origin::File)
        .unwrap();
    assert_eq!(first_file.file_line, Some(target));
    // streamed to the emulator, the printer ends where the whole file would have left it
    let run = simulate(&j, &setup(false));
    completes(&run, 0);
    let full = simulate(&job(&text, &JobOptions::default()), &setup(false));
    completes(&full, 0);
    let (a, b) = (run.link.printer.position(), full.link.printer.position());
    for k in 0..4 {
        assert!(
            (a[k] - b[k]).abs() < 1e-6,
            "resumed ends at {a:?}, full print at {b:?}"
        );
    }
    let n = |r: &nurbslice::serial::sim::SimRun| r.link.printer.executed().len();
    assert!(n(&run) < n(&full));
}

#[test]
fn one_line_in_flight_unless_the_firmware_reports_advanced_ok() {
    let j = std_job();
    let plain = simulate(&j, &setup(false));
    completes(&plain, 0);
    assert_eq!(
        plain.link.printer.stats.max_held, 1,
        "without ADVANCED_OK the firmware never holds two of our lines"
    );
    // The window opens once the link has shown itself clean (HostConfig::window_after lines
    // confirmed in a row); from the first line when that is 0.
    let mut at_once = setup(true);
    at_once.host.window_after = 0;
    let adv = simulate(&j, &at_once);
    completes(&adv, 0);
    let held = adv.link.printer.stats.max_held;
    assert!(held >= 3, "the window fills the firmware's buffer ({held})");
    assert!(held <= 4);

    // a window of 1 is honoured even with ADVANCED_OK
    let mut s = setup(true);
    s.host.window = 1;
    let one = simulate(&j, &s);
    completes(&one, 0);
    assert_eq!(one.link.printer.stats.max_held, 1);
}

#[test]
fn rs_requests_are_honoured_like_resend() {
    for advanced in [false, true] {
        let f = Faults {
            flip_to_printer: 0.15,
            ..Faults::default()
        };
        let mut s = with_faults(advanced, f, 27);
        s.marlin.rs_resend = true;
        let run = simulate(&std_job(), &s);
        completes(&run, 0);
        let st = run.result.as_ref().unwrap();
        assert!(st.stats.resend_requests > 5, "{:?}", st.stats);
        assert!(run.link.printer.stats.checksum_errors + run.link.printer.stats.line_errors > 5);
    }
}

#[test]
fn connect_survives_the_reset_on_open_and_does_not_need_start() {
    // ATmega board: opening the port resets it; the first M110 arrives while it boots and is lost.
    let mut s = setup(false);
    s.marlin.boot_time = Duration::from_millis(1500);
    let run = simulate(&std_job(), &s);
    completes(&run, 0);
    assert!(
        run.link.printer.stats.bytes_lost_booting > 0,
        "the first M110 must have been lost"
    );
    // Native-USB board: no reset, no `start`, answers from the first byte.
    for advanced in [false, true] {
        let mut s = setup(advanced);
        s.marlin.boot_time = Duration::ZERO;
        s.marlin.announce_start = false;
        let quick = job("G90\nG1 X1 Y1\nG1 X2 Y2\n", &JobOptions::default());
        let run = simulate(&quick, &s);
        completes(&run, 0);
        assert_eq!(run.link.printer.stats.bytes_lost_booting, 0);
        assert!(
            run.sim_time < Duration::from_millis(200),
            "no waiting for a `start` that never comes ({:?})",
            run.sim_time
        );
    }
    // A printer that never answers: a clear error after the connect timeout, nothing sent.
    let mut s = setup(false);
    s.marlin.boot_time = Duration::from_secs(10_000);
    let run = simulate(&std_job(), &s);
    let e = run.result.as_ref().unwrap_err();
    assert_eq!(e.kind, ErrorKind::Connect, "{e}");
    assert!(e.message.contains("did not answer M110"), "{e}");
    assert!(e.message.contains("Nothing was sent"), "{e}");
}

#[derive(Default)]
struct Recorder(Vec<nurbslice::serial::host::Event>);
impl nurbslice::serial::host::Observer for Recorder {
    fn event(&mut self, e: &nurbslice::serial::host::Event) {
        self.0.push(e.clone());
    }
}

#[test]
fn progress_events_carry_line_layer_and_temperatures() {
    use nurbslice::serial::emulator::Marlin;
    use nurbslice::serial::faults::FaultyLink;
    use nurbslice::serial::host::{Event, Host, HostConfig};
    use nurbslice::serial::sim::SimLink;
    use nurbslice::serial::transport::SimClock;
    let j = std_job();
    let clock = SimClock::new();
    let link = FaultyLink::new(
        Marlin::new(MarlinConfig::default()),
        Faults::default(),
        Some(25_000.0),
        1,
    );
    let mut host = Host::new(
        SimLink::new(link, clock.clone()),
        &clock,
        HostConfig::default(),
    );
    let mut rec = Recorder::default();
    let mut jr = j.clone();
    let s = host.run(&mut jr, &|| 0, &mut rec).unwrap();
    assert_eq!(s.outcome, Outcome::Completed);
    let progress: Vec<(usize, usize, usize, Option<i64>)> = rec
        .0
        .iter()
        .filter_map(|e| match e {
            Event::Progress {
                done,
                total,
                file_line,
                layer,
            } => Some((*done, *total, *file_line, *layer)),
            _ => None,
        })
        .collect();
    assert!(progress.len() > j.file_commands / 2);
    assert!(progress.iter().all(|p| p.1 == j.file_commands));
    assert!(
        progress
            .windows(2)
            .all(|w| w[0].0 <= w[1].0 && w[0].2 <= w[1].2),
        "monotone"
    );
    let last = progress.last().unwrap();
    assert_eq!(last.0, j.file_commands);
    assert_eq!(
        last.2,
        j.lines.iter().rev().find_map(|l| l.file_line).unwrap()
    );
    // layers as the file marks them, 0 to 5, each in order
    let mut layers: Vec<i64> = progress.iter().filter_map(|p| p.3).collect();
    layers.dedup();
    assert_eq!(layers, (0..6).collect::<Vec<_>>());
    // the progress's file line and layer agree with the job
    for &(done, _, fl, layer) in &progress {
        let l = j
            .lines
            .iter()
            .filter(|l| l.file_line.is_some())
            .nth(done - 1)
            .unwrap();
        assert_eq!((l.file_line, l.layer), (Some(fl), layer));
    }
    // temperatures while M190/M109 wait: heating towards 60 / 210
    let temps: Vec<_> = rec
        .0
        .iter()
        .filter_map(|e| match e {
            Event::Temps(t) => Some(*t),
            _ => None,
        })
        .collect();
    assert!(temps.len() > 20, "{}", temps.len());
    let hot: Vec<f64> = temps
        .iter()
        .filter_map(|t| t.hotend)
        .filter(|h| h.1 == 210.0)
        .map(|h| h.0)
        .collect();
    assert!(hot.len() > 10 && hot.windows(2).all(|w| w[0] <= w[1]));
    assert!(*hot.last().unwrap() >= 209.9);
    assert!(temps.iter().any(|t| t.bed == Some((60.0, 60.0))));
}

#[test]
fn reset_right_after_a_resend_names_the_first_line_not_run() {
    // A `Resend: n` proves the firmware received the lines before n, not that it ran them: up
    // to 4 may still wait in its queue, and a reset loses them. The resume line must come from
    // the `ok`s, or those lines would be skipped (found by the random test, run 1207).
    let j = std_job();
    let mut seen_gap = 0;
    for advanced in [false, true] {
        for flip_at in [40usize, 55, 70] {
            for reset_after in flip_at - 4..flip_at + 8 {
                // the last digit of the checksum: refused with a checksum error, then Resend
                let last_digit = j.wire(flip_at).len() - 2;
                let f = Faults {
                    flip_exact: vec![(j.n_of(flip_at), last_digit, 0)],
                    reset_after: Some(reset_after),
                    ..Faults::default()
                };
                let mut s = with_faults(advanced, f, 28);
                s.marlin.exec_time = Duration::from_millis(5);
                let run = simulate(&j, &s);
                let v = check(&run, 0).unwrap_or_else(|e| {
                    panic!("advanced {advanced} flip {flip_at} reset {reset_after}: {e}")
                });
                let e = run.result.as_ref().unwrap_err();
                assert_eq!(e.kind, ErrorKind::Reset, "{v}");
                if let Some(u) = e
                    .resume
                    .as_ref()
                    .and_then(|r| r.sent_until.map(|u| (r.line, u)))
                {
                    seen_gap += usize::from(u.1 > u.0);
                }
            }
        }
    }
    assert!(
        seen_gap > 0,
        "some resets must catch lines sent but not run"
    );
}

#[test]
fn stop_sequence_ends_with_a_sentinel() {
    // A bare `ok` can be duplicated; only `ok T:` (M105) proves the stop sequence was taken.
    let mut j = std_job();
    j.truncate_and_stop(40);
    let tail: Vec<(&str, Origin)> = j.lines[40..]
        .iter()
        .map(|l| (l.text.as_str(), l.origin))
        .collect();
    assert_eq!(tail.len(), 8);
    assert_eq!(tail[7], ("M105", Origin::Sentinel));
    assert!(tail[..7].iter().all(|t| t.1 == Origin::Stop));
}

#[test]
fn lost_resend_does_not_let_the_ok_after_it_confirm_a_line() {
    // Firmware that follows `Resend:` with `ok` (Marlin 1.1, Prusa MK3). A spurious request
    // makes the host send a line again that the firmware already has; the copy is refused
    // (`Error:`, `Resend:`, `ok`) while the next line is in flight. When that `Resend:` arrives
    // garbled, the `ok` after it looks like the answer to the line in flight: counting it puts
    // the host one line ahead of the firmware for good, and a later stop names a resume line
    // past a line that never ran (found by the random test, run 619). The host asks the
    // firmware where it is instead.
    let j = std_job();
    let mut tried = 0;
    for at in [30usize, 45, 60] {
        for reset_after in at + 1..at + 8 {
            let f = Faults {
                spurious_resend_after: vec![at],
                // `Resend: <n>` for the line after the one the refused copy repeated
                garble_reply_exact: (0..j.lines.len())
                    .map(|i| format!("Resend: {}", j.n_of(i)))
                    .collect(),
                reset_after: Some(reset_after),
                ..Faults::default()
            };
            let mut s = with_faults(false, f, 29);
            s.marlin.ok_after_resend = true;
            let run = simulate(&j, &s);
            tried += usize::from(run.link.counts.flips_to_host > 0);
            check(&run, 0).unwrap_or_else(|e| panic!("spurious at {at}, reset {reset_after}: {e}"));
            assert_eq!(run.result.as_ref().unwrap_err().kind, ErrorKind::Reset);
        }
    }
    assert!(tried > 10);
}

#[test]
fn garbled_arc_that_runs_unchecked_is_not_run_again() {
    // Run a second time from its own end point, an arc (even with absolute X Y E) is a full
    // circle around another centre, and a G5 with control offsets a loop: not harmless to repeat
    // (found by the random test with seed 7, run 42). The host must check the position first.
    let st = nurbslice::serial::machine::MachineState::new();
    assert!(!st.repeat_harmless("G2 X10 Y0 I5 J0 E1"));
    assert!(!st.repeat_harmless("G3 X10 Y0 I5 J0"));
    assert!(!st.repeat_harmless("G5 I1 J0 P-1 Q0 X5 Y5 E1"));
    assert!(
        st.repeat_harmless("G5"),
        "the parameterless probe moves nothing"
    );
    assert!(st.repeat_harmless("G1 X5 Y5 E1"));
    let j = std_job();
    let idx = j
        .lines
        .iter()
        .position(|l| l.text.starts_with("G2 "))
        .unwrap();
    assert!(!j.lines[idx].repeat_harmless);
    for advanced in [false, true] {
        let f = Faults {
            flip_exact: vec![(j.n_of(idx), 0, 5)], // `N` -> `n`: runs unchecked
            ..Faults::default()
        };
        let run = simulate(&j, &with_faults(advanced, f, 31));
        completes(&run, 0);
        let arcs = run
            .link
            .printer
            .executed()
            .iter()
            .filter(|e| e.text == j.lines[idx].text)
            .count();
        assert_eq!(arcs, 1, "the arc ran once");
        let s = run.result.as_ref().unwrap();
        assert_eq!(s.stats.replaced, vec![(idx, j.lines[idx].text.clone())]);
    }
}

#[test]
fn disagreeing_requests_below_the_numbering_are_not_a_reset() {
    // Two independent faults each produce a request below the job's numbering: a stray
    // `Resend:` and the answer to the probe that checks it, both with their first digit garbled
    // (`Resend: 105` arrives as `Resend: 005`). A restarted firmware asks for the same line
    // every time; two requests that disagree are noise, not a reset (found by the random test,
    // seed 7 run 612, where the print stopped with a Reset error although none happened).
    let j = std_job();
    let mut seen = 0;
    for at in 2..14 {
        let f = Faults {
            spurious_resend_after: vec![at],
            // bit 0 of the first digit: `1` -> `0`; each number once (not the handshake's)
            flip_reply_exact: (j.n_of(1)..j.n_of(40))
                .map(|n| (format!("Resend: {n}"), 8, 0))
                .collect(),
            ..Faults::default()
        };
        let run = simulate(&j, &with_faults(false, f, 32));
        let below = run.link.counts.flips_to_host;
        seen += usize::from(below >= 2);
        completes(&run, 0);
        assert_eq!(run.link.counts.resets, 0);
    }
    assert!(seen > 5, "runs with two garbled requests: {seen}");
}

#[test]
fn reset_seen_only_through_requests_with_ok_after_resend_names_the_first_line_not_run() {
    // Firmware that follows every `Resend:` with `ok` (Marlin 1.1, Prusa), resetting without
    // saying `start` (native USB): the host finds out from the requests below its numbering,
    // each followed by a bare `ok`. That `ok` confirms nothing; counting it for the line that
    // was in flight when the printer reset named a resume line one file line too far (found by
    // the random test, seed 99 run 1654). The host learns at the handshake that the firmware
    // adds this `ok` (its probe is refused with `Resend:` and `ok`).
    let j = std_job();
    for advanced in [false, true] {
        for reset_after in 20..44 {
            let f = Faults {
                reset_after: Some(reset_after),
                ..Faults::default()
            };
            let mut s = with_faults(advanced, f, 33);
            s.marlin.ok_after_resend = true;
            s.marlin.announce_start = false;
            s.marlin.boot_time = Duration::from_millis(10);
            let run = simulate(&j, &s);
            check(&run, 0).unwrap_or_else(|e| panic!("reset after {reset_after}: {e}"));
            let e = run.result.as_ref().unwrap_err();
            assert_eq!(e.kind, ErrorKind::Reset, "{e}");
            // exactly the first file line that did not run
            let ran = run
                .link
                .printer
                .executed()
                .iter()
                .filter(|x| x.n.is_some_and(|n| n > j.line_base))
                .count();
            let want = j.file_line_from(ran).unwrap();
            let hint = e.resume.as_ref().expect("a resume line");
            if advanced {
                assert!(hint.line <= want, "reset after {reset_after}: {e}");
            } else {
                assert_eq!(hint.line, want, "reset after {reset_after}: {e}");
            }
        }
    }
}

#[test]
fn refused_line_sent_again_does_not_let_a_later_garbled_copy_run_out_of_order() {
    // With a window, a line the firmware refuses makes it refuse every later line in flight;
    // a later line whose `N` a flipped bit turns into `n` runs unchecked meanwhile, ahead of the
    // lines it lacks, and nothing can undo that. Sending the whole window again after each
    // request repeats that exposure (found by the random test, seed 12345 run 654: `G1 Z0.3
    // F600` ran before the heating and homing lines). Here the refused line is refused again
    // when sent the second time, and the second copy of a line after it arrives garbled: the
    // host must have gone back to one line in flight, so that copy comes when it is the next
    // line and the usual check (position, or a harmless repeat) takes care of it.
    let j = std_job();
    let mut garbled_ran = 0;
    for a in [80usize, 95, 110] {
        for later in 1..5 {
            let b = a + later;
            let last_digit = j.wire(a).len() - 2;
            let f = Faults {
                flip_nth: vec![
                    (j.n_of(a), 0, last_digit, 0),
                    (j.n_of(a), 1, last_digit, 0),
                    (j.n_of(b), 1, 0, 5),
                ],
                ..Faults::default()
            };
            let run = simulate(&j, &with_faults(true, f, 34));
            let v = check(&run, 0).unwrap_or_else(|e| panic!("refused {a}, garbled {b}: {e}"));
            match &run.result {
                Ok(s) => assert_eq!(s.outcome, Outcome::Completed, "{v}"),
                Err(e) => panic!("refused {a}, garbled {b}: {e}"),
            }
            garbled_ran += run
                .link
                .printer
                .executed()
                .iter()
                .filter(|e| e.n.is_none() && e.text == j.lines[b].text)
                .count();
        }
    }
    assert!(
        garbled_ran > 0,
        "some garbled copies must have run unchecked"
    );
}

#[test]
fn line_garbled_into_an_unknown_command_is_not_confirmed_by_its_ok() {
    // `N146 G2 ...` with its `N` flipped to `^` is an unnumbered command Marlin does not know:
    // it answers `Unknown command` and `ok`, runs nothing and still expects line 146. Counting
    // that `ok` for the line in flight put the host a line ahead, and a reset right after named
    // a resume line past a line that never ran (found by the sweep, seeds 11 run 1107 and 19
    // run 1292). The host sends the line again instead.
    let j = std_job();
    let moving = moving_lines(&j);
    let mut unknown_seen = 0;
    for &idx in &[moving[10], moving[30], moving[50]] {
        let plain = |reset_after: Option<usize>| {
            let f = Faults {
                flip_exact: vec![(j.n_of(idx), 0, 4)], // `N` -> `^`
                reset_after,
                ..Faults::default()
            };
            simulate(&j, &with_faults(false, f, 35))
        };
        // alone: the line runs once, under its number, and the print completes
        let run = plain(None);
        completes(&run, 0);
        let ran: Vec<_> = run
            .link
            .printer
            .executed()
            .iter()
            .filter(|e| e.text == j.lines[idx].text)
            .collect();
        assert_eq!(ran.len(), 1);
        assert_eq!(ran[0].n, Some(j.n_of(idx)));
        let unknown = run.link.printer.executed().iter().position(|e| !e.known);
        assert!(unknown.is_some(), "the garbled line must reach Marlin");
        unknown_seen += 1;
        // with a reset right after it, the resume line is the first file line that did not run
        let at = unknown.unwrap() + 1;
        for reset_after in at..at + 3 {
            let run = plain(Some(reset_after));
            check(&run, 0).unwrap_or_else(|e| panic!("line {idx} reset {reset_after}: {e}"));
            assert_eq!(run.result.as_ref().unwrap_err().kind, ErrorKind::Reset);
        }
    }
    assert_eq!(unknown_seen, 3);
}

#[test]
fn garbled_position_query_does_not_confirm_the_refused_line() {
    // While the host checks with M114 whether a refused line ran, M114 arrives as `M110` (one
    // bit): Marlin runs that, answers a bare `ok` and no position. The refused line is owed no
    // `ok`; counting this one put the host a line ahead, and the port vanishing right after
    // named a resume line past a line that never ran (found by the sweep, seed 27 run 327).
    let j = job(
        &print_gcode_e(7, 6, 25, false, true),
        &JobOptions::default(),
    );
    let idx = moving_lines(&j)[20];
    assert!(!j.lines[idx].repeat_harmless);
    let last_digit = j.wire(idx).len() - 2;
    let mut garbled = 0;
    for vanish_after in idx + 1..idx + 5 {
        let f = Faults {
            flip_exact: vec![(j.n_of(idx), last_digit, 0)], // refused: checksum
            flip_host_line_exact: vec![("M114".into(), 3, 2)], // `M114` -> `M110`
            vanish_after: Some(vanish_after),
            ..Faults::default()
        };
        let run = simulate(&j, &with_faults(false, f, 36));
        garbled += usize::from(run.link.printer.executed().iter().any(|e| e.text == "M110"));
        check(&run, 0).unwrap_or_else(|e| panic!("vanish after {vanish_after}: {e}"));
        assert_eq!(run.result.as_ref().unwrap_err().kind, ErrorKind::Link);
    }
    assert!(garbled > 0, "M114 must have arrived garbled");
}

#[test]
fn request_below_the_numbering_that_its_error_line_contradicts_is_not_a_reset() {
    // A refused line: `Error:checksum mismatch, Last Line: 104` and `Resend: 105`, the
    // request arriving as `Resend: 005` (one bit) twice in a row, the same garble. Marlin
    // asks for Last Line + 1: a request that disagrees with its `Error:` line is garbled, not a
    // restarted firmware (found by the sweep, seed 91 run 1858).
    let j = std_job();
    for advanced in [false, true] {
        for idx in [4usize, 20, 50] {
            let n = j.n_of(idx);
            let last_digit = j.wire(idx).len() - 2;
            let resend = format!("Resend: {n}");
            let f = Faults {
                flip_exact: vec![(n, last_digit, 0)], // refused: checksum
                flip_reply_exact: vec![(resend.clone(), 8, 0), (resend, 8, 0)], // `1` -> `0`
                ..Faults::default()
            };
            let run = simulate(&j, &with_faults(advanced, f, 38));
            assert_eq!(run.link.counts.flips_to_host, 2, "line {idx}");
            completes(&run, 0);
        }
    }
}
