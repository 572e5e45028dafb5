//! VTK XML appended data, zlib-compressed as VTK's `vtkZLibDataCompressor` writes it (VTK
//! file format 1.0 with `header_type="UInt64"`, `compressor="vtkZLibDataCompressor"`,
//! `<AppendedData encoding="raw">`), and its reader.
//!
//! Each array is cut into blocks of [`BLOCK_SIZE`] uncompressed bytes (the last one may be
//! shorter), each block deflated on its own as a zlib stream. The array is written as a
//! header of little-endian UInt64 `[number of blocks, block size, size of the last block
//! (0 when it is full), compressed size of block 0, 1, …]` followed by the compressed blocks;
//! the `offset` of its `DataArray` counts from the first byte after the `_` that opens the
//! appended data. Blocks are independent, so they are compressed in parallel.
//!
//! The reader also takes the uncompressed layout (`[byte count]` then the bytes), which the
//! files written before compression used.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use flate2::read::ZlibDecoder;
use flate2::write::ZlibEncoder;
use flate2::Compression;
use rayon::prelude::*;

/// Uncompressed bytes per block, VTK's own default (`vtkXMLWriter::BlockSize`).
pub const BLOCK_SIZE: usize = 1 << 15;

/// The zlib level of the fields and particles (1 = fastest … 9 = smallest): on a full-size
/// field, level 1 writes in a fraction of the time of the default level 6 for a file within
/// a few per cent of its size (docs/fluidization.md, "Output files").
pub const LEVEL: u32 = 1;

/// The `compressor` attribute of the `VTKFile` element of a compressed file.
pub const COMPRESSOR: &str = "vtkZLibDataCompressor";

/// One array of a file's appended data.
#[derive(Debug, Clone, Copy)]
pub enum Array<'a> {
    /// `Float64` values.
    F64(&'a [f64]),
    /// `Int64` values.
    I64(&'a [i64]),
}

impl Array<'_> {
    fn len_bytes(&self) -> usize {
        match self {
            Array::F64(v) => 8 * v.len(),
            Array::I64(v) => 8 * v.len(),
        }
    }

    /// The little-endian bytes of the values `[from, to)` (a block).
    fn bytes(&self, from: usize, to: usize, out: &mut Vec<u8>) {
        out.clear();
        match self {
            Array::F64(v) => v[from..to]
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Array::I64(v) => v[from..to]
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
        }
    }
}

/// The arrays of one file, compressed, in the order they are declared.
#[derive(Debug, Clone)]
pub struct Appended {
    encoded: Vec<Vec<u8>>,
}

impl Appended {
    /// Compresses `arrays` at zlib `level` (0–9).
    pub fn compress(arrays: &[Array], level: u32) -> Self {
        const PER_BLOCK: usize = BLOCK_SIZE / 8;
        let jobs: Vec<(usize, usize)> = arrays
            .iter()
            .enumerate()
            .flat_map(|(a, arr)| (0..arr.len_bytes().div_ceil(BLOCK_SIZE)).map(move |b| (a, b)))
            .collect();
        let blocks: Vec<Vec<u8>> = jobs
            .par_iter()
            .map_init(Vec::new, |buf, &(a, b)| {
                let arr = &arrays[a];
                let n = arr.len_bytes() / 8;
                arr.bytes(b * PER_BLOCK, ((b + 1) * PER_BLOCK).min(n), buf);
                let mut z =
                    ZlibEncoder::new(Vec::with_capacity(buf.len() / 2), Compression::new(level));
                // Writing to a Vec cannot fail.
                let _ = z.write_all(buf);
                z.finish().unwrap_or_default()
            })
            .collect();
        let mut next = blocks.into_iter();
        let encoded = arrays
            .iter()
            .map(|arr| {
                let size = arr.len_bytes();
                let count = size.div_ceil(BLOCK_SIZE);
                let mine: Vec<Vec<u8>> = next.by_ref().take(count).collect();
                let mut out =
                    Vec::with_capacity(8 * (3 + count) + mine.iter().map(Vec::len).sum::<usize>());
                for h in [count, BLOCK_SIZE, size % BLOCK_SIZE] {
                    out.extend_from_slice(&(h as u64).to_le_bytes());
                }
                for b in &mine {
                    out.extend_from_slice(&(b.len() as u64).to_le_bytes());
                }
                mine.iter().for_each(|b| out.extend_from_slice(b));
                out
            })
            .collect();
        Appended { encoded }
    }

