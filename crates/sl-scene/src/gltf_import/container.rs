//! The glTF container: the .glb header and chunks checked before the gltf
//! crate reads them, and the gltf crate's errors worded with a fix.

/// Most validation errors listed in one message.
const MAX_LISTED_ERRORS: usize = 8;

pub(super) fn describe_gltf_error(e: &gltf::Error, is_glb: bool) -> String {
    match e {
        gltf::Error::Binary(b) => {
            format!(
                "not a valid binary glTF (.glb): {b}. The file is truncated or corrupt; re-export or re-download it."
            )
        }
        gltf::Error::Deserialize(d) => {
            if is_glb {
                format!("the JSON chunk of the .glb is invalid: {d}. Re-export the file.")
            } else {
                format!(
                    "not valid glTF JSON (line {}, column {}): {d}. Fix the JSON or re-export the file.",
                    d.line(),
                    d.column()
                )
            }
        }
        gltf::Error::Validation(errs) => {
            let mut list: Vec<String> = errs
                .iter()
                .take(MAX_LISTED_ERRORS)
                .map(|(p, err)| format!("{p}: {err}"))
                .collect();
            if errs.len() > MAX_LISTED_ERRORS {
                list.push(format!("and {} more", errs.len() - MAX_LISTED_ERRORS));
            }
            format!(
                "the file breaks the glTF 2.0 schema: {}. Run the Khronos glTF validator on it and fix what it reports.",
                list.join("; ")
            )
        }
        other => format!("cannot load the file: {other}."),
    }
}

/// Checks the .glb container — header, the JSON chunk and the optional BIN
/// chunk — so that a truncated or corrupt file gets a message that says
/// what is wrong (the gltf crate underflows on some corrupt headers).
pub(super) fn check_glb(bytes: &[u8]) -> Result<(), String> {
    let n = bytes.len();
    if n < 12 {
        return Err(format!(
            "the binary glTF (.glb) is only {n} bytes long, shorter than its 12-byte header: the file is truncated. \
             Re-export or re-download it."
        ));
    }
    let u32_at = |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]) as usize;
    let version = u32_at(4);
    if version != 2 {
        return Err(format!(
            "the .glb header says container version {version}; only glTF 2.0 (version 2) is supported. \
             Re-export the file as glTF 2.0."
        ));
    }
    let length = u32_at(8);
    if length < 20 {
        return Err(format!(
            "the .glb header declares a total length of {length} bytes, too short for the 12-byte header and the \
             8-byte JSON chunk header: the file is corrupt. Re-export it."
        ));
    }
    if length > n {
        return Err(format!(
            "the .glb header declares {length} bytes but the file has only {n}: the file is truncated. \
             Re-export or re-download it."
        ));
    }
    let mut at = 12;
    for (k, (expected, name)) in [(*b"JSON", "JSON"), (*b"BIN\0", "BIN")].iter().enumerate() {
        if at == length && k == 1 {
            break; // the BIN chunk is optional
        }
        if length - at < 8 {
            return Err(format!(
                "the {name} chunk header of the .glb (8 bytes at byte {at}) runs past the declared file length \
                 {length}: the file is truncated or corrupt. Re-export or re-download it."
            ));
        }
        let chunk_len = u32_at(at);
        if bytes[at + 4..at + 8] != *expected {
            return Err(format!(
                "chunk {k} of the .glb (at byte {at}) has type {:?} where the {name} chunk must be: the file is \
                 corrupt or not a glTF 2.0 .glb. Re-export it.",
                String::from_utf8_lossy(&bytes[at + 4..at + 8])
            ));
        }
        let left = length - at - 8;
        if chunk_len > left {
            return Err(format!(
                "the {name} chunk of the .glb declares {chunk_len} bytes but only {left} follow its header: the file \
                 is truncated. Re-export or re-download it."
            ));
        }
        at += 8 + chunk_len;
    }
    Ok(())
}
