//! Reading user input files with limits.

use std::fs::{File, Metadata};
use std::io::{self, Read};
use std::path::Path;

use crate::ModelError;

/// Largest input file [`read_input_file`] reads: 16 MiB. Robot files,
/// URDFs and scenario files are a few kilobytes to a few megabytes.
pub const MAX_INPUT_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// Reads a user input file as UTF-8 text, at most [`MAX_INPUT_FILE_BYTES`].
///
/// `what` names the kind of file expected (e.g. `"robot file"`, `"URDF"`,
/// `"scenario file"`); it appears in the messages. See
/// [`read_input_file_with_limit`] for what is checked.
///
/// # Errors
/// As [`read_input_file_with_limit`].
pub fn read_input_file(path: impl AsRef<Path>, what: &str) -> Result<String, ModelError> {
    read_input_file_with_limit(path, what, MAX_INPUT_FILE_BYTES)
}

/// Reads a user input file as UTF-8 text, at most `max_bytes` bytes.
///
/// Only regular files (or symbolic links to one) are read: the file type
/// is checked with the path's metadata before the file is opened, and
/// again on what was opened (the open does not block, so a named pipe put
/// at the path in between cannot hang it), so a named pipe without a
/// writer is reported instead of blocking, and a
/// device such as `/dev/zero` is reported instead of read without end. The
/// size given by the metadata must not exceed `max_bytes`, and the read
/// itself stops after `max_bytes + 1` bytes, so a file that grows while it
/// is read is also reported rather than read past the limit.
///
/// # Errors
/// [`ModelError::Io`] naming the path, one line `PATH: cannot read file:
/// ...`: the path does not exist or cannot be opened or read (the
/// operating-system error), it is a directory, named pipe, character or
/// block device or socket (named), it is larger than `max_bytes` (with its
/// size), or its content is not UTF-8 (with the byte offset).
pub fn read_input_file_with_limit(
    path: impl AsRef<Path>,
    what: &str,
    max_bytes: u64,
) -> Result<String, ModelError> {
    let path = path.as_ref();
    let fail = |source: io::Error| ModelError::Io {
        path: path.display().to_string(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(fail)?;
    check_regular(&meta, what).map_err(fail)?;
    check_size(meta.len(), what, max_bytes).map_err(fail)?;
    let file = open_nonblocking(path).map_err(fail)?;
    // the path may have been replaced between the two calls: check what
    // was opened (non-blocking, so that a named pipe put there meanwhile
    // cannot block the open)
    let opened = file.metadata().map_err(fail)?;
    check_regular(&opened, what).map_err(fail)?;
    let capacity = usize::try_from(opened.len().min(max_bytes)).unwrap_or(0);
    let mut bytes = Vec::with_capacity(capacity);
    file.take(max_bytes.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(fail)?;
    if bytes.len() as u64 > max_bytes {
        return Err(fail(io::Error::new(
            io::ErrorKind::FileTooLarge,
            format!(
                "the {what} grew beyond the limit of {} while it was read",
                show_bytes(max_bytes)
            ),
        )));
    }
    String::from_utf8(bytes).map_err(|e| {
        fail(io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "the {what} is not valid UTF-8 text (byte {})",
                e.utf8_error().valid_up_to()
            ),
        ))
    })
}

/// An error unless `meta` describes a regular file.
fn check_regular(meta: &Metadata, what: &str) -> io::Result<()> {
    if meta.is_file() {
        return Ok(());
    }
    Err(io::Error::new(
        io::ErrorKind::InvalidInput,
        format!(
            "the {what} is {}, not a regular file",
            file_kind(&meta.file_type())
        ),
    ))
}

/// An error when `len` exceeds `max_bytes`.
fn check_size(len: u64, what: &str, max_bytes: u64) -> io::Result<()> {
    if len <= max_bytes {
        return Ok(());
    }
    Err(io::Error::new(
        io::ErrorKind::FileTooLarge,
        format!(
            "the {what} is {}, above the limit of {}",
            show_bytes(len),
            show_bytes(max_bytes)
        ),
    ))
}

/// What a non-regular file is, with an article.
fn file_kind(t: &std::fs::FileType) -> &'static str {
    if t.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a named pipe (FIFO)";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "a special file"
}

