//! The host through a real pseudo-terminal, with the serial-port code a printer gets, against
//! the emulator paced at 250 000 baud (25 000 bytes/s): a representative set of faults in real
//! time, the `send` command end to end.

mod serial_common;

use std::time::Duration;

use nurbslice::serial::cli::{SendArgs, run};
use nurbslice::serial::emulator::{Marlin, MarlinConfig};
use nurbslice::serial::faults::{Faults, FaultyLink};
use nurbslice::serial::host::{ErrorKind, Host, HostConfig, Outcome, Quiet};
use nurbslice::serial::job::{Job, JobOptions};
use nurbslice::serial::pty::PtyPrinter;
use nurbslice::serial::sim::SimRun;
use nurbslice::serial::transport::{RealClock, SerialTransport};
use serial_common::{check, job, print_gcode};

fn marlin(advanced: bool) -> MarlinConfig {
    MarlinConfig {
        advanced_ok: advanced,
        boot_time: Duration::from_millis(300),
        heat_rate: 500.0,
        residency: Duration::from_millis(200),
        home_time: Duration::from_millis(100),
        busy_interval: Duration::from_millis(400),
        ..MarlinConfig::default()
    }
}

fn host_cfg() -> HostConfig {
    HostConfig {
        timeout: Duration::from_millis(800),
        busy_timeout: Duration::from_millis(800),
        connect_retry: Duration::from_millis(500),
        connect_timeout: Duration::from_secs(5),
        ..HostConfig::default()
    }
}

fn pty_run(j: &Job, m: MarlinConfig, faults: Faults, cfg: HostConfig, seed: u64) -> SimRun {
    let link = FaultyLink::new(Marlin::new(m), faults, Some(25_000.0), seed);
    let mut printer = PtyPrinter::spawn(link).expect("pty");
    let port = printer.take_port().expect("slave side");
    let transport = SerialTransport::new(port, printer.path());
    let clock = RealClock::new();
    let mut job_run = j.clone();
    let mut host = Host::new(transport, &clock, cfg);
    let t0 = std::time::Instant::now();
    let result = host.run(&mut job_run, &|| 0, &mut Quiet);
    let sim_time = t0.elapsed();
    drop(host);
    let mut link = printer
        .finish(Duration::from_millis(200))
        .expect("printer thread");
    let later = link.printer.now() + Duration::from_secs(600);
    link.printer.advance(later);
    SimRun {
        result,
        original: j.clone(),
        job: job_run,
        link,
        sim_time,
    }
}

fn std_job() -> Job {
    job(&print_gcode(31, 3, 20, false), &JobOptions::default())
}

#[test]
fn pty_clean_runs_plain_and_advanced() {
    let j = std_job();
    for advanced in [false, true] {
        let run = pty_run(&j, marlin(advanced), Faults::default(), host_cfg(), 1);
        let v = check(&run, 0).unwrap();
        let s = run.result.as_ref().unwrap();
        assert_eq!(s.outcome, Outcome::Completed, "{v}");
        assert_eq!(s.stats.advanced_ok, advanced);
        assert_eq!(s.stats.resend_requests, 0);
        assert_eq!(run.link.printer.stats.rx_overflow_bytes, 0);
    }
}

#[test]
fn pty_noisy_link_every_line_once() {
    let j = std_job();
    for (advanced, seed) in [(false, 2), (true, 3)] {
        let f = Faults {
            flip_to_printer: 0.08,
            flip_to_host: 0.03,
            drop_to_printer: 0.01,
            drop_to_host: 0.01,
            dup_ok: 0.03,
            garbage_to_host: 0.02,
            spurious_resend: 0.02,
            ..Faults::default()
        };
        let run = pty_run(&j, marlin(advanced), f, host_cfg(), seed);
        let v = check(&run, if advanced { 0 } else { run.link.counts.dup_oks })
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(run.link.counts.flips_to_printer > 0);
        match &run.result {
            Ok(s) => assert_eq!(s.outcome, Outcome::Completed, "{v}"),
            Err(e) => panic!("noisy pty run failed: {e}"),
        }
    }
}

#[test]
fn pty_reset_and_vanish_stop_with_resume_line() {
    let j = std_job();
    let f = Faults {
        reset_after: Some(30),
        ..Faults::default()
    };
    let run = pty_run(&j, marlin(false), f, host_cfg(), 4);
    check(&run, 0).unwrap();
    let e = run.result.as_ref().unwrap_err();
    assert_eq!(e.kind, ErrorKind::Reset, "{e}");
    assert!(e.resume.is_some());

    let f = Faults {
        vanish_after: Some(40),
        ..Faults::default()
    };
    let run = pty_run(&j, marlin(true), f, host_cfg(), 5);
    check(&run, 0).unwrap();
    let e = run.result.as_ref().unwrap_err();
    assert_eq!(e.kind, ErrorKind::Link, "{e}");
    assert!(e.resume.is_some());
}

