//! Running the command-line binary from an integration test.
//!
//! Cargo tells an integration test where the package's binaries are
//! (`CARGO_BIN_EXE_<name>`) and where it may write (`CARGO_TARGET_TMPDIR`)
//! only at compile time of that test, so both are passed in:
//!
//! ```ignore
//! use flexjoint_testkit::cli::{scratch_dir, stdout_json, Cli};
//!
//! let cli = Cli::new(env!("CARGO_BIN_EXE_flexjoint"));
//! let dir = scratch_dir(env!("CARGO_TARGET_TMPDIR"), "cli-inspect");
//! let out = cli.run(&["inspect", "robot.toml", "--json"]);
//! let report = stdout_json(&out);
//! ```
//!
//! These are test helpers: they panic, with a message, when the binary
//! cannot be spawned or a file cannot be written.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A command-line binary under test.
#[derive(Debug, Clone)]
pub struct Cli {
    bin: PathBuf,
}

impl Cli {
    /// The binary at `bin`, usually `env!("CARGO_BIN_EXE_<name>")`.
    #[must_use]
    pub fn new(bin: impl AsRef<OsStr>) -> Self {
        Self {
            bin: PathBuf::from(bin.as_ref()),
        }
    }

    /// A [`Command`] for the binary, to add arguments, a working directory
    /// or environment variables before running it.
    #[must_use]
    pub fn command(&self) -> Command {
        Command::new(&self.bin)
    }

    /// Runs the binary with `args` to completion and returns its exit
    /// status, stdout and stderr.
    ///
    /// # Panics
    /// When the binary cannot be spawned.
    #[must_use]
    pub fn run<S: AsRef<OsStr>>(&self, args: &[S]) -> Output {
        match self.command().args(args).output() {
            Ok(out) => out,
            Err(e) => panic!("cannot run {}: {e}", self.bin.display()),
        }
    }
}

/// An empty directory `root/name` for one test: removed with its contents
/// if it exists, then created (with missing parents).
///
/// # Panics
/// When the directory cannot be created.
pub fn scratch_dir(root: impl AsRef<Path>, name: &str) -> PathBuf {
    let d = root.as_ref().join(name);
    let _ = std::fs::remove_dir_all(&d);
    if let Err(e) = std::fs::create_dir_all(&d) {
        panic!("cannot create {}: {e}", d.display());
    }
    d
}

/// Writes `text` to `dir/name` and returns the path.
///
/// # Panics
/// When the file cannot be written.
pub fn write_file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    if let Err(e) = std::fs::write(&p, text) {
        panic!("cannot write {}: {e}", p.display());
    }
    p
}

/// The JSON document a successful run printed on stdout.
///
/// # Panics
/// When the run failed (the message shows the exit code and stderr) or
/// stdout is not JSON.
#[must_use]
pub fn stdout_json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "exit {:?}, stderr: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    match serde_json::from_slice(&out.stdout) {
        Ok(v) => v,
        Err(e) => panic!(
            "stdout is not JSON ({e}): {}",
            String::from_utf8_lossy(&out.stdout)
        ),
    }
}
