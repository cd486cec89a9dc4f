//! Buffers and accessors: buffer URIs resolved and loaded, and every
//! byte range, component type and count of an accessor checked before the
//! gltf crate's reader touches it.

use gltf::accessor::{DataType, Dimensions};
use std::path::{Path, PathBuf};

/// Most elements accepted in an accessor without a bufferView (all zeros
/// except its sparse values): more is a broken file, not a scene.
const MAX_VIEWLESS_COUNT: usize = 1 << 26;

pub(super) fn buffer_name(buffer: &gltf::Buffer) -> String {
    match buffer.source() {
        gltf::buffer::Source::Bin => format!("buffer {} (the .glb BIN chunk)", buffer.index()),
        gltf::buffer::Source::Uri(u) if u.starts_with("data:") => {
            format!("buffer {} (embedded base64)", buffer.index())
        }
        gltf::buffer::Source::Uri(u) => format!("buffer {} (\"{u}\")", buffer.index()),
    }
}

/// Decodes `%XX` escapes as the gltf crate does (malformed escapes stay as
/// they are), but fails instead of panicking when the result is not UTF-8.
/// Public so that whoever resolves a scene's files (the driver's scene
/// digest) decodes URIs exactly as the importer reads them.
pub fn percent_decode(uri: &str) -> Option<String> {
    let s = uri.as_bytes();
    let mut out = Vec::with_capacity(s.len());
    let mut i = 0;
    while i < s.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if s[i] == b'%'
            && i + 2 < s.len()
            && let (Some(h), Some(l)) = (hex(s[i + 1]), hex(s[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
            continue;
        }
        out.push(s[i]);
        i += 1;
    }
    String::from_utf8(out).ok()
}

/// Where a URI that is not a `data:` URI points on disk, checked the way the
/// gltf crate will read it: relative to the glTF file (percent-decoded), or
/// a `file:` URI. `what` names the referring object for messages.
pub(super) fn uri_file(base: &Path, uri: &str, what: &str) -> Result<PathBuf, String> {
    if let Some(rest) = uri.strip_prefix("file://").or_else(|| uri.strip_prefix("file:")) {
        return Ok(PathBuf::from(rest));
    }
    if uri.contains(':') {
        return Err(format!(
            "{what} has the uri \"{uri}\", whose scheme is not supported (only relative paths, file: and data: \
             URIs). Put the data beside the glTF file and use a relative path."
        ));
    }
    match percent_decode(uri) {
        Some(p) => Ok(base.join(p)),
        None => Err(format!(
            "{what} has the uri \"{uri}\", whose percent-escapes do not decode to UTF-8 text. Fix the uri."
        )),
    }
}

pub(super) fn load_buffers(
    doc: &gltf::Document,
    mut blob: Option<Vec<u8>>,
    base: &Path,
    is_glb: bool,
) -> Result<Vec<gltf::buffer::Data>, String> {
    let mut out = Vec::new();
    for buffer in doc.buffers() {
        let source = buffer.source();
        let data = match source {
            gltf::buffer::Source::Bin if !is_glb => {
                return Err(format!(
                    "buffer {} has no `uri`; only the first buffer of a .glb may leave it out (it is then the BIN \
                     chunk). Give the buffer a uri.",
                    buffer.index()
                ));
            }
            gltf::buffer::Source::Bin if blob.is_none() => {
                return Err(format!(
                    "buffer {} has no `uri`, so it is the .glb's BIN chunk, but the file has no BIN chunk (or an \
                     earlier buffer took it). Re-export the file.",
                    buffer.index()
                ));
            }
            gltf::buffer::Source::Uri(u) if !u.starts_with("data:") => {
                let file = uri_file(base, u, &buffer_name(&buffer))?;
                let mut data = std::fs::read(&file).map_err(|e| {
                    format!(
                        "cannot load {}: {e}. It is looked up at {}; put the file there or fix the uri.",
                        buffer_name(&buffer),
                        file.display()
                    )
                })?;
                data.resize(data.len().next_multiple_of(4), 0);
                gltf::buffer::Data(data)
            }
            _ => gltf::buffer::Data::from_source_and_blob(source, Some(base), &mut blob)
                .map_err(|e| format!("cannot load {}: {e}. Re-export the file.", buffer_name(&buffer)))?,
        };
        if data.len() < buffer.length() {
            return Err(format!(
                "{} holds {} bytes but declares byteLength {}: the buffer is truncated. Re-export the file.",
                buffer_name(&buffer),
                data.len(),
                buffer.length()
            ));
        }
        out.push(data);
    }
    Ok(out)
}

/// Checks that `count` elements of `size` bytes at `offset` with the view's
/// stride fit in the view, and the view in its buffer.
pub(super) fn check_range(
    buffers: &[gltf::buffer::Data],
    view: &gltf::buffer::View,
    offset: usize,
    count: usize,
    size: usize,
    what: &str,
) -> Result<(), String> {
    let buf_len = buffers[view.buffer().index()].len();
    let view_end = view.offset().checked_add(view.length());
    if view_end.is_none_or(|e| e > buf_len) {
        return Err(format!(
            "bufferView {} (byteOffset {}, byteLength {}) used by {what} runs past the end of {} ({buf_len} bytes). \
             The file is truncated or its bufferViews are wrong; re-export it.",
            view.index(),
            view.offset(),
            view.length(),
            buffer_name(&view.buffer())
        ));
    }
    let stride = view.stride().unwrap_or(size);
    if stride < size {
        return Err(format!(
            "bufferView {} has byteStride {stride}, smaller than the {size}-byte elements of {what}: the elements \
             would overlap. Re-export the file.",
            view.index()
        ));
    }
    if count == 0 {
        return Ok(());
    }
    let need = stride
        .checked_mul(count - 1)
        .and_then(|s| s.checked_add(offset))
        .and_then(|s| s.checked_add(size));
    if need.is_none_or(|n| n > view.length()) {
        return Err(format!(
            "{what} needs {} bytes of bufferView {} but the view has {} bytes: the accessor is out of range \
             (a buffer too short for its accessor). Re-export the file.",
            need.map_or("more than 2^64".to_owned(), |n| n.to_string()),
            view.index(),
            view.length()
        ));
    }
    Ok(())
}

/// The (component type, dimensions) pairs that the gltf crate's reader
/// handles for one attribute (anything else makes it panic or misread).
type Layouts = &'static [(DataType, Dimensions)];

pub(super) const POSITION_LAYOUTS: Layouts = &[(DataType::F32, Dimensions::Vec3)];
pub(super) const NORMAL_LAYOUTS: Layouts = &[(DataType::F32, Dimensions::Vec3)];
pub(super) const TANGENT_LAYOUTS: Layouts = &[(DataType::F32, Dimensions::Vec4)];
pub(super) const TEXCOORD_LAYOUTS: Layouts = &[
    (DataType::F32, Dimensions::Vec2),
    (DataType::U8, Dimensions::Vec2),
    (DataType::U16, Dimensions::Vec2),
];
pub(super) const COLOR_LAYOUTS: Layouts = &[
    (DataType::F32, Dimensions::Vec3),
    (DataType::U8, Dimensions::Vec3),
    (DataType::U16, Dimensions::Vec3),
    (DataType::F32, Dimensions::Vec4),
    (DataType::U8, Dimensions::Vec4),
    (DataType::U16, Dimensions::Vec4),
];
pub(super) const INDEX_LAYOUTS: Layouts = &[
    (DataType::U8, Dimensions::Scalar),
    (DataType::U16, Dimensions::Scalar),
    (DataType::U32, Dimensions::Scalar),
];

/// Checks everything the gltf crate's reader assumes of an accessor: its
/// type is one the reader handles (`layouts`), integer attributes are
/// normalized, counts are at least 1, every byte range lies inside its view
/// and buffer, and sparse indices are strictly increasing and in range.
pub(super) fn check_accessor(
    buffers: &[gltf::buffer::Data],
    acc: &gltf::Accessor,
    what: &str,
    layouts: Layouts,
    normalized_ints: bool,
) -> Result<(), String> {
    let what = format!("accessor {} ({what})", acc.index());
    let (dt, dim) = (acc.data_type(), acc.dimensions());
    if !layouts.contains(&(dt, dim)) {
        let allowed: Vec<String> = layouts.iter().map(|(d, m)| format!("{m:?} of {d:?}")).collect();
        return Err(format!(
            "{what} holds {dim:?} of {dt:?}, but glTF requires one of: {}. Fix or re-export the mesh.",
            allowed.join(", ")
        ));
    }
    if normalized_ints && dt != DataType::F32 && !acc.normalized() {
        return Err(format!(
            "{what} holds integer {dt:?} components that are not `normalized`, which glTF 2.0 does not allow here \
             (without KHR_mesh_quantization). Re-export the mesh with float or normalized data."
        ));
    }
    let count = acc.count();
    if count == 0 {
        return Err(format!(
            "{what} has count 0, but glTF requires count ≥ 1. Remove the empty primitive or re-export the mesh."
        ));
    }
    match acc.view() {
        Some(view) => check_range(buffers, &view, acc.offset(), count, acc.size(), &what)?,
        None if count > MAX_VIEWLESS_COUNT => {
            return Err(format!(
                "{what} has no bufferView and count {count}: more than {MAX_VIEWLESS_COUNT} zero elements is not a \
                 plausible scene. Fix the accessor's count."
            ));
        }
        None => {}
    }
    if let Some(sparse) = acc.sparse() {
        let n = sparse.count();
        if n == 0 || n > count {
            return Err(format!(
                "{what} has sparse.count {n}, but it must be between 1 and the accessor's count {count}. Re-export \
                 the file."
            ));
        }
        let idx = sparse.indices();
        let isize = match idx.index_type() {
            gltf::accessor::sparse::IndexType::U8 => 1,
            gltf::accessor::sparse::IndexType::U16 => 2,
            gltf::accessor::sparse::IndexType::U32 => 4,
        };
        check_range(
            buffers,
            &idx.view(),
            idx.offset(),
            n,
            isize,
            &format!("{what}, sparse indices"),
        )?;
        let val = sparse.values();
        check_range(
            buffers,
            &val.view(),
            val.offset(),
            n,
            acc.size(),
            &format!("{what}, sparse values"),
        )?;
        // Sparse indices must address elements of the accessor, in strictly
        // increasing order (the gltf crate silently drops the others).
        let view = idx.view();
        let stride = view.stride().unwrap_or(isize);
        let data = &buffers[view.buffer().index()][view.offset()..view.offset() + view.length()];
        let mut previous: Option<usize> = None;
        for k in 0..n {
            let at = idx.offset() + k * stride;
            let i = match isize {
                1 => data[at] as usize,
                2 => u16::from_le_bytes([data[at], data[at + 1]]) as usize,
                _ => u32::from_le_bytes([data[at], data[at + 1], data[at + 2], data[at + 3]]) as usize,
            };
            if i >= count {
                return Err(format!(
                    "{what}: sparse index {i} is out of range (the accessor has {count} elements). Re-export the file."
                ));
            }
            if previous.is_some_and(|p| i <= p) {
                return Err(format!(
                    "{what}: sparse indices must increase strictly, but index {i} follows {}. Re-export the file.",
                    previous.unwrap_or_default()
                ));
            }
            previous = Some(i);
        }
    }
    Ok(())
}

pub(super) fn finite3(v: [f32; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_decoding_never_panics() {
        assert_eq!(percent_decode("a%20b.bin").as_deref(), Some("a b.bin"));
        assert_eq!(percent_decode("100%").as_deref(), Some("100%"));
        assert_eq!(percent_decode("%4").as_deref(), Some("%4"));
        assert_eq!(percent_decode("%zz").as_deref(), Some("%zz"));
        assert_eq!(percent_decode("%FF.bin"), None);
    }
}
