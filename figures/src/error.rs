//! What can go wrong when a figure is drawn and written.

use std::path::PathBuf;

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
    /// The PNG encoder failed.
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
    /// The GIF encoder failed.
    #[error("cannot encode {path} as GIF: {source}")]
    Gif {
        /// The file.
        path: PathBuf,
        /// The encoder's reason.
        #[source]
        source: gif::EncodingError,
    },
}
