//! The files a glTF scene consists of, for the scene digest: the `.gltf`
//! or `.glb` itself and every external file its JSON names
//! (`buffers[].uri`, `images[].uri`), resolved the way the importer reads
//! them — relative to the scene file after percent-decoding (`my%20floor.png`
//! is the file `my floor.png`), or a `file:` URI. `data:` URIs are part of
//! the JSON and need no file.
//!
//! A named file that cannot be read is an error naming the scene, the URI
//! and where it was looked for: hashing the name alone would let an edited
//! or missing file pass as the same scene, and a photon file or tile made
//! for the old one would be accepted.

use crate::error::RenderError;
use sl_scene::percent_decode;
use std::path::{Path, PathBuf};

/// An external file a scene names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneFile {
    /// What names it: `buffer 0`, `image 3`.
    pub what: String,
    /// The URI as written in the scene.
    pub uri: String,
    /// Where it is on disk.
    pub path: PathBuf,
}

/// The glTF JSON of a `.gltf` file, or the JSON chunk of a `.glb`
/// (`None`: not parseable; the importer will say why).
fn gltf_json(bytes: &[u8]) -> Option<serde_json::Value> {
    if bytes.starts_with(b"glTF") {
        let u32_at = |i: usize| Some(u32::from_le_bytes(bytes.get(i..i + 4)?.try_into().ok()?) as usize);
        let (len, kind) = (u32_at(12)?, u32_at(16)?);
        if kind != 0x4E4F_534A {
            return None;
        }
        return serde_json::from_slice(bytes.get(20..20usize.checked_add(len)?)?).ok();
    }
    serde_json::from_slice(bytes).ok()
}

/// The external files that the scene `path` (whose bytes are `bytes`)
/// names, in the order the JSON lists them.
pub fn external_files(path: &Path, bytes: &[u8]) -> Result<Vec<SceneFile>, RenderError> {
    let Some(json) = gltf_json(bytes) else {
        return Ok(Vec::new());
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut files = Vec::new();
    for (section, what) in [("buffers", "buffer"), ("images", "image")] {
        for (i, item) in json[section].as_array().into_iter().flatten().enumerate() {
            let Some(uri) = item["uri"].as_str() else { continue };
            if uri.starts_with("data:") {
                continue;
            }
            let file = if let Some(rest) = uri.strip_prefix("file://").or_else(|| uri.strip_prefix("file:")) {
                PathBuf::from(rest)
            } else {
                let decoded = percent_decode(uri).ok_or_else(|| {
                    RenderError::scene(
                        path,
                        format!(
                            "{what} {i} has the uri \"{uri}\", whose percent-escapes do not decode to UTF-8 \
                             text. Fix the uri."
                        ),
                    )
                })?;
                dir.join(decoded)
            };
            files.push(SceneFile {
                what: format!("{what} {i}"),
                uri: uri.to_owned(),
                path: file,
            });
        }
    }
    Ok(files)
}

/// Reads a file the scene names; the error names the scene, the URI,
/// where it was looked for and the fix.
pub fn read_external(scene: &Path, file: &SceneFile) -> Result<Vec<u8>, RenderError> {
    std::fs::read(&file.path).map_err(|e| {
        RenderError::scene(
            scene,
            format!(
                "{} names the file \"{}\", looked up at {}, which cannot be read ({e}). Put the file there or \
                 fix the uri in the scene.",
                file.what,
                file.uri,
                file.path.display()
            ),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uris_resolve_as_the_importer_reads_them() {
        let json = br#"{"buffers":[{"uri":"a%20b.bin"},{"uri":"data:application/octet-stream;base64,AA=="}],
                       "images":[{"bufferView":0},{"uri":"tex/my%20floor.png"},{"uri":"file:/abs/x.png"}]}"#;
        let files = external_files(Path::new("/s/scene.gltf"), json).unwrap();
        let got: Vec<(&str, &Path)> = files.iter().map(|f| (f.what.as_str(), f.path.as_path())).collect();
        assert_eq!(
            got,
            [
                ("buffer 0", Path::new("/s/a b.bin")),
                ("image 1", Path::new("/s/tex/my floor.png")),
                ("image 2", Path::new("/abs/x.png")),
            ]
        );
        assert_eq!(percent_decode("100%").as_deref(), Some("100%"));
        assert!(external_files(Path::new("s.gltf"), br#"{"images":[{"uri":"%ff"}]}"#).is_err());
    }

    #[test]
    fn a_glb_json_chunk_is_read() {
        let json = br#"{"images":[{"uri":"i.png"}]}  "#;
        let mut glb = b"glTF".to_vec();
        glb.extend(2u32.to_le_bytes());
        glb.extend((20 + json.len() as u32).to_le_bytes());
        glb.extend((json.len() as u32).to_le_bytes());
        glb.extend(0x4E4F_534Au32.to_le_bytes());
        glb.extend(json);
        let files = external_files(Path::new("d/s.glb"), &glb).unwrap();
        assert_eq!(files[0].path, Path::new("d/i.png"));
    }
}