    /// The `offset` attribute of each array, in declaration order.
    pub fn offsets(&self) -> Vec<usize> {
        self.encoded
            .iter()
            .scan(0, |at, e| {
                let o = *at;
                *at += e.len();
                Some(o)
            })
            .collect()
    }

    /// Writes the `AppendedData` element and closes the file.
    pub fn write_to(&self, w: &mut dyn Write) -> std::io::Result<()> {
        write!(w, "<AppendedData encoding=\"raw\">\n_")?;
        for e in &self.encoded {
            w.write_all(e)?;
        }
        writeln!(w, "\n</AppendedData>\n</VTKFile>")
    }

    /// Bytes of the appended data.
    pub fn len(&self) -> usize {
        self.encoded.iter().map(Vec::len).sum()
    }

    /// Whether there is no appended data.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Why a VTK file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not a VTK XML file with raw appended data of UInt64 headers.
    #[error("{path}: {what}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong, where.
        what: String,
    },
    /// No `DataArray` of that name.
    #[error("{path}: no array named {name}")]
    NoArray {
        /// The file.
        path: PathBuf,
        /// The name asked for.
        name: String,
    },
}

/// A VTK XML file with appended data, as read back.
#[derive(Debug, Clone)]
pub struct VtkFile {
    path: PathBuf,
    /// The XML before the appended data.
    pub header: String,
    appended: Vec<u8>,
    compressed: bool,
}

