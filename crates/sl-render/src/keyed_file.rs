//! Keyed files: the container that photon files (`photon_file`) and
//! irradiance-cache files (`cache_file`) share, and the little-endian
//! encoding helpers of their payloads.
//!
//! Layout (little-endian): an 8-byte magic · format version (u32) · key
//! length (u32) · the key (`key = value` lines: what the contents depend
//! on) · payload length (u64) · payload · xxh3-64 checksum of everything
//! before it. [`read`] checks, in order, the magic, the version, the length
//! (truncation) and the checksum (corruption), and hands back the key text
//! and the payload; [`read_matching`] also parses the key and accepts the
//! file only when it equals the config's ([`FileKey`]). Every failure is an
//! error naming the file, what is wrong and the fix.

use crate::error::RenderError;
use crate::output::write_atomically;
use glam::Vec3;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// One kind of keyed file.
pub(crate) struct Kind {
    /// The first 8 bytes.
    pub magic: &'static [u8; 8],
    /// The format version this build writes and reads.
    pub version: u32,
    /// What it is called in messages ("photon file").
    pub name: &'static str,
    /// The fix an error ends with ("Re-create it with …").
    pub fix: &'static str,
}

impl Kind {
    /// An error about the file at `path`: its name, `why`, and the fix.
    pub fn fail(&self, path: &Path, why: &str) -> RenderError {
        RenderError::file(path, format!("{why}. {}.", self.fix))
    }

    /// The error of a file at `path` whose payload does not decode.
    pub fn corrupt(&self, path: &Path) -> RenderError {
        self.fail(
            path,
            "corrupt: its payload does not decode (a bug, or a file edited by hand)",
        )
    }
}

/// The key a keyed file's header holds: `key = value` lines of what its
/// contents depend on.
pub trait FileKey: Sized {
    /// What a header that does not parse is not ("a pass-1 key").
    const WHAT: &'static str;
    /// The key of a header's text (`None`: not such a key).
    fn parse(text: &str) -> Option<Self>;
    /// The first setting in which `self` (the file's) and `wanted` (the
    /// config's) differ: its name, the file's value and the config's.
    fn first_difference(&self, wanted: &Self) -> Option<(String, String, String)>;
}

/// [`read`] that also accepts the file only when its key equals `wanted`:
/// a header that is not a key, or a key that differs, is an error naming
/// the first setting that differs (or the other scene) and the fix.
pub(crate) fn read_matching<K: FileKey>(path: &Path, kind: &Kind, wanted: &K) -> Result<Checked, RenderError> {
    let checked = read(path, kind)?;
    let key = checked
        .key()
        .and_then(K::parse)
        .ok_or_else(|| kind.fail(path, &format!("corrupt: its header is not {}", K::WHAT)))?;
    if let Some((name, file, config)) = key.first_difference(wanted) {
        let what = if name == "scene" {
            format!("it was made from a different scene (scene digest {file}; the config's scene has {config})")
        } else {
            format!("it was made with {name} = {file}, but the config has {name} = {config}")
        };
        return Err(kind.fail(path, &what));
    }
    Ok(checked)
}

/// Writes a `kind` file of `key` and `payload` to `path` (atomically).
/// Returns the file's size in bytes. The header, the payload and the
/// checksum go through one buffered writer to the temporary file, the
/// checksum hashed as they pass: no copy of the payload into a file-sized
/// buffer (whose fresh pages the kernel zeroes: 8.6 % of `secondlight
/// photons` at 1 M photons).
pub(crate) fn write(path: &Path, kind: &Kind, key: &str, payload: &[u8]) -> Result<u64, RenderError> {
    let mut header = Vec::with_capacity(key.len() + 24);
    header.extend_from_slice(kind.magic);
    header.extend_from_slice(&kind.version.to_le_bytes());
    header.extend_from_slice(&(key.len() as u32).to_le_bytes());
    header.extend_from_slice(key.as_bytes());
    header.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    // The streaming hash of the pieces is the one-shot hash of their
    // concatenation, which `read` checks.
    let mut hasher = xxhash_rust::xxh3::Xxh3::new();
    hasher.update(&header);
    hasher.update(payload);
    let checksum = hasher.digest().to_le_bytes();
    write_atomically(path, |tmp| {
        let io = |e| RenderError::io(path, format!("cannot write the {}", kind.name), e);
        let mut out = BufWriter::new(File::create(tmp).map_err(io)?);
        for piece in [&header[..], payload, &checksum] {
            out.write_all(piece).map_err(io)?;
        }
        out.flush().map_err(io)
    })?;
    Ok((header.len() + payload.len() + checksum.len()) as u64)
}

