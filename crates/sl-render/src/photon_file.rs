//! Photon files: pass 1 saved by `secondlight photons CONFIG --out FILE`
//! and read back by `photons.load = FILE` — so a farm traces photons once
//! and every tile or batch job reuses them.
//!
//! What is stored: pass 1 as pass 2 reads it — the caustic map's photons,
//! the global map's photons with the split's class of each, the
//! precomputed-irradiance records (whole and high part), the split's
//! high-energy photons by voxel, its voxels, `Eavg`, `Emax`, threshold,
//! `cmax`, the estimate's `k` and radius, and pass 1's part of the report. kd-trees are not stored: they are rebuilt from the stored
//! positions by the same deterministic build, so a loaded pass 1 renders
//! the same image bit for bit, and the file stays plain data.
//!
//! Layout: the `keyed_file` container — `SLPHOTON` · format version · the
//! key ([`Pass1Key::text`]: the scene's digest and every setting pass 1
//! depends on) · payload · xxh3-64 checksum. Reading checks, in order, the magic,
//! the version, the length (truncation), the checksum (corruption) and the
//! key against the config's (a different scene or setting): any failure is
//! an error naming the file and the fix, never a wrong image.

use crate::keyed_file::{Kind, Malformed, Reader, put_bytes, put_f32, put_option, put_u32, put_u64, put_vec3};
use crate::pipeline::PlanItem;
use crate::stages::{Pass1, Pass1Key};
use serde_json::json;
use sl_gather::{HighPass, PhotonPass};
use sl_photon::{Estimate, IrradianceRecord, Photon, PhotonMap, PrecomputedIrradiance};
use sl_split::{HighVoxel, Split, VoxelGrid, VoxelKey};
use std::path::Path;

/// The format version this build writes and reads.
pub const VERSION: u32 = 4;

const KIND: Kind = Kind {
    magic: b"SLPHOTON",
    version: VERSION,
    name: "photon file",
    fix: "Re-create it with `secondlight photons CONFIG --out FILE` (same config), or remove photons.load",
};

/// Plan parts pass 1 reports (a file's plan names only these).
const PASS1_PARTS: [&str; 5] = [
    "path tracer",
    "global photon map",
    "precomputed irradiance",
    "caustic photon map",
    "low/high-energy split",
];

/// Writes `pass1`, built under `key`, to `path` (atomically). Returns the
/// file's size in bytes.
pub fn write(path: &Path, key: &Pass1Key, pass1: &Pass1) -> Result<u64, String> {
    let mut payload = Vec::new();
    let report = json!({ "plan": pass1.plan, "counts": pass1.counts, "seconds": pass1.seconds });
    put_bytes(&mut payload, report.to_string().as_bytes());
    encode(&mut payload, &pass1.pass);

    crate::keyed_file::write(path, &KIND, &key.text(), &payload)
}

/// Reads the photon file at `path`, accepting it only when its key equals
/// `wanted` (the config's pass-1 key).
pub fn read(path: &Path, wanted: &Pass1Key) -> Result<Pass1, String> {
    let fail = |why: String| KIND.fail(path, &why);
    let checked = crate::keyed_file::read(path, &KIND)?;
    let key = checked
        .key()
        .and_then(Pass1Key::parse)
        .ok_or_else(|| fail("corrupt: its header is not a pass-1 key".into()))?;
    if let Some((name, file, config)) = key.first_difference(wanted) {
        let what = if name == "scene" {
            format!("it was made from a different scene (scene digest {file}; the config's scene has {config})")
        } else {
            format!("it was made with {name} = {file}, but the config has {name} = {config}")
        };
        return Err(fail(what));
    }
    let corrupt = || fail("corrupt: its payload does not decode (a bug, or a file edited by hand)".into());
    let mut p = checked.payload();
    let report = p.bytes().map_err(|_| corrupt())?;
    let (plan, counts, seconds) = decode_report(report).ok_or_else(corrupt)?;
    let pass = decode(&mut p).map_err(|_| corrupt())?;
    if !p.at_end() {
        return Err(corrupt());
    }
    Ok(Pass1 {
        pass,
        plan,
        counts,
        seconds,
    })
}

type JsonMap = serde_json::Map<String, serde_json::Value>;

fn decode_report(bytes: &[u8]) -> Option<(Vec<PlanItem>, JsonMap, JsonMap)> {
    let v: serde_json::Value = serde_json::from_slice(bytes).ok()?;
    let plan = v["plan"]
        .as_array()?
        .iter()
        .map(|item| {
            Some(PlanItem {
                part: PASS1_PARTS.into_iter().find(|p| Some(*p) == item["part"].as_str())?,
                built: item["built"].as_bool()?,
                reason: item["reason"].as_str()?.to_owned(),
            })
        })
        .collect::<Option<Vec<_>>>()?;
    Some((
        plan,
        v["counts"].as_object()?.clone(),
        v["seconds"].as_object()?.clone(),
    ))
}

// ---- encoding ----