impl VtkFile {
    /// Reads a `.vti` or `.vtp` file written with appended raw data, compressed or not.
    pub fn read(path: &Path) -> Result<Self, ReadError> {
        let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
            path: path.to_owned(),
            source,
        })?;
        let format = |what: &str| ReadError::Format {
            path: path.to_owned(),
            what: what.to_owned(),
        };
        let marker = b"<AppendedData encoding=\"raw\">";
        let at = bytes
            .windows(marker.len())
            .position(|w| w == marker)
            .ok_or_else(|| format("no <AppendedData encoding=\"raw\">"))?;
        let underscore = bytes[at..]
            .iter()
            .position(|&b| b == b'_')
            .ok_or_else(|| format("no '_' opening the appended data"))?;
        let header = String::from_utf8_lossy(&bytes[..at]).into_owned();
        if !header.contains("header_type=\"UInt64\"") {
            return Err(format("header_type is not UInt64"));
        }
        let compressed = header.contains(&format!("compressor=\"{COMPRESSOR}\""));
        Ok(VtkFile {
            path: path.to_owned(),
            header,
            appended: bytes[at + underscore + 1..].to_vec(),
            compressed,
        })
    }

    /// Whether the file is zlib-compressed.
    pub fn is_compressed(&self) -> bool {
        self.compressed
    }

    /// The `(Name, type, NumberOfComponents)` of every `DataArray`, in file order.
    pub fn arrays(&self) -> Vec<(String, String, usize)> {
        let attr = |tag: &str, key: &str| {
            tag.split(&format!("{key}=\""))
                .nth(1)
                .and_then(|s| s.split('"').next())
                .map(str::to_owned)
        };
        self.header
            .split("<DataArray")
            .skip(1)
            .filter_map(|t| {
                let t = t.split('>').next()?;
                Some((
                    attr(t, "Name")?,
                    attr(t, "type").unwrap_or_default(),
                    attr(t, "NumberOfComponents")
                        .and_then(|c| c.parse().ok())
                        .unwrap_or(1),
                ))
            })
            .collect()
    }

    /// The bytes the array `name` takes in the file, its header included.
    pub fn appended_len(&self, name: &str) -> Result<usize, ReadError> {
        let offset = self.offset(name)?;
        let word = |k| self.word(name, offset, k);
        if !self.compressed {
            return Ok(8 + word(0)?);
        }
        let count = word(0)?;
        (0..count).try_fold(8 * (3 + count), |sum, b| Ok(sum + word(3 + b)?))
    }

    fn format(&self, what: String) -> ReadError {
        ReadError::Format {
            path: self.path.clone(),
            what,
        }
    }

    /// The `offset` of the array `name`.
    fn offset(&self, name: &str) -> Result<usize, ReadError> {
        let tag = self
            .header
            .split("<DataArray")
            .skip(1)
            .find(|t| t.contains(&format!("Name=\"{name}\"")))
            .ok_or_else(|| ReadError::NoArray {
                path: self.path.clone(),
                name: name.to_owned(),
            })?;
        tag.split("offset=\"")
            .nth(1)
            .and_then(|s| s.split('"').next())
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| self.format(format!("array {name}: no offset")))
    }

    /// The UInt64 number `k` of the header of the array `name` at `offset`.
    fn word(&self, name: &str, offset: usize, k: usize) -> Result<usize, ReadError> {
        let at = offset + 8 * k;
        self.appended
            .get(at..at + 8)
            .map(|b| u64::from_le_bytes(b.try_into().unwrap_or_default()) as usize)
            .ok_or_else(|| self.format(format!("array {name}: header past the end")))
    }

    /// The uncompressed bytes of the array `name`.
    pub fn bytes(&self, name: &str) -> Result<Vec<u8>, ReadError> {
        let format = |what: String| self.format(what);
        let offset = self.offset(name)?;
        let word = |k| self.word(name, offset, k);
        if !self.compressed {
            let len = word(0)?;
            return self
                .appended
                .get(offset + 8..offset + 8 + len)
                .map(<[u8]>::to_vec)
                .ok_or_else(|| format(format!("array {name}: data past the end")));
        }
        let (count, block, last) = (word(0)?, word(1)?, word(2)?);
        let mut at = offset + 8 * (3 + count);
        // The header's sizes come from the file: reserve no more than zlib can inflate the
        // stored bytes to (about 1032:1), and read no block past its stated size.
        let mut out = Vec::with_capacity(
            count
                .saturating_mul(block)
                .min(self.appended.len().saturating_mul(1032)),
        );
        for b in 0..count {
            let size = word(3 + b)?;
            let data = self
                .appended
                .get(at..at + size)
                .ok_or_else(|| format(format!("array {name}: block {b} past the end")))?;
            let expect = if b + 1 == count && last != 0 {
                last
            } else {
                block
            };
            let before = out.len();
            ZlibDecoder::new(data)
                .take(expect as u64 + 1)
                .read_to_end(&mut out)
                .map_err(|e| format(format!("array {name}: block {b}: {e}")))?;
            if out.len() - before != expect {
                return Err(format(format!(
                    "array {name}: block {b} inflates to {} bytes, header says {expect}",
                    out.len() - before
                )));
            }
            at += size;
        }
        Ok(out)
    }

    /// The `Float64` array `name`.
    pub fn f64s(&self, name: &str) -> Result<Vec<f64>, ReadError> {
        Ok(self
            .bytes(name)?
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap_or_default()))
            .collect())
    }

    /// The `Int64` array `name`.
    pub fn i64s(&self, name: &str) -> Result<Vec<i64>, ReadError> {
        Ok(self
            .bytes(name)?
            .chunks_exact(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap_or_default()))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("chimney-zlib-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("dir");
        d
    }

    /// Values whose bits a lossy or misaligned decoder would change: noise, signed zeros,
    /// NaN with a payload, infinities, subnormals.
    fn awkward(n: usize) -> Vec<f64> {
        let mut s = 0x9e37_79b9_7f4a_7c15_u64;
        (0..n)
            .map(|k| match k % 7 {
                0 => -0.0,
                1 => f64::from_bits(0x7ff8_0000_dead_beef),
                2 => f64::INFINITY,
                3 => f64::MIN_POSITIVE / 3.0,
                _ => {
                    s ^= s << 13;
                    s ^= s >> 7;
                    s ^= s << 17;
                    1000.0 + (s >> 11) as f64 / (1u64 << 53) as f64
                }
            })
            .collect()
    }

    fn file_of(arrays: &[(&str, Array)], level: u32, path: &Path) {
        let data = Appended::compress(&arrays.iter().map(|a| a.1).collect::<Vec<_>>(), level);
        let mut text = format!(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" \
             byte_order=\"LittleEndian\" header_type=\"UInt64\" compressor=\"{COMPRESSOR}\">\n"
        )
        .into_bytes();
        for ((name, _), off) in arrays.iter().zip(data.offsets()) {
            text.extend(format!("<DataArray Name=\"{name}\" offset=\"{off}\"/>\n").bytes());
        }
        data.write_to(&mut text).expect("in memory");
        std::fs::write(path, text).expect("write");
    }

    #[test]
    fn arrays_of_every_length_come_back_bit_for_bit() {
        let d = dir("lengths");
        // Empty, one value, one block less a value, exactly one and two blocks, a partial
        // last block; at the fastest, the default and the smallest levels.
        let per_block = BLOCK_SIZE / 8;
        for level in [0, LEVEL, 6, 9] {
            let lens = [
                0,
                1,
                per_block - 1,
                per_block,
                2 * per_block,
                3 * per_block + 5,
            ];
            let data: Vec<Vec<f64>> = lens.iter().map(|&n| awkward(n)).collect();
            let ints: Vec<i64> = (-3..40_000).collect();
            let names: Vec<String> = (0..lens.len()).map(|k| format!("a{k}")).collect();
            let mut arrays: Vec<(&str, Array)> = names
                .iter()
                .zip(&data)
                .map(|(n, v)| (n.as_str(), Array::F64(v)))
                .collect();
            arrays.push(("ints", Array::I64(&ints)));
            let path = d.join(format!("l{level}.vtp"));
            file_of(&arrays, level, &path);
            let f = VtkFile::read(&path).expect("reads");
            assert!(f.is_compressed());
            for (name, v) in names.iter().zip(&data) {
                let back = f.f64s(name).expect("array");
                assert_eq!(back.len(), v.len(), "{name}");
                for (a, b) in back.iter().zip(v) {
                    assert_eq!(a.to_bits(), b.to_bits(), "{name} level {level}");
                }
            }
            assert_eq!(f.i64s("ints").expect("ints"), ints);
        }
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn header_counts_blocks_and_the_partial_last_one_as_vtk_does() {
        let v = awkward(BLOCK_SIZE / 8 * 2 + 3);
        let data = Appended::compress(&[Array::F64(&v)], LEVEL);
        let e = &data.encoded[0];
        let word = |k: usize| u64::from_le_bytes(e[8 * k..8 * k + 8].try_into().expect("8"));
        assert_eq!([word(0), word(1), word(2)], [3, BLOCK_SIZE as u64, 24]);
        let sizes: u64 = (0..3).map(|b| word(3 + b)).sum();
        assert_eq!(e.len() as u64, 8 * 6 + sizes);
        // A full last block is written as 0, VTK's "no partial block".
        let full = awkward(BLOCK_SIZE / 8);
        let data = Appended::compress(&[Array::F64(&full)], LEVEL);
        assert_eq!(&data.encoded[0][16..24], &0u64.to_le_bytes());
        // A field that is mostly constant, as the solid flags, shrinks.
        let flags: Vec<f64> = (0..1385 * 801)
            .map(|k| (k % 1385 < 3) as u8 as f64)
            .collect();
        let packed = Appended::compress(&[Array::F64(&flags)], LEVEL);
        assert!(packed.len() < flags.len() * 8 / 50, "{}", packed.len());
    }

    #[test]
    fn uncompressed_files_are_still_read() {
        let d = dir("raw");
        let v = awkward(100);
        let mut text = b"<VTKFile type=\"ImageData\" header_type=\"UInt64\">\n\
            <DataArray Name=\"x\" offset=\"0\"/>\n<AppendedData encoding=\"raw\">\n_"
            .to_vec();
        text.extend((8 * v.len() as u64).to_le_bytes());
        v.iter().for_each(|x| text.extend(x.to_le_bytes()));
        text.extend(b"\n</AppendedData>\n</VTKFile>\n");
        let path = d.join("raw.vti");
        std::fs::write(&path, text).expect("write");
        let f = VtkFile::read(&path).expect("reads");
        assert!(!f.is_compressed());
        let back = f.f64s("x").expect("x");
        assert!(back.iter().zip(&v).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(matches!(f.f64s("y"), Err(ReadError::NoArray { .. })));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_truncated_file_is_an_error_not_a_panic() {
        let d = dir("cut");
        let v = awkward(20_000);
        let path = d.join("cut.vtp");
        file_of(&[("x", Array::F64(&v))], LEVEL, &path);
        let bytes = std::fs::read(&path).expect("read");
        std::fs::write(&path, &bytes[..bytes.len() / 2]).expect("write");
        let f = VtkFile::read(&path).expect("the header is intact");
        assert!(matches!(f.f64s("x"), Err(ReadError::Format { .. })));
        let _ = std::fs::remove_dir_all(&d);
    }
}