/// A checked file's bytes: the key text and where the payload lies.
pub(crate) struct Checked {
    bytes: Vec<u8>,
    key: std::ops::Range<usize>,
    payload: std::ops::Range<usize>,
}

impl Checked {
    /// The key text (`None`: not UTF-8).
    pub fn key(&self) -> Option<&str> {
        std::str::from_utf8(&self.bytes[self.key.clone()]).ok()
    }

    /// A reader over the payload.
    pub fn payload(&self) -> Reader<'_> {
        Reader {
            buf: &self.bytes[..self.payload.end],
            pos: self.payload.start,
        }
    }
}

/// Reads the `kind` file at `path` and checks its magic, version, length
/// and checksum.
pub(crate) fn read(path: &Path, kind: &Kind) -> Result<Checked, RenderError> {
    let fail = |why: String| kind.fail(path, &why);
    let bytes = std::fs::read(path).map_err(|e| fail(format!("cannot read the {}: {e}", kind.name)))?;
    if bytes.len() < 12 || &bytes[..8] != kind.magic {
        return Err(fail(format!(
            "not a secondlight {} (no {} header)",
            kind.name,
            String::from_utf8_lossy(kind.magic)
        )));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().unwrap_or_default());
    if version != kind.version {
        return Err(fail(format!(
            "{} format version {version}, but this secondlight reads version {}",
            kind.name, kind.version
        )));
    }
    let truncated = || {
        fail(format!(
            "truncated ({} bytes): the write or the copy did not finish",
            bytes.len()
        ))
    };
    let mut r = Reader { buf: &bytes, pos: 12 };
    let key_len = r.u32().map_err(|_| truncated())? as usize;
    let key_start = r.pos;
    r.take(key_len).map_err(|_| truncated())?;
    let key = key_start..r.pos;
    let payload_len = r.u64().map_err(|_| truncated())?;
    let start = r.pos;
    let end = (start as u64).checked_add(payload_len).ok_or_else(truncated)?;
    if bytes.len() as u64 != end + 8 {
        return Err(if (bytes.len() as u64) < end + 8 {
            truncated()
        } else {
            fail("corrupt: the file is longer than its header says".into())
        });
    }
    let end = end as usize;
    let stored = u64::from_le_bytes(bytes[end..].try_into().unwrap_or_default());
    if xxhash_rust::xxh3::xxh3_64(&bytes[..end]) != stored {
        return Err(fail("corrupt: its checksum does not match its contents".into()));
    }
    Ok(Checked {
        bytes,
        key,
        payload: start..end,
    })
}

// ---- encoding ----

pub(crate) fn put_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

pub(crate) fn put_u64(out: &mut Vec<u8>, v: u64) {
    out.extend_from_slice(&v.to_le_bytes());
}

pub(crate) fn put_f32(out: &mut Vec<u8>, v: f32) {
    put_u32(out, v.to_bits());
}

pub(crate) fn put_vec3(out: &mut Vec<u8>, v: Vec3) {
    for c in v.to_array() {
        put_f32(out, c);
    }
}

/// `v` as an unsigned LEB128 varint: 7 bits a byte, low bits first, the
/// top bit set on every byte but the last (small numbers take one byte).
pub(crate) fn put_varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

pub(crate) fn put_bytes(out: &mut Vec<u8>, b: &[u8]) {
    put_u64(out, b.len() as u64);
    out.extend_from_slice(b);
}