#[test]
fn pty_real_time_busy_period_longer_than_the_timeout() {
    // 2.5 s of `busy: processing` every 0.4 s, with a 0.8 s timeout: no probe may fire.
    let j = std_job();
    let f = Faults {
        slow_command: Some((25, Duration::from_millis(2500))),
        ..Faults::default()
    };
    let run = pty_run(&j, marlin(false), f, host_cfg(), 6);
    check(&run, 0).unwrap();
    let s = run.result.as_ref().unwrap();
    assert_eq!(s.outcome, Outcome::Completed);
    assert_eq!(s.stats.timeouts, 0);
    assert!(run.sim_time >= Duration::from_millis(2500));
}

fn write_temp(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("nurbslice-serial-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn args(file: std::path::PathBuf, port: &str) -> SendArgs {
    SendArgs {
        file,
        port: Some(port.to_string()),
        baud: 250_000,
        from_line: None,
        dry_run: false,
        force: false,
        window: 8,
        timeout: 1.0,
        max_timeouts: 5,
        quiet: true,
        stop_gcode: nurbslice::serial::job::DEFAULT_STOP.to_string(),
        resume_prelude: String::new(),
        resume_lift: 2.0,
        connect_timeout: 5.0,
        trace: false,
    }
}

#[test]
fn send_command_end_to_end_over_a_pty() {
    let text = print_gcode(32, 2, 15, false);
    let file = write_temp("ok.gcode", &text);
    let printer = PtyPrinter::spawn(FaultyLink::new(
        Marlin::new(marlin(true)),
        Faults::default(),
        Some(25_000.0),
        7,
    ))
    .unwrap();
    let code = run(&args(file, printer.path()));
    assert_eq!(code, 0);
    let link = printer.finish(Duration::from_millis(100)).unwrap();
    let prog = serial_common::program(&text);
    let ran: Vec<&str> = link
        .printer
        .executed()
        .iter()
        .filter(|e| e.n.is_some_and(|n| n > 100))
        .map(|e| e.text.as_str())
        .collect();
    let want: Vec<&str> = prog
        .commands
        .iter()
        .map(|c| c.text.as_str())
        .chain(["M105"])
        .collect();
    assert_eq!(ran, want);
}

#[test]
fn send_command_refuses_before_sending_anything() {
    // a line of 95+ characters once numbered
    let long = format!("G1 X1 Y1 ; ok\nM117 {}\nG1 X2\n", "A".repeat(90));
    let file = write_temp("long.gcode", &long);
    let printer = PtyPrinter::spawn(FaultyLink::new(
        Marlin::new(marlin(false)),
        Faults::default(),
        Some(25_000.0),
        8,
    ))
    .unwrap();
    assert_eq!(run(&args(file, printer.path())), 2);
    // G5 on a printer without BEZIER_CURVE_SUPPORT
    let file = write_temp("g5.gcode", "G28\nG1 X0 Y0\nG5 I1 J0 P-1 Q0 X5 Y5 E1\n");
    assert_eq!(run(&args(file, printer.path())), 3);
    let link = printer.finish(Duration::from_millis(100)).unwrap();
    // only the probe was numbered and run (Marlin did not know it): nothing from the files
    let ran: Vec<&str> = link
        .printer
        .executed()
        .iter()
        .filter(|e| e.n.is_some_and(|n| n > 100))
        .map(|e| e.text.as_str())
        .collect();
    assert_eq!(ran, vec!["G5"]);
}

fn bin() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_nurbslice"))
}

/// File lines of the numbered job lines among `executed`, in order, checking the text.
fn file_lines_ran(executed: &[nurbslice::serial::emulator::Executed], j: &Job) -> Vec<usize> {
    executed
        .iter()
        .inspect(|e| {
            if let Some(l) =
                e.n.filter(|&n| n > j.line_base)
                    .and_then(|n| j.lines.get((n - j.line_base - 1) as usize))
            {
                assert_eq!(e.text, l.text, "N{:?}", e.n);
            }
        })
        .filter_map(|e| e.n.filter(|&n| n > j.line_base))
        .filter_map(|n| j.lines.get((n - j.line_base - 1) as usize))
        .filter_map(|l| l.file_line)
        .collect()
}

