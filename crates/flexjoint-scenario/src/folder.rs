//! Self-describing, non-destructive output folders.
//!
//! A run (or an identification) writes every file into a fresh staging
//! folder `DIR/.staging-<pid>/`. Only once it has finished, completed,
//! diverged, failed or interrupted, [`Staging::commit`] writes
//! `manifest.json` (every file with its size and SHA-256, the status and
//! the flexjoint version) and moves the run into place:
//!
//! - `DIR/` holds the latest finished run, whatever its status;
//! - `DIR/previous/` holds the most recent *completed* run before it: the
//!   run being replaced moves there only when its manifest says
//!   `completed` (replacing the older `previous/`); a run that diverged,
//!   failed or was interrupted is discarded when the next one lands. Two
//!   failed runs in a row therefore never push the last completed run out:
//!   it is always at `DIR/` or at `DIR/previous/`.
//!
//! The move is a short sequence of renames within `DIR`, recorded first in
//! a journal `DIR/.commit.json`; a process killed during it leaves the
//! journal, and the next run (or [`recover`]) finishes the move before
//! doing anything else. Files in `DIR` that no manifest lists (other than
//! the outputs of a folder written before manifests existed) are left
//! alone. Staging folders of processes that no longer run are removed by
//! the next run. One run at a time per folder.

use std::collections::BTreeSet;
use std::fs;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::atomic::write_atomically;

/// Name of the manifest, written last.
pub const MANIFEST: &str = "manifest.json";
/// Subfolder that keeps the most recent completed run before the current one.
pub const PREVIOUS: &str = "previous";
const JOURNAL: &str = ".commit.json";
const STAGING_PREFIX: &str = ".staging-";
const PREVIOUS_NEXT: &str = ".previous-next";
const PREVIOUS_OLD: &str = ".previous-old";

/// How a run ended, as written in its manifest (and summary.json).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// The run reached its duration and every output was written.
    Completed,
    /// The state or the controller's torque left the finite or configured range.
    Diverged,
    /// The simulation, or writing an output, failed otherwise.
    Failed,
    /// Stopped from outside (SIGINT) before its duration.
    Interrupted,
}

impl RunStatus {
    /// The status as written: `completed`, `diverged`, `failed` or `interrupted`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Completed => "completed",
            Self::Diverged => "diverged",
            Self::Failed => "failed",
            Self::Interrupted => "interrupted",
        }
    }
}

/// One file of a run.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileEntry {
    /// Name relative to the run folder (no path separators).
    pub name: String,
    /// Size, bytes.
    pub bytes: u64,
    /// SHA-256 of the content, lowercase hex.
    pub sha256: String,
}

/// The content of `manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Format of this file (1).
    pub format: u32,
    /// Version of flexjoint that wrote the run.
    pub flexjoint_version: String,
    /// How the run ended.
    pub status: RunStatus,
    /// Why it did not complete, when it did not.
    #[serde(default)]
    pub error: Option<String>,
    /// Every file of the run but the manifest, sorted by name.
    pub files: Vec<FileEntry>,
}

/// Why a folder does not match its manifest.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ManifestError {
    /// No manifest.json (not a run folder, or a run still being written).
    #[error("{}: no manifest.json (not a complete run folder)", dir.display())]
    Missing {
        /// The folder.
        dir: PathBuf,
    },
    /// An update of the folder was interrupted (its journal is still there).
    #[error("{}: an update of the folder was interrupted; the next run into it completes it", dir.display())]
    Pending {
        /// The folder.
        dir: PathBuf,
    },
    /// manifest.json is not readable or not a manifest.
    #[error("{}: {message}", path.display())]
    Malformed {
        /// The manifest.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A listed file is missing, or its size or hash differs.
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What differs.
        message: String,
    },
}

/// SHA-256 (lowercase hex) and size of the file at `path`.
///
/// # Errors
/// The operating system's error of reading it.
pub fn hash_file(path: &Path) -> io::Result<(String, u64)> {
    let mut f = fs::File::open(path)?;
    let mut h = Sha256::new();
    let mut buf = vec![0_u8; 1 << 16];
    let mut bytes = 0_u64;
    loop {
        let k = f.read(&mut buf)?;
        if k == 0 {
            break;
        }
        h.update(&buf[..k]);
        bytes += k as u64;
    }
    let hex = h.finalize().iter().fold(String::new(), |mut s, b| {
        s.push_str(&format!("{b:02x}"));
        s
    });
    Ok((hex, bytes))
}

