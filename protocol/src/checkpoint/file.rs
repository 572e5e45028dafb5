//! The checkpoint file format, shared by both sides: a versioned header, a small
//! serde-serialized record (postcard) and raw little-endian `f64` arrays, closed by a
//! checksum of everything before it.
//!
//! ```text
//! offset  size  field
//! 0       8     magic "CHIMCKPT"
//! 8       4     format version (u32 LE), FORMAT_VERSION
//! 12      4     kind (u32 LE): 1 fluid (lbm-service), 2 DEM (dem-adapter)
//! 16      8     record length r in bytes (u64 LE)
//! 24      8     number of arrays a (u64 LE)
//! 32      r     the record (postcard: compact, floats as their 8 bytes, so exact)
//! …       a ×   array: element count m (u64 LE), then m × f64 LE
//! end−8   8     FNV-1a 64 of all bytes before it (u64 LE)
//! ```
//!
//! The arrays hold the bulk (the populations are 80 MB on the paper's lattice) in the
//! form they have in memory; the record holds everything else. A truncated or altered
//! file fails the length or the checksum test and is refused by name.

use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::Serialize;

/// First bytes of every checkpoint file.
pub const MAGIC: [u8; 8] = *b"CHIMCKPT";
/// Version of the layout above; a reader refuses any other.
pub const FORMAT_VERSION: u32 = 1;
const HEADER: usize = 32;

/// Which side wrote a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// The LBM service's `fluid.bin`.
    Fluid,
    /// The DEM adapter's `dem.bin`.
    Dem,
}

impl Kind {
    fn code(self) -> u32 {
        match self {
            Kind::Fluid => 1,
            Kind::Dem => 2,
        }
    }

    fn name(code: u32) -> &'static str {
        match code {
            1 => "a fluid state",
            2 => "a DEM state",
            _ => "an unknown kind",
        }
    }
}

/// Size and checksum of a written file, as the manifest records them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FileInfo {
    /// Bytes.
    pub size: u64,
    /// The trailing FNV-1a 64 checksum.
    pub hash: u64,
}

/// Streaming FNV-1a 64 ([`crate::messages::scene_hash`] over a byte stream).
#[derive(Debug, Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn update(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

/// Why a checkpoint file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The operating system refused (disk full, permissions, …).
    #[error("cannot write checkpoint file {path}: {source}; free disk space or fix the permissions of the run directory")]
    Io {
        /// The file.
        path: PathBuf,
        /// The reason.
        source: std::io::Error,
    },
    /// The record could not be serialized.
    #[error("cannot encode the state for {path}: {message}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// postcard's message.
        message: String,
    },
}

/// Why a checkpoint file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file is missing or unreadable.
    #[error("cannot read checkpoint file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The reason.
        source: std::io::Error,
    },
    /// The file does not start with [`MAGIC`].
    #[error("{0} is not a chimney checkpoint file (no CHIMCKPT header)")]
    NotACheckpoint(PathBuf),
    /// Another layout version.
    #[error("{path} has checkpoint format {found}, this program reads format {FORMAT_VERSION}: resume with the program version that wrote it, or start the run anew")]
    Format {
        /// The file.
        path: PathBuf,
        /// Its version.
        found: u32,
    },
    /// The file holds the other side's state.
    #[error("{path} holds {found}, expected {expected}")]
    Kind {
        /// The file.
        path: PathBuf,
        /// What it holds.
        found: &'static str,
        /// What was expected.
        expected: &'static str,
    },
    /// Shorter (or longer) than its header says: cut by a crash or a full disk.
    #[error("{path} is truncated or padded: {size} bytes where its header implies {expected}; the checkpoint is incomplete")]
    Length {
        /// The file.
        path: PathBuf,
        /// Its size.
        size: u64,
        /// The size its header implies (at least).
        expected: u64,
    },
    /// The checksum does not match the contents.
    #[error("{path} is corrupt: its checksum {stored:016x} does not match its contents ({computed:016x})")]
    Checksum {
        /// The file.
        path: PathBuf,
        /// The stored checksum.
        stored: u64,
        /// The checksum of the contents.
        computed: u64,
    },
    /// The record does not decode.
    #[error(
        "{path}: cannot decode the state record ({message}); a checkpoint written by another \
         version of the programs does not decode: resume it with the version that wrote it, \
         or start the run again"
    )]
    Decode {
        /// The file.
        path: PathBuf,
        /// postcard's message.
        message: String,
    },
}

