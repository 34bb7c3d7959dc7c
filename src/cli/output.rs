//! Output files written atomically: a temporary file next to the target, renamed over it only
//! once everything is written and flushed. A failure removes the temporary file and leaves any
//! earlier file at the target untouched; `-` means standard output.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Write `path` (or stdout for `-`) through `body`; returns what `body` returns.
pub fn write_output<T, E>(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> Result<T, E>,
) -> anyhow::Result<T>
where
    E: Into<anyhow::Error>,
{
    if path.as_os_str() == "-" {
        let stdout = std::io::stdout();
        let mut w = BufWriter::new(stdout.lock());
        let r = body(&mut w).map_err(Into::into)?;
        w.flush()
            .map_err(|e| anyhow::anyhow!("writing to standard output: {e}"))?;
        return Ok(r);
    }
    let tmp = temp_path(path);
    let result = (|| -> anyhow::Result<T> {
        let f = std::fs::File::create(&tmp)
            .map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", tmp.display()))?;
        let mut w = BufWriter::new(f);
        let r = body(&mut w).map_err(Into::into)?;
        let f = w
            .into_inner()
            .map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e.error()))?;
        f.sync_all()
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        std::fs::rename(&tmp, path)
            .map_err(|e| anyhow::anyhow!("{}: cannot rename into place: {e}", path.display()))?;
        Ok(r)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Write `text` to `path` atomically.
pub fn write_text(path: &Path, text: &str) -> anyhow::Result<()> {
    write_output(path, |w| w.write_all(text.as_bytes()))
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    dir.join(format!(".{name}.{}.tmp", std::process::id()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failure_leaves_no_file_and_keeps_the_old_one() {
        let dir = std::env::temp_dir().join(format!("nurbslice-out-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("a.gcode");
        write_text(&f, "old").unwrap();
        let r: anyhow::Result<()> = write_output(&f, |w| {
            w.write_all(b"partial")?;
            Err(anyhow::anyhow!("boom"))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "old");
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left.len(), 1, "{left:?}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
