//! Photon files: pass 1 saved by `secondlight photons CONFIG --out FILE`
//! and read back by `photons.load = FILE` — so a farm traces photons once
//! and every tile or batch job reuses them.
//!
//! What is stored: pass 1 as pass 2 reads it — the caustic map's photons,
//! the global map's photons with the split's class of each (one bit), the
//! spacing of the precomputed-irradiance records, the split's high-energy
//! photons by voxel (as their places in the global map), its voxels,
//! `Eavg`, `Emax`, threshold, `cmax`, the estimate's `k` and radius, and
//! pass 1's part of the report. Photons are written as they are in memory,
//! 23 bytes each ([`put_photons`]). Neither kd-trees nor the
//! records' estimates are stored: trees are rebuilt from the stored
//! positions by the same deterministic build and records are estimated at
//! their first lookup, as in the pass that wrote the file, so a loaded
//! pass 1 renders the same image bit for bit, and the file stays plain
//! data. Version 6 (this layout) stores the 24-byte photon of issue 15
//! (quantised flux and directions, no path index); version 5 stored the
//! earlier 54-byte photons losslessly, with palettes and index steps.
//! Older files are refused with the fix (re-create them): their photons
//! are not the ones this build traces.
//!
//! Layout: the `keyed_file` container — `SLPHOTON` · format version · the
//! key ([`Pass1Key::text`]: the scene's digest and every setting pass 1
//! depends on) · payload · xxh3-64 checksum. Reading checks, in order, the magic,
//! the version, the length (truncation), the checksum (corruption) and the
//! key against the config's (a different scene or setting): any failure is
//! an error naming the file and the fix, never a wrong image.

use crate::error::RenderError;
use crate::keyed_file::{
    Kind, Malformed, Reader, put_bytes, put_f32, put_option, put_u32, put_u64, put_varint, put_vec3,
};
use crate::pipeline::{PlanItem, PlanPart};
use crate::report::{Pass1Counts, Pass1Seconds};
use crate::stages::{Pass1, Pass1Key};
use serde_json::json;
use sl_gather::{HighPass, PhotonPass};
use sl_photon::{Estimate, Photon, PhotonMap, PrecomputedIrradiance};
use sl_split::{HighVoxel, Split, VoxelGrid, VoxelKey};
use std::path::Path;

/// The format version this build writes and reads.
pub const VERSION: u32 = 6;

const KIND: Kind = Kind {
    magic: b"SLPHOTON",
    version: VERSION,
    name: "photon file",
    fix: "Re-create it with `secondlight photons CONFIG --out FILE` (same config), or remove photons.load",
};

/// Writes `pass1`, built under `key`, to `path` (atomically). Returns the
/// file's size in bytes.
pub fn write(path: &Path, key: &Pass1Key, pass1: &Pass1) -> Result<u64, RenderError> {
    let mut payload = Vec::new();
    let report = json!({ "plan": pass1.plan, "counts": pass1.counts, "seconds": pass1.seconds });
    put_bytes(&mut payload, report.to_string().as_bytes());
    encode(&mut payload, &pass1.pass)
        .map_err(|e| RenderError::bug(format!("{}: cannot write the photon file: {e}", path.display())))?;

    crate::keyed_file::write(path, &KIND, &key.text(), &payload)
}