/// True for a name a manifest may list: a plain file name, not hidden,
/// not the manifest itself.
fn plain_name(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with('.')
        && name != MANIFEST
        && !name.contains(['/', '\\'])
        && Path::new(name).file_name().is_some_and(|n| n == name)
}

/// Reads and parses `dir/manifest.json` without checking the files.
///
/// # Errors
/// [`ManifestError::Missing`] or [`ManifestError::Malformed`].
pub fn read_manifest(dir: &Path) -> Result<Manifest, ManifestError> {
    let path = dir.join(MANIFEST);
    let text = match fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            return Err(ManifestError::Missing {
                dir: dir.to_path_buf(),
            })
        }
        Err(e) => {
            return Err(ManifestError::Malformed {
                path,
                message: format!("cannot read: {e}"),
            })
        }
    };
    let m: Manifest = serde_json::from_str(&text).map_err(|e| ManifestError::Malformed {
        path: path.clone(),
        message: format!("not a run manifest: {e}"),
    })?;
    if let Some(f) = m.files.iter().find(|f| !plain_name(&f.name)) {
        return Err(ManifestError::Malformed {
            path,
            message: format!("lists '{}', which is not a plain file name", f.name),
        });
    }
    Ok(m)
}

/// Checks every file `dir/manifest.json` lists: present, of the listed
/// size and SHA-256. Returns the manifest.
///
/// # Errors
/// [`ManifestError::Pending`] when the folder's last update was
/// interrupted, [`ManifestError::Missing`] / [`ManifestError::Malformed`]
/// for the manifest, [`ManifestError::File`] naming the first file that is
/// missing, truncated or modified.
pub fn verify_manifest(dir: &Path) -> Result<Manifest, ManifestError> {
    if dir.join(JOURNAL).exists() {
        return Err(ManifestError::Pending {
            dir: dir.to_path_buf(),
        });
    }
    let m = read_manifest(dir)?;
    for f in &m.files {
        let path = dir.join(&f.name);
        let (hash, bytes) = hash_file(&path).map_err(|e| ManifestError::File {
            path: path.clone(),
            message: format!("listed in the manifest but cannot be read: {e}"),
        })?;
        if bytes != f.bytes {
            return Err(ManifestError::File {
                path,
                message: format!(
                    "{bytes} bytes, the manifest lists {} (truncated or modified)",
                    f.bytes
                ),
            });
        }
        if hash != f.sha256 {
            return Err(ManifestError::File {
                path,
                message: "SHA-256 differs from the manifest (modified)".to_owned(),
            });
        }
    }
    Ok(m)
}

/// The commit in progress, as recorded in the journal.
#[derive(Debug, Serialize, Deserialize)]
struct Journal {
    /// Name of the staging folder inside the output folder.
    staging: String,
    /// True when the run at the top of the folder moves to `previous/`.
    keep_current: bool,
}

fn ignore_missing(r: io::Result<()>) -> io::Result<()> {
    match r {
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        other => other,
    }
}

/// Performs (or, after a kill, finishes) the commit `j` in `dir`. Every step
/// can be repeated: the manifest of a folder moves last, so a manifest still
/// in place means its files have not all moved yet.
fn apply(dir: &Path, j: &Journal) -> io::Result<()> {
    let staging = dir.join(&j.staging);
    if staging.join(MANIFEST).exists() {
        // 1. the run at the top out of the way: into .previous-next, or deleted
        if let Ok(cur) = read_manifest(dir) {
            let next = dir.join(PREVIOUS_NEXT);
            if j.keep_current {
                fs::create_dir_all(&next)?;
            }
            for f in &cur.files {
                let from = dir.join(&f.name);
                if j.keep_current {
                    ignore_missing(fs::rename(&from, next.join(&f.name)))?;
                } else {
                    ignore_missing(fs::remove_file(&from))?;
                }
            }
            if j.keep_current {
                fs::rename(dir.join(MANIFEST), next.join(MANIFEST))?;
            } else {
                ignore_missing(fs::remove_file(dir.join(MANIFEST)))?;
            }
        }
        // 2. .previous-next becomes previous/
        let next = dir.join(PREVIOUS_NEXT);
        let previous = dir.join(PREVIOUS);
        let old = dir.join(PREVIOUS_OLD);
        if next.join(MANIFEST).exists() {
            if previous.exists() {
                if old.exists() {
                    fs::remove_dir_all(&old)?;
                }
                fs::rename(&previous, &old)?;
            }
            fs::rename(&next, &previous)?;
        } else if next.exists() {
            fs::remove_dir_all(&next)?;
        }
        if old.exists() {
            fs::remove_dir_all(&old)?;
        }
        // 3. the new run into place, its manifest last
        let new = read_manifest(&staging).map_err(|e| io::Error::other(e.to_string()))?;
        for f in &new.files {
            ignore_missing(fs::rename(staging.join(&f.name), dir.join(&f.name)))?;
        }
        fs::rename(staging.join(MANIFEST), dir.join(MANIFEST))?;
    }
    if staging.exists() {
        fs::remove_dir_all(&staging)?;
    }
    ignore_missing(fs::remove_file(dir.join(JOURNAL)))
}

