//! Writing files so that a failure never leaves a half-written file or loses an earlier one.

use crate::RunError;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The temporary name `path` is written under before the rename: a hidden file in the same
/// folder (a rename is atomic only within one file system) that keeps the extension, since
/// some writers choose the format by it (`.vtu`, `.png`).
pub(crate) fn temporary_path(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!(".{stem}.partial.{}", ext.to_string_lossy()),
        None => format!(".{stem}.partial"),
    };
    path.with_file_name(name)
}

/// Moves a finished temporary file onto `path` (atomic on POSIX file systems); removes the
/// temporary file if the rename fails.
pub(crate) fn commit(temporary: &Path, path: &Path) -> Result<(), RunError> {
    std::fs::rename(temporary, path).map_err(|e| {
        let _ = std::fs::remove_file(temporary);
        RunError::io(path, e)
    })
}

/// Writes a file atomically: `write` fills a buffered writer on a temporary file in the same
/// folder, which is flushed, synced to disk and renamed onto `path`. Until the rename, an
/// existing file at `path` is untouched; if `write` fails, the temporary file is removed.
pub fn atomic_write(
    path: impl AsRef<Path>,
    write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<(), RunError> {
    let path = path.as_ref();
    let temporary = temporary_path(path);
    let result = (|| {
        let mut writer = BufWriter::new(File::create(&temporary)?);
        write(&mut writer)?;
        writer.flush()?;
        writer.get_ref().sync_all()
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&temporary);
        return Err(RunError::io(path, e));
    }
    commit(&temporary, path)
}

/// Writes a file through a writer that takes a path (vtkio, plotters): it writes to the
/// temporary name, then the file is renamed onto `path`. A failed writer leaves `path` as it
/// was.
pub(crate) fn atomic_write_with<E: std::fmt::Display>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), RunError> {
    let temporary = temporary_path(path);
    if let Err(e) = write(&temporary) {
        let _ = std::fs::remove_file(&temporary);
        return Err(RunError::output(path, e.to_string()));
    }
    commit(&temporary, path)
}

/// Creates `dir` and its parents.
pub(crate) fn create_dir(dir: &Path) -> Result<(), RunError> {
    std::fs::create_dir_all(dir).map_err(|e| RunError::io(dir, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporary_name_keeps_extension_and_folder() {
        let t = temporary_path(Path::new("out/gas_00003.vtu"));
        assert_eq!(t, Path::new("out/.gas_00003.partial.vtu"));
        let t = temporary_path(Path::new("series"));
        assert_eq!(t, Path::new(".series.partial"));
    }

    #[test]
    fn failed_write_keeps_the_old_file() {
        let dir = std::env::temp_dir().join(format!("xdem-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.txt");
        atomic_write(&path, |w| w.write_all(b"first")).unwrap();
        let failed = atomic_write(&path, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("disk full"))
        });
        assert!(matches!(failed, Err(RunError::Io { .. })));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "first");
        assert!(!temporary_path(&path).exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
