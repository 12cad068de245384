//! `pitwall export`: the effective view of a session as a plain Udacity folder
//! (`driving_log.csv` with relative `IMG/` paths, no header, and the images), which every
//! Udacity-era tool reads as is. Deleted frames are left out, relabels are applied, rows
//! whose images are missing are skipped. The folder is built beside its destination and
//! renamed into place, so an interrupted export leaves nothing half-written under that name.
//! `--format tub` writes a donkeycar tub the same way ([`super::tub_export`]).

use std::path::{Path, PathBuf};

use super::reader::Session;
use super::schema::LogRow;
use super::{DRIVING_LOG, IMG, RecordingError, SESSION, write_atomic};

/// What an export wrote.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ExportReport {
    /// The new folder.
    pub out: PathBuf,
    /// Frames written.
    pub frames: usize,
    /// Frames left out because they are deleted.
    pub deleted: usize,
    /// Frames left out because an image is missing.
    pub missing_images: usize,
    /// The journal revision exported.
    pub revision: u64,
}

/// The layout an export writes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum ExportFormat {
    /// A Udacity folder: `driving_log.csv` and `IMG/`, every camera.
    #[default]
    Udacity,
    /// A donkeycar tub: the center camera at 160x120, the labels as `user/angle` and
    /// `user/throttle`.
    Tub,
}

/// Writes the effective view of `session` to `out` as a Udacity folder; see [`export_as`].
pub fn export(session: &Session, out: &Path) -> Result<ExportReport, RecordingError> {
    export_as(session, out, ExportFormat::Udacity)
}

/// Writes the effective view of `session` to `out`, which must not exist or be empty, in
/// `format`.
pub fn export_as(
    session: &Session,
    out: &Path,
    format: ExportFormat,
) -> Result<ExportReport, RecordingError> {
    if out.exists() {
        let empty = std::fs::read_dir(out).map_err(RecordingError::io(out))?.next().is_none();
        if !empty {
            return Err(RecordingError::Exists { path: out.to_owned() });
        }
    }
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let staging = out.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    let result = match format {
        ExportFormat::Udacity => write_folder(session, &staging),
        ExportFormat::Tub => {
            super::tub_export::write_tub(session, &staging).map(|w| ExportReport {
                out: staging.clone(),
                frames: w.frames,
                deleted: w.deleted,
                missing_images: w.missing_images,
                revision: w.revision,
            })
        }
    };
    let report = match result {
        Ok(r) => r,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&staging);
            return Err(e);
        }
    };
    if out.exists() {
        std::fs::remove_dir(out).map_err(RecordingError::io(out))?;
    }
    std::fs::rename(&staging, out).map_err(RecordingError::io(out))?;
    Ok(ExportReport { out: out.to_owned(), ..report })
}

fn write_folder(session: &Session, dir: &Path) -> Result<ExportReport, RecordingError> {
    let img = dir.join(IMG);
    std::fs::create_dir_all(&img).map_err(RecordingError::io(&img))?;
    let view = session.effective();
    let mut log = String::new();
    let mut report = ExportReport {
        out: dir.to_owned(),
        frames: 0,
        deleted: 0,
        missing_images: 0,
        revision: view.revision,
    };
    for edited in &view.frames {
        let frame = &session.frames[edited.index];
        if edited.deleted {
            report.deleted += 1;
            continue;
        }
        if !frame.complete() {
            report.missing_images += 1;
            continue;
        }
        let mut paths: [String; 3] = Default::default();
        for (image, path) in frame.images.iter().zip(&mut paths) {
            let Some(image) = image else { continue };
            let Some(file) = image.path.file_name() else { continue };
            let dest = img.join(file);
            if !dest.exists() {
                copy_image(&image.path, &dest)?;
            }
            *path = format!("{IMG}/{}", file.to_string_lossy());
        }
        let [center, left, right] = paths;
        log.push_str(
            &LogRow {
                center,
                left,
                right,
                steering: edited.steering,
                throttle: edited.throttle,
                brake: frame.brake,
                speed: frame.speed_mph,
            }
            .to_line(),
        );
        report.frames += 1;
    }
    write_atomic(&dir.join(DRIVING_LOG), log.as_bytes())?;
    if let Some(info) = &session.info {
        let mut info = info.clone();
        info.exported_from =
            Some(format!("{} at edit revision {}", session.dir.display(), view.revision));
        let text = toml::to_string(&info).map_err(|e| RecordingError::Invalid {
            path: dir.join(SESSION),
            message: e.to_string(),
        })?;
        write_atomic(&dir.join(SESSION), text.as_bytes())?;
    }
    Ok(report)
}

/// Images are never rewritten, so a hard link is a safe copy; across file systems, copy.
fn copy_image(from: &Path, to: &Path) -> Result<(), RecordingError> {
    if std::fs::hard_link(from, to).is_ok() {
        return Ok(());
    }
    std::fs::copy(from, to)
        .map(drop)
        .map_err(|source| RecordingError::Io { path: from.to_owned(), source })
}
