//! The emulated printer on a pseudo-terminal, in a thread, in real time: the host talks to it
//! through the same serial-port code it uses for a real printer.

use std::io::{Read, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};

use crate::serial::faults::FaultyLink;

/// A running pty printer. Drop or [`PtyPrinter::finish`] stops it.
pub struct PtyPrinter {
    path: String,
    slave: Option<TTYPort>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<FaultyLink>>,
}

impl PtyPrinter {
    /// Start `link` on a new pty pair.
    pub fn spawn(link: FaultyLink) -> Result<PtyPrinter, String> {
        let (mut master, slave) = TTYPort::pair().map_err(|e| format!("cannot open a pty: {e}"))?;
        let path = slave
            .name()
            .ok_or_else(|| "the pty has no name".to_string())?;
        let stop = Arc::new(AtomicBool::new(false));
        let stop2 = stop.clone();
        let thread = std::thread::spawn(move || {
            let mut link = link;
            let origin = Instant::now();
            let mut buf = [0u8; 4096];
            while !stop2.load(Ordering::SeqCst) {
                let now = origin.elapsed();
                let wait = link
                    .next_event()
                    .map(|t| t.saturating_sub(now))
                    .unwrap_or(Duration::from_millis(2))
                    .clamp(Duration::from_micros(100), Duration::from_millis(2));
                let _ = master.set_timeout(wait);
                match master.read(&mut buf) {
                    Ok(n) if n > 0 => link.host_write(origin.elapsed(), &buf[..n]),
                    Ok(_) => {}
                    Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                    Err(_) => std::thread::sleep(Duration::from_millis(1)),
                }
                let out = link.pump(origin.elapsed());
                if link.vanished() {
                    break;
                }
                if !out.is_empty() {
                    let _ = master.write_all(&out);
                }
            }
            drop(master);
            link
        });
        Ok(PtyPrinter {
            path,
            slave: Some(slave),
            stop,
            thread: Some(thread),
        })
    }

    /// Path of the slave side (`/dev/pts/N`), to open like a serial port.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// The slave side opened by the pair, for a host that does not open the path itself.
    pub fn take_port(&mut self) -> Option<TTYPort> {
        self.slave.take()
    }

    /// Stop the printer thread after letting it run `settle` more, and return the link with the
    /// emulator (its executed list).
    pub fn finish(mut self, settle: Duration) -> Result<FaultyLink, String> {
        std::thread::sleep(settle);
        self.stop.store(true, Ordering::SeqCst);
        match self.thread.take().map(|t| t.join()) {
            Some(Ok(link)) => Ok(link),
            _ => Err("the pty printer thread failed".to_string()),
        }
    }
}

impl Drop for PtyPrinter {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