fn put_photons(out: &mut Vec<u8>, photons: &[Photon]) {
    put_u64(out, photons.len() as u64);
    for p in photons {
        for v in [p.position, p.wi, p.flux, p.normal] {
            put_vec3(out, v);
        }
        put_u32(out, p.index);
        out.extend_from_slice(&p.depth.to_le_bytes());
    }
}

fn put_records(out: &mut Vec<u8>, pre: &PrecomputedIrradiance) {
    put_f32(out, pre.max_radius());
    put_u64(out, pre.records.len() as u64);
    for r in &pre.records {
        for v in [r.position, r.normal, r.irradiance, r.high] {
            put_vec3(out, v);
        }
        put_f32(out, r.radius2);
    }
}

fn encode(out: &mut Vec<u8>, pass: &PhotonPass) {
    put_u64(out, pass.estimate.k as u64);
    put_f32(out, pass.estimate.max_radius);
    // The global map's photons travel with its records: lookups fall back
    // to the map where no record serves.
    put_option(out, pass.irradiance.as_ref(), |out, pre| {
        put_u64(out, pre.map().emitted);
        put_photons(out, &pre.map().photons);
        put_u64(out, pre.high_classes().len() as u64);
        out.extend(pre.high_classes().iter().map(|&h| h as u8));
        put_records(out, pre);
    });
    put_option(out, pass.caustic.as_ref(), |out, map| {
        put_u64(out, map.emitted);
        put_photons(out, &map.photons);
    });
    put_option(out, pass.high.as_ref(), |out, high| {
        let s = &high.split;
        put_option(out, s.grid.as_ref(), |out, g| put_f32(out, g.edge));
        // Which photons are high is written with the global map above.
        put_photons(out, &s.high);
        put_u64(out, s.voxels.len() as u64);
        for v in &s.voxels {
            for c in v.key.cell {
                put_u32(out, c as u32);
            }
            out.push(v.key.side);
            put_u32(out, v.first);
            put_u32(out, v.count);
            for x in [v.flux, v.normal, v.bounds.min, v.bounds.max] {
                put_vec3(out, x);
            }
            put_f32(out, v.cone_cos);
            put_f32(out, v.cone_sin);
        }
        for x in [s.eavg, s.emax, s.threshold, s.cmax] {
            put_u64(out, x.to_bits());
        }
    });
}

// ---- decoding ----

// Photon-file values over the shared reader.

fn photons(r: &mut Reader) -> Result<Vec<Photon>, Malformed> {
    let n = r.count(54)?;
    (0..n)
        .map(|_| {
            Ok(Photon {
                position: r.vec3()?,
                wi: r.vec3()?,
                flux: r.vec3()?,
                normal: r.vec3()?,
                index: r.u32()?,
                depth: r.u16()?,
            })
        })
        .collect()
}

