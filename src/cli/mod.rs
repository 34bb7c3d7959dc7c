//! The command line.

/// Entry point of the `nurbslice` binary; returns the process exit code.
pub fn main() -> i32 {
    eprintln!("nurbslice: no commands yet");
    2
}
