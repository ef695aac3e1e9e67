//! Output files written whole or not at all: each goes to a temporary name beside its final
//! one and is renamed into place only once complete, so an error or a crash never leaves a
//! half-written or stale-mixed file under the final name.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use thiserror::Error;

/// An output file that could not be written.
#[derive(Debug, Error)]
#[error("{}: cannot write: {source}", path.display())]
pub struct OutputError {
    /// The file's final name.
    pub path: PathBuf,
    /// The I/O error.
    pub source: std::io::Error,
}

/// The temporary name `path` is written under before the rename: hidden, in the same folder
/// (a rename never crosses file systems), keeping the extension so encoders that choose
/// their format by extension still do.
pub fn temporary_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    let extension = path
        .extension()
        .map_or_else(String::new, |e| format!(".{}", e.to_string_lossy()));
    path.with_file_name(format!(".{name}.partial{extension}"))
}

/// Renames the finished temporary file onto `path`; on failure removes the temporary file.
pub fn commit(temporary: &Path, path: &Path) -> Result<(), OutputError> {
    std::fs::rename(temporary, path).map_err(|source| {
        // Best effort: the rename's error is the one worth reporting.
        let _ = std::fs::remove_file(temporary);
        OutputError {
            path: path.to_owned(),
            source,
        }
    })
}

/// Writes `path` through `write`, atomically: nothing appears under `path` unless `write`
/// succeeds and the data reaches the disk.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), OutputError> {
    let temporary = temporary_path(path);
    let result = File::create(&temporary).and_then(|file| {
        let mut writer = BufWriter::new(file);
        write(&mut writer)?;
        writer.into_inner().map_err(|e| e.into_error())?.sync_all()
    });
    match result {
        Ok(()) => commit(&temporary, path),
        Err(source) => {
            let _ = std::fs::remove_file(&temporary);
            Err(OutputError {
                path: path.to_owned(),
                source,
            })
        }
    }
}

/// Writes `value` to `path` as pretty JSON ending in a newline, atomically (see
/// [`write_atomically`]): every JSON file the rig writes goes through here.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), OutputError> {
    write_atomically(path, |out| {
        serde_json::to_writer_pretty(&mut *out, value).map_err(std::io::Error::other)?;
        out.write_all(b"\n")
    })
}

/// Creates the output folder `dir` (and its parents) if needed.
pub fn create_dir(dir: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError {
        path: dir.to_owned(),
        source,
    })
}