pub(crate) fn put_option<T>(out: &mut Vec<u8>, v: Option<&T>, put: impl FnOnce(&mut Vec<u8>, &T)) {
    out.push(u8::from(v.is_some()));
    if let Some(v) = v {
        put(out, v);
    }
}

// ---- decoding ----

/// Bytes ran out, or a value is impossible.
pub(crate) struct Malformed;

/// Reads little-endian values from a payload.
pub(crate) struct Reader<'a> {
    pub(crate) buf: &'a [u8],
    pub(crate) pos: usize,
}

impl<'a> Reader<'a> {
    /// Whether every byte was read.
    pub fn at_end(&self) -> bool {
        self.pos == self.buf.len()
    }

    pub fn take(&mut self, n: usize) -> Result<&'a [u8], Malformed> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.buf.len())
            .ok_or(Malformed)?;
        let b = &self.buf[self.pos..end];
        self.pos = end;
        Ok(b)
    }

    pub fn u8(&mut self) -> Result<u8, Malformed> {
        Ok(self.take(1)?[0])
    }

    pub fn u32(&mut self) -> Result<u32, Malformed> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().map_err(|_| Malformed)?))
    }

    pub fn u64(&mut self) -> Result<u64, Malformed> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().map_err(|_| Malformed)?))
    }

    pub fn f32(&mut self) -> Result<f32, Malformed> {
        Ok(f32::from_bits(self.u32()?))
    }

    pub fn f64(&mut self) -> Result<f64, Malformed> {
        Ok(f64::from_bits(self.u64()?))
    }

    pub fn vec3(&mut self) -> Result<Vec3, Malformed> {
        Ok(Vec3::new(self.f32()?, self.f32()?, self.f32()?))
    }

    /// A [`put_varint`] value (at most 10 bytes, no bits beyond 64).
    pub fn varint(&mut self) -> Result<u64, Malformed> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let byte = self.u8()?;
            let bits = u64::from(byte & 0x7f);
            if shift == 63 && bits > 1 {
                return Err(Malformed);
            }
            v |= bits << shift;
            if byte & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err(Malformed)
    }

    pub fn bytes(&mut self) -> Result<&'a [u8], Malformed> {
        let n = self.u64()?;
        self.take(usize::try_from(n).map_err(|_| Malformed)?)
    }

    /// A count of items of `item_size` bytes each that fit in what is left.
    pub fn count(&mut self, item_size: usize) -> Result<usize, Malformed> {
        let n = usize::try_from(self.u64()?).map_err(|_| Malformed)?;
        if n.checked_mul(item_size).is_none_or(|b| b > self.buf.len() - self.pos) {
            return Err(Malformed);
        }
        Ok(n)
    }

    pub fn option<T>(&mut self, get: impl FnOnce(&mut Self) -> Result<T, Malformed>) -> Result<Option<T>, Malformed> {
        match self.u8()? {
            0 => Ok(None),
            1 => get(self).map(Some),
            _ => Err(Malformed),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn varints_round_trip_and_overlong_ones_are_malformed() {
        let values = [0, 1, 127, 128, 300, u32::MAX as u64, u64::MAX - 1, u64::MAX];
        let mut buf = Vec::new();
        for v in values {
            put_varint(&mut buf, v);
        }
        // One byte below 128, two up to 2¹⁴, ten for the top bit.
        assert_eq!(buf.len(), 1 + 1 + 1 + 2 + 2 + 5 + 10 + 10);
        let mut r = Reader { buf: &buf, pos: 0 };
        for v in values {
            assert_eq!(r.varint().ok(), Some(v));
        }
        assert!(r.at_end());
        // Eleven continuation bytes, or a tenth byte with bits beyond 64.
        let too_long = [0x80u8; 11];
        assert!(Reader { buf: &too_long, pos: 0 }.varint().is_err());
        let mut beyond = vec![0xffu8; 9];
        beyond.push(0x02);
        assert!(Reader { buf: &beyond, pos: 0 }.varint().is_err());
        assert!(Reader { buf: &[0x80], pos: 0 }.varint().is_err(), "truncated");
    }
}