/// Records of precomputed irradiance estimated from `map`, whose photons
/// `high` marks as the split's high-energy ones.
fn records(
    r: &mut Reader,
    map: PhotonMap,
    high: Vec<bool>,
    estimate: &Estimate,
) -> Result<PrecomputedIrradiance, Malformed> {
    let max_radius = r.f32()?;
    if max_radius.to_bits() != estimate.max_radius.to_bits() {
        return Err(Malformed);
    }
    let n = r.count(52)?;
    let records = (0..n)
        .map(|_| {
            Ok(IrradianceRecord {
                position: r.vec3()?,
                normal: r.vec3()?,
                irradiance: r.vec3()?,
                high: r.vec3()?,
                radius2: r.f32()?,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(PrecomputedIrradiance::from_records(map, high, records, estimate))
}

fn voxel(r: &mut Reader) -> Result<HighVoxel, Malformed> {
    let cell = [r.u32()? as i32, r.u32()? as i32, r.u32()? as i32];
    let side = r.u8()?;
    let (first, count) = (r.u32()?, r.u32()?);
    let (flux, normal) = (r.vec3()?, r.vec3()?);
    let bounds = sl_geometry::Bounds3 {
        min: r.vec3()?,
        max: r.vec3()?,
    };
    Ok(HighVoxel {
        key: VoxelKey { cell, side },
        first,
        count,
        flux,
        normal,
        bounds,
        cone_cos: r.f32()?,
        cone_sin: r.f32()?,
    })
}

fn decode(r: &mut Reader) -> Result<PhotonPass, Malformed> {
    let estimate = Estimate {
        k: usize::try_from(r.u64()?).map_err(|_| Malformed)?,
        max_radius: r.f32()?,
    };
    let irradiance = r.option(|r| {
        let emitted = r.u64()?;
        let map = PhotonMap::new(photons(r)?, emitted);
        let n = r.count(1)?;
        if n != 0 && n != map.len() {
            return Err(Malformed);
        }
        let high = (0..n).map(|_| Ok(r.u8()? != 0)).collect::<Result<Vec<_>, _>>()?;
        records(r, map, high, &estimate)
    })?;
    let caustic = r.option(|r| {
        let emitted = r.u64()?;
        Ok(PhotonMap::new(photons(r)?, emitted))
    })?;
    let high = r.option(|r| {
        let grid = r.option(|r| Ok(VoxelGrid { edge: r.f32()? }))?;
        let is_high = irradiance.as_ref().ok_or(Malformed)?.high_classes().to_vec();
        let high = photons(r)?;
        if is_high.iter().filter(|&&h| h).count() != high.len() {
            return Err(Malformed);
        }
        let n = r.count(77)?;
        let voxels = (0..n).map(|_| voxel(r)).collect::<Result<Vec<_>, _>>()?;
        if voxels
            .iter()
            .any(|v| v.first as u64 + v.count as u64 > high.len() as u64)
        {
            return Err(Malformed);
        }
        let split = Split {
            grid,
            is_high,
            high,
            voxels,
            eavg: r.f64()?,
            emax: r.f64()?,
            threshold: r.f64()?,
            cmax: r.f64()?,
        };
        Ok(HighPass { split })
    })?;
    Ok(PhotonPass {
        irradiance,
        caustic,
        estimate,
        high,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stages::tests::key;
    use glam::Vec3;
    use sl_split::{EmaxRule, SplitSettings, split_photons};

    /// A pass 1 by hand: a caustic map, a split with one hot spot, and
    /// precomputed irradiance of both maps.
    fn pass1() -> Pass1 {
        let photon = |i: u32, p: Vec3| Photon {
            position: p,
            wi: Vec3::Y,
            flux: Vec3::new(1e-3, 2e-3, 0.5e-3),
            normal: Vec3::Y,
            index: i,
            depth: (i % 3) as u16,
        };
        let mut photons: Vec<Photon> = (0..2000u32)
            .map(|i| photon(i, Vec3::new((i % 40) as f32 / 40.0, 0.0, (i / 40) as f32 / 50.0)))
            .collect();
        photons.extend((0..1000u32).map(|i| photon(2000 + i, Vec3::new(0.5, 0.0, 0.5 + i as f32 * 1e-5))));
        let estimate = Estimate { k: 20, max_radius: 0.1 };
        let settings = SplitSettings {
            voxel_edge: 0.1,
            pilot_fraction: 1.0,
            emax: EmaxRule::Factor(5.0),
            eavg: None,
        };
        let split = split_photons(&photons, 3000, 1.0, &settings);
        assert!(!split.voxels.is_empty());
        let global = PhotonMap::new(photons.clone(), 3000);
        let irradiance = PrecomputedIrradiance::build_split(global, split.is_high.clone(), 2, &estimate);
        let pass = PhotonPass {
            irradiance: Some(irradiance),
            caustic: Some(PhotonMap::new(photons[..500].to_vec(), 900)),
            estimate,
            high: Some(HighPass { split }),
        };
        Pass1 {
            pass,
            plan: vec![PlanItem {
                part: "global photon map",
                built: true,
                reason: "3000 photons".into(),
            }],
            counts: json!({ "photons": { "k": 20 } })
                .as_object()
                .cloned()
                .unwrap_or_default(),
            seconds: JsonMap::new(),
        }
    }

    #[test]
    fn a_written_pass1_reads_back_exactly() {
        let dir = std::env::temp_dir().join(format!("sl-photon-file-{}", std::process::id()));
        let path = dir.join("p.slp");
        let original = pass1();
        write(&path, &key(&[]), &original).unwrap();
        let back = read(&path, &key(&[])).unwrap();
        let (a, b) = (&original.pass, &back.pass);
        assert_eq!(a.estimate, b.estimate);
        let (ai, bi) = (a.irradiance.as_ref().unwrap(), b.irradiance.as_ref().unwrap());
        assert_eq!(ai.records, bi.records);
        assert!(
            ai.records.iter().any(|r| r.high != Vec3::ZERO),
            "records hold a high part"
        );
        assert_eq!(ai.map().photons, bi.map().photons);
        assert_eq!(ai.high_classes(), bi.high_classes());
        let (ac, bc) = (a.caustic.as_ref().unwrap(), b.caustic.as_ref().unwrap());
        assert_eq!((&ac.photons, ac.emitted), (&bc.photons, bc.emitted));
        let (ah, bh) = (a.high.as_ref().unwrap(), b.high.as_ref().unwrap());
        assert_eq!(ah.split.voxels, bh.split.voxels);
        assert_eq!((&ah.split.is_high, &ah.split.high), (&bh.split.is_high, &bh.split.high));
        assert_eq!(ah.split.grid, bh.split.grid);
        assert_eq!(ah.split.cmax.to_bits(), bh.split.cmax.to_bits());
        // Rebuilt trees answer exactly as the originals.
        let mut s = Vec::new();
        for i in 0..200 {
            let x = Vec3::new(i as f32 / 200.0, 0.0, 0.5);
            assert_eq!(ai.lookup(x, Vec3::Y, &mut s), bi.lookup(x, Vec3::Y, &mut s));
            let est = &a.estimate;
            assert_eq!(
                ac.irradiance(x, Vec3::Y, est, &mut s),
                bc.irradiance(x, Vec3::Y, est, &mut s)
            );
        }
        assert_eq!(back.plan[0].part, "global photon map");
        assert_eq!(back.counts, original.counts);
        let e = read(&path, &key(&["photons.k=7"])).err().unwrap();
        assert!(e.contains("photons.k = 50, but the config has photons.k = 7"), "{e}");
    }
}