/// A byte count as `N bytes`, with MiB for large ones.
fn show_bytes(n: u64) -> String {
    const MIB: u64 = 1024 * 1024;
    if n >= MIB && n % MIB == 0 {
        format!("{} MiB ({n} bytes)", n / MIB)
    } else if n >= MIB {
        #[allow(clippy::cast_precision_loss)] // a display value
        let mib = n as f64 / MIB as f64;
        format!("{mib:.1} MiB ({n} bytes)")
    } else {
        format!("{n} bytes")
    }
}

/// Opens `path` for reading without blocking on a named pipe that has no
/// writer (`O_NONBLOCK`; reads of regular files are unaffected by it).
fn open_nonblocking(path: &Path) -> io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    options.open(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn a_pipe_swapped_in_after_the_type_check_does_not_block_the_open() {
        // the race, made deterministic: the open of read_input_file_with_limit
        // meets a FIFO without a writer
        let d = scratch("swapped-pipe");
        let fifo = d.join("robot.toml");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        assert!(made.is_ok_and(|s| s.success()), "mkfifo failed");
        let (tx, rx) = std::sync::mpsc::channel();
        let path = fifo.clone();
        std::thread::spawn(move || {
            let opened = open_nonblocking(&path).and_then(|f| f.metadata());
            let _ = tx.send(opened.map(|m| m.file_type().is_fifo()));
        });
        use std::os::unix::fs::FileTypeExt;
        let got = rx
            .recv_timeout(std::time::Duration::from_secs(5))
            .expect("the open blocked on a named pipe");
        assert!(got.unwrap(), "opened something else");
        // and the type check on what was opened refuses it
        let f = open_nonblocking(&fifo).unwrap();
        let e = check_regular(&f.metadata().unwrap(), "robot file").unwrap_err();
        assert!(e.to_string().contains("named pipe"), "{e}");
    }

    fn scratch(test: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!(
            "flexjoint-model-input-{}-{test}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn reads_a_regular_file() {
        let d = scratch("regular");
        let f = d.join("a.toml");
        std::fs::write(&f, "x = 1\n").unwrap();
        assert_eq!(read_input_file(&f, "robot file").unwrap(), "x = 1\n");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn size_limit_names_the_size() {
        let d = scratch("size");
        let f = d.join("big.urdf");
        std::fs::write(&f, vec![b' '; 2000]).unwrap();
        assert_eq!(
            read_input_file_with_limit(&f, "URDF", 2000).unwrap().len(),
            2000
        );
        let e = read_input_file_with_limit(&f, "URDF", 1999)
            .unwrap_err()
            .to_string();
        assert!(e.contains("big.urdf: cannot read file:"), "{e}");
        assert!(
            e.contains("2000 bytes, above the limit of 1999 bytes"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn missing_file_and_directory() {
        let d = scratch("dir");
        let e = read_input_file(d.join("nope.toml"), "robot file")
            .unwrap_err()
            .to_string();
        assert!(e.contains("nope.toml: cannot read file:"), "{e}");
        let e = read_input_file(&d, "robot file").unwrap_err().to_string();
        assert!(
            e.contains("the robot file is a directory, not a regular file"),
            "{e}"
        );
        assert!(e.starts_with(&d.display().to_string()), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn invalid_utf8_names_the_offset() {
        let d = scratch("utf8");
        let f = d.join("x.urdf");
        std::fs::write(&f, b"<robot>\xff</robot>").unwrap();
        let e = read_input_file(&f, "URDF").unwrap_err().to_string();
        assert!(e.contains("not valid UTF-8 text (byte 7)"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[cfg(unix)]
    #[test]
    fn devices_are_refused_without_reading() {
        let e = read_input_file("/dev/zero", "scenario file")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "/dev/zero: cannot read file: the scenario file is a character device, not a regular file"
        );
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_without_writer_is_refused_without_blocking() {
        let d = scratch("fifo");
        let f = d.join("pipe.toml");
        let made = std::process::Command::new("mkfifo").arg(&f).status();
        if !made.is_ok_and(|s| s.success()) {
            // no mkfifo on this system: nothing to test
            return;
        }
        let e = read_input_file(&f, "robot file").unwrap_err().to_string();
        assert!(e.contains("pipe.toml: cannot read file: the robot file is a named pipe (FIFO), not a regular file"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