/// True when the process `pid` may still run (always true where this
/// cannot be told, so that nothing of a live run is removed).
fn alive(pid: u32) -> bool {
    let proc = Path::new("/proc");
    !proc.is_dir() || proc.join(pid.to_string()).exists()
}

/// Finishes a commit that a killed process left in `dir` and removes the
/// staging folders of processes that no longer run. Called by
/// [`Staging::begin`]; a reader may call it before [`verify_manifest`].
///
/// # Errors
/// The operating system's error of a rename or removal.
pub fn recover(dir: &Path) -> io::Result<()> {
    let journal = dir.join(JOURNAL);
    if let Ok(text) = fs::read_to_string(&journal) {
        match serde_json::from_str::<Journal>(&text) {
            Ok(j) if j.staging.starts_with(STAGING_PREFIX) && !j.staging.contains(['/', '\\']) => {
                apply(dir, &j)?;
            }
            _ => fs::remove_file(&journal)?,
        }
    }
    let Ok(entries) = fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let stale = name
            .strip_prefix(STAGING_PREFIX)
            .and_then(|p| p.parse::<u32>().ok())
            .is_some_and(|pid| pid != std::process::id() && !alive(pid));
        if stale || name == PREVIOUS_NEXT || name == PREVIOUS_OLD {
            fs::remove_dir_all(e.path())?;
        }
    }
    Ok(())
}

/// Files of a folder written before manifests existed: the names a run or
/// an identification writes, and the figures.
fn legacy_outputs(dir: &Path, known: &[&str]) -> Vec<String> {
    let Ok(entries) = fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut v: Vec<String> = entries
        .flatten()
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| {
            plain_name(n)
                && (known.contains(&n.as_str())
                    || Path::new(n)
                        .extension()
                        .is_some_and(|x| x == "png" || x == "svg"))
        })
        .collect();
    v.sort();
    v
}

/// Writes `dir/manifest.json` for the files `names` of `dir`.
fn write_manifest(
    dir: &Path,
    names: &[String],
    status: RunStatus,
    error: Option<String>,
    version: &str,
) -> io::Result<Manifest> {
    let mut files = Vec::with_capacity(names.len());
    for name in names {
        let (sha256, bytes) = hash_file(&dir.join(name))?;
        files.push(FileEntry {
            name: name.clone(),
            bytes,
            sha256,
        });
    }
    let m = Manifest {
        format: 1,
        flexjoint_version: version.to_owned(),
        status,
        error,
        files,
    };
    let text = serde_json::to_string_pretty(&m).map_err(io::Error::other)?;
    write_atomically(&dir.join(MANIFEST), |w| writeln!(w, "{text}"))?;
    Ok(m)
}

/// A run being written: its staging folder inside the output folder.
#[derive(Debug)]
pub struct Staging {
    dir: PathBuf,
    path: PathBuf,
    legacy_names: Vec<&'static str>,
}