/// Reads the photon file at `path`, accepting it only when its key equals
/// `wanted` (the config's pass-1 key).
pub fn read(path: &Path, wanted: &Pass1Key) -> Result<Pass1, RenderError> {
    let checked = crate::keyed_file::read_matching(path, &KIND, wanted)?;
    let corrupt = || KIND.corrupt(path);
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

/// Pass 1's part of the report as a photon file holds it.
#[derive(serde::Deserialize)]
struct Pass1Report {
    plan: Vec<PlanItem>,
    counts: Pass1Counts,
    seconds: Pass1Seconds,
}

fn decode_report(bytes: &[u8]) -> Option<(Vec<PlanItem>, Pass1Counts, Pass1Seconds)> {
    let r: Pass1Report = serde_json::from_slice(bytes).ok()?;
    // Only pass 1's parts: anything else is not a file this program wrote.
    r.plan
        .iter()
        .all(|item| PlanPart::PASS1.contains(&item.part))
        .then_some((r.plan, r.counts, r.seconds))
}

// ---- encoding ----

/// Photons are written in the map's order, each as it is in memory
/// ([`Photon::bits`]): position, the three flux words, the encoded
/// direction and normal, and the bounce count as a varint — 23 bytes a
/// photon, and exact, so a loaded pass renders the same image bit for bit.
fn put_photons(out: &mut Vec<u8>, photons: &[Photon]) {
    // Room for them all at once (a depth below 128 is one varint byte):
    // growing by doubling would copy the map's bytes several times over.
    out.reserve(8 + 23 * photons.len());
    put_u64(out, photons.len() as u64);
    for p in photons {
        let (flux, wi, normal, depth) = p.bits();
        put_vec3(out, p.position);
        for w in [flux[0], flux[1], flux[2], wi, normal] {
            out.extend_from_slice(&w.to_le_bytes());
        }
        put_varint(out, depth as u64);
    }
}

/// A signed step as an unsigned varint value: 0, −1, 1, −2, … → 0, 1, 2, 3, …
fn zigzag(v: i64) -> u64 {
    ((v << 1) ^ (v >> 63)) as u64
}

fn unzigzag(z: u64) -> i64 {
    ((z >> 1) as i64) ^ -((z & 1) as i64)
}

/// One bit per photon: whether the split sent it to the high-energy map.
fn put_classes(out: &mut Vec<u8>, high: &[bool]) {
    put_u64(out, high.len() as u64);
    out.extend(
        high.chunks(8)
            .map(|c| c.iter().rev().fold(0u8, |b, &h| (b << 1) | h as u8)),
    );
}

/// The split's high-energy photons: their places in the global map, as
/// steps from the previous one.
fn put_high_places(out: &mut Vec<u8>, high: &[u32]) {
    put_u64(out, high.len() as u64);
    let mut previous = 0i64;
    for &place in high {
        put_varint(out, zigzag(place as i64 - previous));
        previous = place as i64;
    }
}

fn encode(out: &mut Vec<u8>, pass: &PhotonPass) -> Result<(), &'static str> {
    if pass.high.is_some() && pass.irradiance.is_none() {
        return Err("a split without a global map (a bug in pass 1)");
    }
    put_u64(out, pass.estimate.k as u64);
    put_f32(out, pass.estimate.max_radius);
    // The records are not stored: they are estimated from the map at
    // their first lookup, as in the pass that wrote the file.
    put_option(out, pass.irradiance.as_ref(), |out, pre| {
        put_u64(out, pre.map().emitted);
        put_u64(out, pre.every() as u64);
        put_photons(out, &pre.map().photons);
        put_classes(out, pre.high_classes());
    });
    put_option(out, pass.caustic.as_ref(), |out, map| {
        put_u64(out, map.emitted);
        put_photons(out, &map.photons);
    });
    put_option(out, pass.high.as_ref(), |out, high| {
        let s = &high.split;
        put_option(out, s.grid.as_ref(), |out, g| put_f32(out, g.edge));
        // Which photons are high is written with the global map above.
        put_high_places(out, &s.high);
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
    Ok(())
}

// ---- decoding ----

// Photon-file values over the shared reader.

/// The smallest a photon can be written in (see [`put_photons`]).
const MIN_PHOTON_BYTES: usize = 23;

fn photons(r: &mut Reader) -> Result<Vec<Photon>, Malformed> {
    let n = r.count(MIN_PHOTON_BYTES)?;
    (0..n)
        .map(|_| {
            let position = r.vec3()?;
            let w = r.take(10)?;
            let word = |i: usize| u16::from_le_bytes([w[2 * i], w[2 * i + 1]]);
            let depth = u16::try_from(r.varint()?).map_err(|_| Malformed)?;
            // Every code the encoder writes: no octahedral coordinate of
            // −128 (it writes −127…127), a finite flux.
            let direction = |code: u16| code.to_le_bytes().iter().all(|&b| b != 0x80);
            let (wi, normal) = (word(3), word(4));
            let photon = Photon::from_bits(position, ([word(0), word(1), word(2)], wi, normal, depth));
            if !(direction(wi) && direction(normal) && photon.flux().is_finite()) {
                return Err(Malformed);
            }
            Ok(photon)
        })
        .collect()
}

fn classes(r: &mut Reader, photons: usize) -> Result<Vec<bool>, Malformed> {
    let n = usize::try_from(r.u64()?).map_err(|_| Malformed)?;
    if n != 0 && n != photons {
        return Err(Malformed);
    }
    let bytes = r.take(n.div_ceil(8))?;
    Ok((0..n).map(|i| (bytes[i / 8] >> (i % 8)) & 1 == 1).collect())
}

/// The high-energy photons' places [`put_high_places`] wrote, checked
/// against the global map's classes.
fn high_places(r: &mut Reader, is_high: &[bool]) -> Result<Vec<u32>, Malformed> {
    let n = r.count(1)?;
    if is_high.iter().filter(|&&h| h).count() != n {
        return Err(Malformed);
    }
    let mut previous = 0i64;
    (0..n)
        .map(|_| {
            let place = previous.checked_add(unzigzag(r.varint()?)).ok_or(Malformed)?;
            previous = place;
            let place = u32::try_from(place).map_err(|_| Malformed)?;
            match is_high.get(place as usize) {
                Some(true) => Ok(place),
                _ => Err(Malformed),
            }
        })
        .collect()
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
        let every = usize::try_from(r.u64()?).ok().filter(|&e| e >= 1).ok_or(Malformed)?;
        let map = PhotonMap::new(photons(r)?, emitted);
        let high = classes(r, map.len())?;
        Ok(PrecomputedIrradiance::build_split(map, high, every, &estimate))
    })?;
    let caustic = r.option(|r| {
        let emitted = r.u64()?;
        Ok(PhotonMap::new(photons(r)?, emitted))
    })?;
    let high = r.option(|r| {
        let grid = r.option(|r| Ok(VoxelGrid { edge: r.f32()? }))?;
        let pre = irradiance.as_ref().ok_or(Malformed)?;
        let is_high = pre.high_classes().to_vec();
        let high = high_places(r, &is_high)?;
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
        Ok(HighPass::new(split))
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
        let photon = |i: u32, p: Vec3| Photon::new(p, Vec3::Y, Vec3::new(1e-3, 2e-3, 0.5e-3), Vec3::Y, (i % 3) as u16);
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
        let split = split_photons(&photons, photons.len(), 1.0, &settings);
        assert!(!split.voxels.is_empty());
        let global = PhotonMap::new(photons.clone(), 3000);
        let irradiance = PrecomputedIrradiance::build_split(global, split.is_high.clone(), 2, &estimate);
        let pass = PhotonPass {
            irradiance: Some(irradiance),
            caustic: Some(PhotonMap::new(photons[..500].to_vec(), 900)),
            estimate,
            high: Some(HighPass::new(split)),
        };
        Pass1 {
            pass,
            plan: vec![PlanItem {
                part: PlanPart::GlobalMap,
                built: true,
                reason: "3000 photons".into(),
            }],
            counts: Pass1Counts {
                photons: crate::report::PhotonCounts {
                    global: crate::report::MapCounts {
                        emitted: 3000,
                        stored: 3000,
                    },
                    caustic: crate::report::MapCounts {
                        emitted: 900,
                        stored: 500,
                    },
                    k: 20,
                    max_radius: 0.5,
                    precomputed_records: 1500,
                },
                emission: None,
                split: None,
            },
            seconds: Pass1Seconds {
                photons: 0.25,
                split: 0.125,
                precompute: 0.0,
            },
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
        assert_eq!((ai.len(), ai.every()), (bi.len(), bi.every()));
        assert_eq!(bi.estimated(), 0, "a loaded pass estimates records on demand");
        // An empty scene: nothing bounds the photons' discs.
        let bvh = sl_geometry::Bvh::build(sl_geometry::TriangleMesh::default());
        let records = |p: &PrecomputedIrradiance| (0..p.len()).map(|j| p.record(j, &bvh)).collect::<Vec<_>>();
        assert_eq!(records(ai), records(bi));
        assert!(
            records(ai).iter().any(|r| r.high != Vec3::ZERO),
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
            assert_eq!(ai.lookup(x, Vec3::Y, &bvh, &mut s), bi.lookup(x, Vec3::Y, &bvh, &mut s));
            let est = &a.estimate;
            assert_eq!(
                ac.irradiance(x, Vec3::Y, est, &mut s),
                bc.irradiance(x, Vec3::Y, est, &mut s)
            );
        }
        assert_eq!(back.plan[0].part, PlanPart::GlobalMap);
        assert_eq!(back.counts, original.counts);
        assert_eq!(back.seconds, original.seconds);
        let e = read(&path, &key(&["photons.k=7"])).err().unwrap().to_string();
        assert!(e.contains("photons.k = 50, but the config has photons.k = 7"), "{e}");
    }

    /// The file holds each photon in 23 bytes (bounces below 128), and
    /// version-5 files are refused with the fix.
    #[test]
    fn photons_are_written_compactly_and_old_versions_are_refused() {
        let dir = std::env::temp_dir().join(format!("sl-photon-file-v-{}", std::process::id()));
        let path = dir.join("p.slp");
        let original = pass1();
        let size = write(&path, &key(&[]), &original).unwrap();
        let pass = &original.pass;
        let photons = pass.irradiance.as_ref().unwrap().map().len() + pass.caustic.as_ref().unwrap().len();
        assert!(size < (photons * 24) as u64, "{size} bytes for {photons} photons");
        let mut bytes = std::fs::read(&path).unwrap();
        bytes[8..12].copy_from_slice(&5u32.to_le_bytes());
        std::fs::write(&path, &bytes).unwrap();
        let e = read(&path, &key(&[])).err().unwrap().to_string();
        assert!(
            e.contains("photon file format version 5, but this secondlight reads version 6")
                && e.contains("Re-create it"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn zigzag_steps_round_trip() {
        for v in [
            0i64,
            1,
            -1,
            2,
            -2,
            i32::MAX as i64,
            -(u32::MAX as i64),
            i64::MAX,
            i64::MIN,
        ] {
            assert_eq!(unzigzag(zigzag(v)), v);
        }
        assert_eq!([0, -1, 1, -2].map(zigzag), [0, 1, 2, 3]);
    }
}
