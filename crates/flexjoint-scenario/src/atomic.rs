//! Output files written whole or not at all.
//!
//! Every output of a run or an identification is written to a temporary
//! sibling (`.<name>.<pid>.partial.<ext>`, in the same folder, so the
//! rename cannot cross file systems) and renamed over the final name only
//! once it is complete and flushed. A run that fails or is killed while
//! writing therefore leaves the previous file of that name untouched, and
//! never a truncated file under the final name; the temporary file is
//! removed when the write fails.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// The temporary sibling of `path` that [`write_atomically`] writes first;
/// it keeps the extension (the figure backends choose the format by it).
#[must_use]
pub fn partial_path(path: &Path) -> PathBuf {
    let name = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let ext = path
        .extension()
        .map_or_else(String::new, |e| format!(".{}", e.to_string_lossy()));
    path.with_file_name(format!(".{name}.{}.partial{ext}", std::process::id()))
}

/// Produces `path` through [`partial_path`]: `produce` writes the
/// temporary file (given its path), which is then synced and renamed over
/// `path`. On an error from `produce` or the rename, the temporary file is
/// removed and `path` keeps what it had.
///
/// # Errors
/// What `produce` returns, or the operating system's error of the sync or
/// the rename, through `io_error`.
pub fn produce_atomically<E>(
    path: &Path,
    produce: impl FnOnce(&Path) -> Result<(), E>,
    io_error: impl FnOnce(io::Error) -> E,
) -> Result<(), E> {
    let partial = partial_path(path);
    let result = produce(&partial).and_then(|()| {
        File::open(&partial)
            .and_then(|f| f.sync_all())
            .and_then(|()| std::fs::rename(&partial, path))
            .map_err(io_error)
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&partial);
    }
    result
}

/// Writes `path` whole or not at all through a buffered writer
/// ([`produce_atomically`]).
///
/// # Errors
/// The operating system's error of creating, writing, syncing or renaming.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> io::Result<()> {
    produce_atomically(
        path,
        |partial: &Path| {
            let mut w = BufWriter::new(File::create(partial)?);
            write(&mut w)?;
            w.flush()
        },
        |e| e,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("flexjoint-atomic-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn entries(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_complete_write_replaces_the_file_and_leaves_nothing_else() {
        let d = dir("complete");
        let p = d.join("trace.csv");
        std::fs::write(&p, "old\n").unwrap();
        write_atomically(&p, |w| w.write_all(b"new\n")).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "new\n");
        assert_eq!(entries(&d), vec!["trace.csv".to_owned()]);
        assert!(partial_path(&p).to_string_lossy().ends_with(".partial.csv"));
    }

    #[test]
    fn a_failed_write_keeps_the_previous_file_and_removes_the_partial_one() {
        let d = dir("failed");
        let p = d.join("summary.json");
        std::fs::write(&p, "{\"status\": \"completed\"}\n").unwrap();
        let e = write_atomically(&p, |w| {
            w.write_all(b"{\"status\": ")?;
            w.flush()?;
            Err(io::Error::other("disk full"))
        })
        .unwrap_err();
        assert_eq!(e.to_string(), "disk full");
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "{\"status\": \"completed\"}\n"
        );
        assert_eq!(entries(&d), vec!["summary.json".to_owned()]);
    }
}