impl Staging {
    /// Creates `dir` if needed, finishes an interrupted commit, removes
    /// stale staging folders ([`recover`]) and creates a fresh, empty
    /// `dir/.staging-<pid>/`. `legacy_names` are the file names the run
    /// writes, used for a folder written before manifests existed.
    ///
    /// # Errors
    /// The operating system's error, naming the folder.
    pub fn begin(dir: &Path, legacy_names: &[&'static str]) -> Result<Self, crate::ScenarioError> {
        let fail = |e| crate::ScenarioError::Output {
            path: dir.to_path_buf(),
            source: e,
        };
        fs::create_dir_all(dir).map_err(|e| crate::ScenarioError::CreateDir {
            path: dir.to_path_buf(),
            source: e,
        })?;
        recover(dir).map_err(fail)?;
        let path = dir.join(format!("{STAGING_PREFIX}{}", std::process::id()));
        if path.exists() {
            fs::remove_dir_all(&path).map_err(fail)?;
        }
        fs::create_dir(&path).map_err(fail)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            path,
            legacy_names: legacy_names.to_vec(),
        })
    }

    /// The staging folder, where the run writes its files.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The output folder.
    #[must_use]
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Writes the manifest of the staged files with `status` (and `error`)
    /// and moves the run into the output folder by the rule of the module
    /// documentation. Returns the final paths of the run's files, manifest
    /// last.
    ///
    /// # Errors
    /// The operating system's error, naming the folder; the output folder
    /// then holds what it held before (or the journal the next run completes).
    pub fn commit(
        self,
        status: RunStatus,
        error: Option<String>,
    ) -> Result<Vec<PathBuf>, crate::ScenarioError> {
        let fail = |e| crate::ScenarioError::Output {
            path: self.dir.clone(),
            source: e,
        };
        let names: BTreeSet<String> = fs::read_dir(&self.path)
            .map_err(fail)?
            .flatten()
            .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| plain_name(n))
            .collect();
        let names: Vec<String> = names.into_iter().collect();
        let version = env!("CARGO_PKG_VERSION");
        write_manifest(&self.path, &names, status, error, version).map_err(fail)?;
        let keep_current = match read_manifest(&self.dir) {
            Ok(m) => m.status == RunStatus::Completed,
            Err(ManifestError::Missing { .. }) => self.adopt_legacy().map_err(fail)?,
            Err(_) => false,
        };
        let staging = self
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let j = Journal {
            staging,
            keep_current,
        };
        let text = serde_json::to_string(&j).map_err(|e| fail(io::Error::other(e)))?;
        write_atomically(&self.dir.join(JOURNAL), |w| writeln!(w, "{text}")).map_err(fail)?;
        apply(&self.dir, &j).map_err(fail)?;
        let mut paths: Vec<PathBuf> = names.iter().map(|n| self.dir.join(n)).collect();
        paths.push(self.dir.join(MANIFEST));
        Ok(paths)
    }

    /// Gives the outputs of a folder written before manifests existed (one
    /// of the run's own file names is there) a manifest listing those names
    /// and the PNG/SVG figures, so that the commit moves or removes them as
    /// a run: status `completed` unless its summary.json names another
    /// status, then `failed`. Returns true when it completed; false when
    /// there is nothing to adopt (a folder without any of the run's names is
    /// left alone, figures included).
    fn adopt_legacy(&self) -> io::Result<bool> {
        // only a folder flexjoint wrote: one of the run's own names is there
        // (figures alone may be anyone's, and are left alone)
        if !self.legacy_names.iter().any(|n| self.dir.join(n).is_file()) {
            return Ok(false);
        }
        let names = legacy_outputs(&self.dir, &self.legacy_names);
        let status = fs::read_to_string(self.dir.join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .map_or(RunStatus::Completed, |v| match v["status"].as_str() {
                None | Some("completed") => RunStatus::Completed,
                Some(_) => RunStatus::Failed,
            });
        write_manifest(
            &self.dir,
            &names,
            status,
            None,
            "unknown (written before run manifests)",
        )?;
        Ok(status == RunStatus::Completed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("flexjoint-folder-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    /// Stages a run with `files` (name, content) in `out` and commits it.
    fn commit(out: &Path, files: &[(&str, &str)], status: RunStatus) -> Vec<PathBuf> {
        let s = Staging::begin(out, &["trace.csv", "summary.json"]).unwrap();
        for (name, text) in files {
            fs::write(s.path().join(name), text).unwrap();
        }
        s.commit(status, None).unwrap()
    }

    fn visible(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(d)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| !n.starts_with('.'))
            .collect();
        v.sort();
        v
    }

    #[test]
    fn the_last_completed_run_survives_any_number_of_failures() {
        let out = dir("rule");
        let paths = commit(
            &out,
            &[("trace.csv", "a"), ("a.png", "a")],
            RunStatus::Completed,
        );
        assert_eq!(paths.last(), Some(&out.join(MANIFEST)));
        let good = verify_manifest(&out).unwrap();
        commit(&out, &[("trace.csv", "b")], RunStatus::Diverged);
        commit(&out, &[("trace.csv", "c")], RunStatus::Interrupted);
        assert_eq!(visible(&out), ["manifest.json", "previous", "trace.csv"]);
        assert_eq!(fs::read_to_string(out.join("trace.csv")).unwrap(), "c");
        assert_eq!(
            verify_manifest(&out).unwrap().status,
            RunStatus::Interrupted
        );
        assert_eq!(verify_manifest(&out.join(PREVIOUS)).unwrap(), good);
        commit(&out, &[("trace.csv", "d")], RunStatus::Completed);
        commit(&out, &[("trace.csv", "e")], RunStatus::Completed);
        let prev = verify_manifest(&out.join(PREVIOUS)).unwrap();
        assert_eq!(
            fs::read_to_string(out.join("previous/trace.csv")).unwrap(),
            "d"
        );
        assert_eq!(prev.status, RunStatus::Completed);
        assert_eq!(visible(&out.join(PREVIOUS)), ["manifest.json", "trace.csv"]);
        let _ = fs::remove_dir_all(&out);
    }

    #[test]
    fn a_commit_killed_halfway_is_finished_by_recover() {
        let out = dir("journal");
        commit(
            &out,
            &[("trace.csv", "old"), ("x.png", "old")],
            RunStatus::Completed,
        );
        let old = verify_manifest(&out).unwrap();
        // a second run staged, journal written, killed after moving one file of the old run
        let s = Staging::begin(&out, &[]).unwrap();
        fs::write(s.path().join("trace.csv"), "new").unwrap();
        write_manifest(
            s.path(),
            &["trace.csv".to_owned()],
            RunStatus::Completed,
            None,
            "t",
        )
        .unwrap();
        let j = Journal {
            staging: s.path().file_name().unwrap().to_string_lossy().into_owned(),
            keep_current: true,
        };
        fs::write(out.join(JOURNAL), serde_json::to_string(&j).unwrap()).unwrap();
        fs::create_dir_all(out.join(PREVIOUS_NEXT)).unwrap();
        fs::rename(out.join("x.png"), out.join(PREVIOUS_NEXT).join("x.png")).unwrap();
        assert!(matches!(
            verify_manifest(&out),
            Err(ManifestError::Pending { .. })
        ));
        recover(&out).unwrap();
        assert_eq!(visible(&out), ["manifest.json", "previous", "trace.csv"]);
        assert_eq!(fs::read_to_string(out.join("trace.csv")).unwrap(), "new");
        assert_eq!(verify_manifest(&out.join(PREVIOUS)).unwrap(), old);
        assert!(fs::read_dir(&out)
            .unwrap()
            .flatten()
            .all(|e| !e.file_name().to_string_lossy().starts_with('.')));
        let _ = fs::remove_dir_all(&out);
    }

    #[test]
    fn a_folder_from_before_manifests_is_kept_as_the_previous_run() {
        let out = dir("legacy");
        fs::write(out.join("trace.csv"), "legacy").unwrap();
        fs::write(out.join("summary.json"), "{\"status\": \"completed\"}").unwrap();
        fs::write(out.join("old.png"), "png").unwrap();
        fs::write(out.join("notes.txt"), "mine").unwrap();
        commit(&out, &[("trace.csv", "new")], RunStatus::Completed);
        assert_eq!(
            visible(&out),
            ["manifest.json", "notes.txt", "previous", "trace.csv"]
        );
        let prev = verify_manifest(&out.join(PREVIOUS)).unwrap();
        let names: Vec<&str> = prev.files.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["old.png", "summary.json", "trace.csv"]);
        // figures of someone else, without any flexjoint output: left alone
        let other = dir("legacy-other");
        fs::write(other.join("photo.png"), "png").unwrap();
        commit(&other, &[("trace.csv", "new")], RunStatus::Completed);
        assert_eq!(visible(&other), ["manifest.json", "photo.png", "trace.csv"]);
        let _ = fs::remove_dir_all(&out);
        let _ = fs::remove_dir_all(&other);
    }

    #[test]
    fn a_manifest_cannot_name_files_outside_its_folder() {
        let out = dir("names");
        fs::write(
            out.join(MANIFEST),
            r#"{"format":1,"flexjoint_version":"x","status":"completed","files":[{"name":"../x","bytes":0,"sha256":""}]}"#,
        )
        .unwrap();
        let e = verify_manifest(&out).unwrap_err().to_string();
        assert!(e.contains("not a plain file name"), "{e}");
        let _ = fs::remove_dir_all(&out);
    }
}