#[test]
fn send_dry_run_prints_numbered_checksummed_lines_only() {
    let text = print_gcode(33, 2, 10, false);
    let file = write_temp("dry.gcode", &text);
    let out = bin()
        .args(["send", file.to_str().unwrap(), "--dry-run", "--quiet"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = stdout.lines().collect();
    let prog = serial_common::program(&text);
    assert_eq!(
        lines.len(),
        prog.commands.len() + 2,
        "M110, the file's commands, the sentinel"
    );
    assert_eq!(
        lines[0],
        format!("N100 M110 N100*{}", xor("N100 M110 N100"))
    );
    for (k, l) in lines.iter().enumerate() {
        let (body, cs) = l.rsplit_once('*').unwrap();
        assert_eq!(cs.parse::<u8>().unwrap(), xor(body), "{l}");
        assert!(body.starts_with(&format!("N{} ", 100 + k)), "{l}");
        assert!(!l.contains(';') && l.len() <= 95, "{l}");
        if (1..=prog.commands.len()).contains(&k) {
            assert_eq!(
                &body[format!("N{} ", 100 + k).len()..],
                prog.commands[k - 1].text
            );
        }
    }
}

/// XOR of the bytes, computed here independently of the crate.
fn xor(s: &str) -> u8 {
    let mut x = 0u8;
    for b in s.bytes() {
        x ^= b;
    }
    x
}

fn slow_printer(seed: u64) -> PtyPrinter {
    let m = MarlinConfig {
        exec_time: Duration::from_millis(20),
        ..marlin(true)
    };
    PtyPrinter::spawn(FaultyLink::new(
        Marlin::new(m),
        Faults::default(),
        Some(25_000.0),
        seed,
    ))
    .unwrap()
}

#[test]
fn ctrl_c_over_a_pty_stops_safely_and_from_line_resumes_exactly_where_it_stopped() {
    let text = print_gcode(34, 6, 25, false);
    let file = write_temp("ctrlc.gcode", &text);
    let j = job(&text, &JobOptions::default());
    let stop = "M104 S0|M140 S0|M107|G91|G1 Z3 F600|G90";
    // 1. print, Ctrl-C (a real SIGINT to the process) part-way
    let printer = slow_printer(9);
    let mut child = bin()
        .args(["send", file.to_str().unwrap(), "--port", printer.path()])
        .args(["--timeout", "2", "--stop-gcode", stop])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // wait for the handshake (the handler is installed before it), then let it print a while
    let mut stderr = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut err = String::new();
    while !err.contains("connected") {
        let mut l = String::new();
        if std::io::BufRead::read_line(&mut stderr, &mut l).unwrap() == 0 {
            panic!("send ended before connecting: {err}");
        }
        err.push_str(&l);
    }
    std::thread::sleep(Duration::from_millis(1500));
    // SAFETY: plain kill(2) on the child we spawned.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    std::io::Read::read_to_string(&mut stderr, &mut err).unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{err}");
    let link = printer.finish(Duration::from_millis(300)).unwrap();
    let resume: usize = err
        .split("--from-line ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no resume line in: {err}"));
    assert!(
        err.contains(&format!("resume from file line {resume}")),
        "{err}"
    );
    // every file command before the resume line ran once, in order; none from it on (the stop
    // sequence and its sentinel M105, last, are numbered after the last line sent)
    let ex = link.printer.executed();
    let ran = file_lines_ran(&ex[..ex.len() - 7], &j);
    let want: Vec<usize> = j
        .lines
        .iter()
        .filter_map(|l| l.file_line)
        .filter(|&l| l < resume)
        .collect();
    assert!(
        want.len() > 20 && want.len() + 20 < j.file_commands,
        "stopped at {resume}"
    );
    assert_eq!(ran, want);
    // the printer finished its buffer, then ran the configured stop sequence, last
    let tail: Vec<&str> = link
        .printer
        .executed()
        .iter()
        .rev()
        .take(7)
        .map(|e| e.text.as_str())
        .collect();
    let mut seq: Vec<&str> = stop.split('|').chain(["M105"]).collect();
    seq.reverse();
    assert_eq!(tail, seq);
    // 2. resume with --from-line on the (power-cycled) printer
    let printer = slow_printer(10);
    let out = bin()
        .args([
            "send",
            file.to_str().unwrap(),
            "--port",
            printer.path(),
            "--quiet",
        ])
        .args(["--timeout", "2", "--from-line", &resume.to_string()])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let link2 = printer.finish(Duration::from_millis(300)).unwrap();
    let prog = serial_common::program(&text);
    let j2 = Job::new(
        &prog,
        &JobOptions {
            from_line: Some(resume),
            ..JobOptions::default()
        },
    )
    .unwrap();
    let ran2 = file_lines_ran(link2.printer.executed(), &j2);
    let rest: Vec<usize> = prog
        .commands
        .iter()
        .map(|c| c.line)
        .filter(|&l| l >= resume)
        .collect();
    assert_eq!(ran2, rest, "the rest of the file, each command once");
    // together: the whole file once
    let mut all = ran.clone();
    all.extend(&ran2);
    assert_eq!(
        all,
        prog.commands.iter().map(|c| c.line).collect::<Vec<_>>()
    );
    // it re-heated before the first file command, and ends where the whole print ends
    let ex = link2.printer.executed();
    let first_file = ex
        .iter()
        .position(|e| {
            e.text
                == prog
                    .commands
                    .iter()
                    .find(|c| c.line == resume)
                    .unwrap()
                    .text
        })
        .unwrap();
    assert!(ex[..first_file].iter().any(|e| e.text == "M109 S210"));
    assert!(ex[..first_file].iter().any(|e| e.text == "M190 S60"));
    assert!(ex[..first_file].iter().any(|e| e.text.starts_with("G92 E")));
    let end = j.lines.last().unwrap().pos_after;
    let pos = link2.printer.position();
    for k in 0..4 {
        assert!(
            (end[k].unwrap() - pos[k]).abs() < 1e-3,
            "ends at {pos:?}, the file at {end:?}"
        );
    }
}
