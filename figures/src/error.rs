//! What can go wrong when a figure is drawn and written.

use std::path::{Path, PathBuf};

/// Why a figure (or an animation) was not written. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// The figure's inputs do not fit together (slice lengths, sizes, ordering).
    #[error("cannot draw {path}: {reason}")]
    Input {
        /// The figure that was to be written.
        path: PathBuf,
        /// What is inconsistent, and what was expected.
        reason: String,
    },
    /// The embedded font could not be loaded (a broken build of this crate).
    #[error("cannot draw {path}: the embedded DejaVu Sans font does not load")]
    Font {
        /// The figure that was to be written.
        path: PathBuf,
    },
    /// The drawing library failed.
    #[error("cannot draw {path}: {reason}")]
    Draw {
        /// The figure that was to be written.
        path: PathBuf,
        /// The drawing library's message.
        reason: String,
    },
    /// The file (or its temporary) could not be created, written or renamed.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The PNG encoder failed, other than in writing (that is [`FigureError::Write`]).
    #[error("cannot encode {path} as PNG: {source}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// The encoder's reason.
        #[source]
        source: png::EncodingError,
    },
    /// A frame of an animation could not be read as PNG.
    #[error("cannot read the frame {path}: {source}")]
    Frame {
        /// The frame.
        path: PathBuf,
        /// The decoder's reason.
        #[source]
        source: png::DecodingError,
    },
    /// The GIF encoder failed, other than in writing (that is [`FigureError::Write`]).
    #[error("cannot encode {path} as GIF: {source}")]
    Gif {
        /// The file.
        path: PathBuf,
        /// The encoder's reason.
        #[source]
        source: gif::EncodingError,
    },
}

impl FigureError {
    /// The PNG encoder's failure on `path`; one in writing (a full disk) is a
    /// [`FigureError::Write`], and reads as one.
    pub(crate) fn png(path: &Path, e: png::EncodingError) -> Self {
        match e {
            png::EncodingError::IoError(source) => FigureError::Write {
                path: path.to_path_buf(),
                source,
            },
            source => FigureError::Encode {
                path: path.to_path_buf(),
                source,
            },
        }
    }

    /// The GIF encoder's failure on `path`, its writing failures as for [`Self::png`].
    pub(crate) fn gif(path: &Path, e: gif::EncodingError) -> Self {
        match e {
            gif::EncodingError::Io(source) => FigureError::Write {
                path: path.to_path_buf(),
                source,
            },
            source => FigureError::Gif {
                path: path.to_path_buf(),
                source,
            },
        }
    }

    /// The operating system's reason, where the file could not be written (a full disk,
    /// missing permissions), so that a program can tell its user what to do about it.
    pub fn io_error(&self) -> Option<&std::io::Error> {
        match self {
            FigureError::Write { source, .. } => Some(source),
            _ => None,
        }
    }

    /// [`full_disk_advice`] for this failure: `None` for a figure that could not be drawn,
    /// or written for another reason than a full disk.
    pub fn full_disk_advice(&self, elsewhere: &str) -> Option<String> {
        self.io_error().and_then(|e| full_disk_advice(e, elsewhere))
    }
}

/// What to do about a file that could not be written because the disk (or the quota) is
/// full, the one write failure a user can mend: "the disk is full: free some space on it,
/// or give `elsewhere` on another disk" (`elsewhere` names the option that moves the
/// output, e.g. "--out a directory"); `None` for other failures. Both programs append it to
/// their messages about every output they write, pictures included, so that they give the
/// same advice in the same words.
pub fn full_disk_advice(e: &std::io::Error, elsewhere: &str) -> Option<String> {
    match e.kind() {
        std::io::ErrorKind::StorageFull | std::io::ErrorKind::QuotaExceeded => Some(format!(
            "the disk is full: free some space on it, or give {elsewhere} on another disk"
        )),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A full disk reaches the encoders as their I/O error: it is reported as a write
    /// failure, the operating system's reason at hand.
    #[test]
    fn an_encoder_that_cannot_write_is_a_write_failure() {
        let full = || std::io::Error::from(std::io::ErrorKind::StorageFull);
        let path = Path::new("a.png");
        for e in [
            FigureError::png(path, png::EncodingError::IoError(full())),
            FigureError::gif(path, gif::EncodingError::Io(full())),
        ] {
            assert!(e.to_string().starts_with("cannot write a.png: "), "{e}");
            let kind = e.io_error().map(std::io::Error::kind);
            assert_eq!(kind, Some(std::io::ErrorKind::StorageFull), "{e}");
        }
        let encoding = FigureError::png(path, png::EncodingError::LimitsExceeded);
        assert!(matches!(encoding, FigureError::Encode { .. }), "{encoding}");
        assert!(encoding.io_error().is_none());
    }

    /// The advice names the full disk and the option that moves the output, for a full
    /// disk or quota alone.
    #[test]
    fn full_disk_advice_is_given_for_a_full_disk_alone() {
        let path = Path::new("a.png");
        for kind in [
            std::io::ErrorKind::StorageFull,
            std::io::ErrorKind::QuotaExceeded,
        ] {
            let e = FigureError::png(path, png::EncodingError::IoError(kind.into()));
            let advice = e.full_disk_advice("--out a directory").expect("advice");
            assert_eq!(
                advice,
                "the disk is full: free some space on it, or give --out a directory on another disk"
            );
        }
        let denied = FigureError::png(
            path,
            png::EncodingError::IoError(std::io::ErrorKind::PermissionDenied.into()),
        );
        assert_eq!(denied.full_disk_advice("--out a directory"), None);
        let encoding = FigureError::png(path, png::EncodingError::LimitsExceeded);
        assert_eq!(encoding.full_disk_advice("--out a directory"), None);
    }
}