/// Writes `record` and `arrays` to `path` in the format above and syncs the file to disk.
pub fn write<M: Serialize>(
    path: &Path,
    kind: Kind,
    record: &M,
    arrays: &[&[f64]],
) -> Result<FileInfo, WriteError> {
    let io = |source| WriteError::Io {
        path: path.to_path_buf(),
        source,
    };
    let rec = postcard::to_allocvec(record).map_err(|e| WriteError::Encode {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let file = File::create(path).map_err(io)?;
    let mut w = BufWriter::with_capacity(1 << 20, file);
    let mut hash = Fnv::new();
    let mut size = 0u64;
    let mut put = |w: &mut BufWriter<File>, bytes: &[u8]| -> std::io::Result<()> {
        hash.update(bytes);
        size += bytes.len() as u64;
        w.write_all(bytes)
    };
    let mut header = Vec::with_capacity(HEADER);
    header.extend_from_slice(&MAGIC);
    header.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    header.extend_from_slice(&kind.code().to_le_bytes());
    header.extend_from_slice(&(rec.len() as u64).to_le_bytes());
    header.extend_from_slice(&(arrays.len() as u64).to_le_bytes());
    put(&mut w, &header).map_err(io)?;
    put(&mut w, &rec).map_err(io)?;
    let mut buf = Vec::with_capacity(8 * 8192);
    for a in arrays {
        put(&mut w, &(a.len() as u64).to_le_bytes()).map_err(io)?;
        for chunk in a.chunks(8192) {
            buf.clear();
            buf.extend(chunk.iter().flat_map(|v| v.to_le_bytes()));
            put(&mut w, &buf).map_err(io)?;
        }
    }
    let sum = hash.0;
    w.write_all(&sum.to_le_bytes()).map_err(io)?;
    let file = w.into_inner().map_err(|e| io(e.into_error()))?;
    file.sync_all().map_err(io)?;
    Ok(FileInfo {
        size: size + 8,
        hash: sum,
    })
}

/// Checks a file written by [`write`] (magic, format, kind, lengths, checksum) without
/// decoding it.
pub fn verify(path: &Path, kind: Kind) -> Result<FileInfo, ReadError> {
    let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let (_, _, info) = parse(path, &bytes, kind)?;
    Ok(info)
}

/// Reads a file written by [`write`], checking magic, format, kind, lengths and checksum.
pub fn read<M: DeserializeOwned>(
    path: &Path,
    kind: Kind,
) -> Result<(M, Vec<Vec<f64>>, FileInfo), ReadError> {
    let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let (rec, spans, info) = parse(path, &bytes, kind)?;
    let record = postcard::from_bytes(rec).map_err(|e| ReadError::Decode {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let arrays = spans
        .iter()
        .map(|&(a, b)| {
            bytes[a..b]
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap_or_default()))
                .collect()
        })
        .collect();
    Ok((record, arrays, info))
}

/// The record's bytes and the arrays' byte ranges of a checked file.
type Parsed<'a> = (&'a [u8], Vec<(usize, usize)>, FileInfo);

fn parse<'a>(path: &Path, bytes: &'a [u8], kind: Kind) -> Result<Parsed<'a>, ReadError> {
    let p = || path.to_path_buf();
    let size = bytes.len() as u64;
    let short = |expected: u64| ReadError::Length {
        path: p(),
        size,
        expected,
    };
    if bytes.len() < 8 || bytes[..8] != MAGIC {
        return Err(ReadError::NotACheckpoint(p()));
    }
    if bytes.len() < HEADER + 8 {
        return Err(short((HEADER + 8) as u64));
    }
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap_or_default());
    let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap_or_default());
    let format = u32_at(8);
    if format != FORMAT_VERSION {
        return Err(ReadError::Format {
            path: p(),
            found: format,
        });
    }
    let code = u32_at(12);
    if code != kind.code() {
        return Err(ReadError::Kind {
            path: p(),
            found: Kind::name(code),
            expected: Kind::name(kind.code()),
        });
    }
    let (rec_len, count) = (u64_at(16), u64_at(24));
    // Walk the array lengths before touching the checksum, so that a cut file is named
    // as such.
    let body_end = bytes.len() - 8;
    let mut at = (HEADER as u64).saturating_add(rec_len);
    let mut spans = Vec::new();
    for _ in 0..count {
        if at.saturating_add(8) > body_end as u64 {
            return Err(short(at.saturating_add(16)));
        }
        let m = u64_at(at as usize);
        let start = at + 8;
        let end = m
            .checked_mul(8)
            .and_then(|b| start.checked_add(b))
            .unwrap_or(u64::MAX);
        if end > body_end as u64 {
            return Err(short(end.saturating_add(8)));
        }
        spans.push((start as usize, end as usize));
        at = end;
    }
    if at != body_end as u64 {
        return Err(short(at + 8));
    }
    let stored = u64_at(body_end);
    let mut hash = Fnv::new();
    hash.update(&bytes[..body_end]);
    if hash.0 != stored {
        return Err(ReadError::Checksum {
            path: p(),
            stored,
            computed: hash.0,
        });
    }
    Ok((
        &bytes[HEADER..HEADER + rec_len as usize],
        spans,
        FileInfo { size, hash: stored },
    ))
}

/// Size and stored checksum of a file, checking only its header and length (cheap: the
/// contents are checked when the file is [`read`]).
pub fn info(path: &Path) -> Result<FileInfo, ReadError> {
    let io = |source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut f = File::open(path).map_err(io)?;
    let size = f.metadata().map_err(io)?.len();
    let mut magic = [0u8; 8];
    if size < (HEADER + 8) as u64 || f.read_exact(&mut magic).is_err() || magic != MAGIC {
        return Err(ReadError::NotACheckpoint(path.to_path_buf()));
    }
    let mut tail = [0u8; 8];
    f.seek(SeekFrom::End(-8)).map_err(io)?;
    f.read_exact(&mut tail).map_err(io)?;
    Ok(FileInfo {
        size,
        hash: u64::from_le_bytes(tail),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    struct Rec {
        step: u64,
        name: String,
        values: Vec<f64>,
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("chimney-ckfile-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("scratch");
        d
    }

    fn sample(path: &Path) -> (Rec, Vec<f64>, Vec<f64>) {
        let rec = Rec {
            step: 12345,
            name: "mini".into(),
            values: vec![0.1, f64::NAN, -0.0, f64::MIN_POSITIVE, 1.0 / 3.0],
        };
        let a: Vec<f64> = (0..20_000).map(|k| (k as f64).sin() / 7.0).collect();
        let b = vec![f64::INFINITY, 5e-324];
        write(path, Kind::Fluid, &rec, &[&a, &b]).expect("write");
        (rec, a, b)
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let d = scratch("roundtrip");
        let path = d.join("fluid.bin");
        let (rec, a, b) = sample(&path);
        let (back, arrays, info): (Rec, _, _) = read(&path, Kind::Fluid).expect("read");
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back.values), bits(&rec.values));
        assert_eq!((back.step, back.name.as_str()), (rec.step, "mini"));
        assert_eq!(bits(&arrays[0]), bits(&a));
        assert_eq!(bits(&arrays[1]), bits(&b));
        assert_eq!(info, self::info(&path).expect("info"));
        assert_eq!(info, verify(&path, Kind::Fluid).expect("verify"));
        assert_eq!(info.size, std::fs::metadata(&path).expect("meta").len());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn truncated_corrupt_and_foreign_files_are_refused_by_name() {
        let d = scratch("refused");
        let path = d.join("fluid.bin");
        sample(&path);
        let bytes = std::fs::read(&path).expect("bytes");
        let cut = d.join("cut.bin");
        for len in [bytes.len() - 1, bytes.len() / 2, 40, 10] {
            std::fs::write(&cut, &bytes[..len]).expect("cut");
            let e = read::<Rec>(&cut, Kind::Fluid).expect_err("truncated");
            assert!(
                matches!(e, ReadError::Length { .. } | ReadError::Checksum { .. }),
                "{len}: {e}"
            );
            assert!(e.to_string().contains("cut.bin"), "{e}");
        }
        let mut flipped = bytes.clone();
        flipped[1000] ^= 1;
        std::fs::write(&cut, &flipped).expect("flip");
        let e = read::<Rec>(&cut, Kind::Fluid).expect_err("corrupt");
        assert!(matches!(e, ReadError::Checksum { .. }), "{e}");
        let e = read::<Rec>(&path, Kind::Dem).expect_err("kind");
        assert!(e.to_string().contains("holds a fluid state"), "{e}");
        let mut other = bytes.clone();
        other[8] = 9;
        std::fs::write(&cut, &other).expect("format");
        let e = read::<Rec>(&cut, Kind::Fluid).expect_err("format");
        assert!(matches!(e, ReadError::Format { found: 9, .. }), "{e}");
        std::fs::write(&cut, b"time_s,row_0\n").expect("text");
        assert!(matches!(
            read::<Rec>(&cut, Kind::Fluid),
            Err(ReadError::NotACheckpoint(_))
        ));
        assert!(matches!(info(&cut), Err(ReadError::NotACheckpoint(_))));
        let _ = std::fs::remove_dir_all(&d);
    }
}
