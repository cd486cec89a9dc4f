//! Irradiance-cache files: the cache of `gather.mode = "cache"` saved by
//! `secondlight cache CONFIG --out FILE` and read back by
//! `irradiance_cache.load = FILE` — so the tiles of a farm build the whole
//! image's cache once instead of once per tile.
//!
//! What is stored: the records *as computed*, before
//! [`IrradianceCache::insert`] clamped them, in insertion order, with the
//! number each placement pass added. Reading inserts them again, pass by
//! pass. Storing the final records would not do: `insert` indexes a record
//! by the radius it has when inserted, and later inserts shrink their
//! neighbours' radii (and limit gradients), so re-indexing final records
//! changes which records a lookup visits and in what order — the sums, and
//! the image, would differ in the last bits. Replayed inserts give the
//! same cache bit for bit.
//!
//! Layout: the `keyed_file` container — `SLCACHE1` · format version · the
//! key ([`CacheKey::text`]: pass 1's key, camera, image, seed, gather and
//! cache settings) · payload (records per pass, then the records) ·
//! xxh3-64 checksum. A file that does not fit the config is an error that
//! names the file, what differs and the fix.

use crate::cache_pass::CachePassStats;
use crate::error::RenderError;
use crate::keyed_file::{Kind, Malformed, Reader, put_f32, put_u64, put_vec3};
use crate::stages::{CacheKey, SharedCache};
use sl_gather::{CacheRecord, CacheSettings, IrradianceCache};
use std::path::Path;

/// The format version this build writes and reads.
/// 2: the key names the camera's fields one by one (was its `Debug` text).
/// 3: a record stores its explicit rays' part (the `indirect.high` pass).
pub const VERSION: u32 = 3;

const KIND: Kind = Kind {
    magic: b"SLCACHE1",
    version: VERSION,
    name: "irradiance cache file",
    fix: "Re-create it with `secondlight cache CONFIG --out FILE` (same config), or remove irradiance_cache.load",
};

/// Bytes of one stored record.
const RECORD_BYTES: usize = 11 * 12 + 3 * 4 + 16 * 4;

/// Writes the cache of `shared` (built under `key`) to `path`, atomically.
/// Returns the file's size in bytes.
pub fn write(path: &Path, key: &CacheKey, shared: &SharedCache) -> Result<u64, RenderError> {
    let stats = &shared.stats;
    let mut payload = Vec::with_capacity(stats.computed.len() * RECORD_BYTES + 64);
    put_u64(&mut payload, stats.records_per_pass.len() as u64);
    for &n in &stats.records_per_pass {
        put_u64(&mut payload, n as u64);
    }
    put_u64(&mut payload, stats.computed.len() as u64);
    for r in &stats.computed {
        put_record(&mut payload, r);
    }
    crate::keyed_file::write(path, &KIND, &key.text(), &payload)
}

/// Reads the cache file at `path`, accepting it only when its key equals
/// `wanted` (the config's), and rebuilds the cache under `settings`.
pub fn read(path: &Path, wanted: &CacheKey, settings: CacheSettings) -> Result<SharedCache, RenderError> {
    let checked = crate::keyed_file::read_matching(path, &KIND, wanted)?;
    let corrupt = || KIND.corrupt(path);
    let mut r = checked.payload();
    let (records_per_pass, computed) = decode(&mut r).map_err(|_| corrupt())?;
    if !r.at_end() || records_per_pass.iter().sum::<usize>() != computed.len() {
        return Err(corrupt());
    }
    let mut cache = IrradianceCache::new(settings);
    let mut rest = computed.as_slice();
    for &n in &records_per_pass {
        let (pass, later) = rest.split_at(n);
        cache.insert(pass.iter().cloned());
        rest = later;
    }
    Ok(SharedCache {
        cache,
        stats: CachePassStats {
            rays: Default::default(), // none traced by the reader
            records_per_pass,
            computed,
        },
    })
}

fn put_record(out: &mut Vec<u8>, r: &CacheRecord) {
    for v in [r.p, r.n, r.tangent, r.irradiance, r.high] {
        put_vec3(out, v);
    }
    for v in r.rotational.iter().chain(&r.translational) {
        put_vec3(out, *v);
    }
    for v in [r.harmonic_radius, r.footprint, r.radius] {
        put_f32(out, v);
    }
    for &v in &r.free {
        put_f32(out, v);
    }
}

fn record(r: &mut Reader) -> Result<CacheRecord, Malformed> {
    let (p, n, tangent, irradiance, high) = (r.vec3()?, r.vec3()?, r.vec3()?, r.vec3()?, r.vec3()?);
    let rotational = [r.vec3()?, r.vec3()?, r.vec3()?];
    let translational = [r.vec3()?, r.vec3()?, r.vec3()?];
    let (harmonic_radius, footprint, radius) = (r.f32()?, r.f32()?, r.f32()?);
    let mut free = [0.0; 16];
    for f in &mut free {
        *f = r.f32()?;
    }
    Ok(CacheRecord {
        p,
        n,
        tangent,
        irradiance,
        high,
        rotational,
        translational,
        harmonic_radius,
        footprint,
        radius,
        free,
    })
}

fn decode(r: &mut Reader) -> Result<(Vec<usize>, Vec<CacheRecord>), Malformed> {
    let passes = r.count(8)?;
    let per_pass = (0..passes)
        .map(|_| usize::try_from(r.u64()?).map_err(|_| Malformed))
        .collect::<Result<Vec<_>, _>>()?;
    let n = r.count(RECORD_BYTES)?;
    let records = (0..n).map(|_| record(r)).collect::<Result<Vec<_>, _>>()?;
    Ok((per_pass, records))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::LoadedConfig;
    use glam::Vec3;

    /// Records as the placement passes would compute them: a grid of
    /// overlapping records with varied radii and gradients.
    fn computed(n: usize) -> Vec<CacheRecord> {
        (0..n)
            .map(|i| {
                let f = i as f32;
                CacheRecord {
                    p: Vec3::new((f * 0.37) % 1.0, 0.0, (f * 0.61) % 1.0),
                    n: Vec3::Y,
                    tangent: Vec3::X,
                    irradiance: Vec3::new(1.0 + f * 0.01, 2.0, 0.5),
                    high: Vec3::new(0.5, 0.25 * f.cos().abs(), 0.0),
                    rotational: [Vec3::splat(0.1 * f.sin()); 3],
                    translational: [Vec3::new(f.cos(), 0.0, 0.3); 3],
                    harmonic_radius: 0.05 + 0.2 * ((f * 1.7).sin().abs()),
                    footprint: 0.004,
                    radius: 0.0,
                    free: [0.5 + 0.01 * f; 16],
                }
            })
            .collect()
    }

    fn key(sets: &[&str]) -> CacheKey {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let c = LoadedConfig::from_text("scene = \"s.gltf\"\n", Path::new("c.toml"), &sets).unwrap();
        CacheKey::of(
            &c.config,
            7,
            &sl_scene::Camera::look_at(Vec3::Z, Vec3::ZERO, Vec3::Y, 0.8),
        )
    }

    #[test]
    fn a_written_cache_reads_back_bit_for_bit() {
        let settings = CacheSettings::default();
        let records = computed(300);
        let per_pass = vec![20, 80, 200];
        let mut cache = IrradianceCache::new(settings);
        let mut at = 0;
        for &n in &per_pass {
            cache.insert(records[at..at + n].iter().cloned());
            at += n;
        }
        let shared = SharedCache {
            cache,
            stats: CachePassStats {
                records_per_pass: per_pass.clone(),
                computed: records,
                ..Default::default()
            },
        };
        let dir = std::env::temp_dir().join(format!("sl-cache-file-{}", std::process::id()));
        let path = dir.join("c.slc");
        let bytes = write(&path, &key(&[]), &shared).unwrap();
        assert_eq!(bytes, std::fs::metadata(&path).unwrap().len());
        let back = read(&path, &key(&[]), settings).unwrap();
        assert_eq!(back.stats.records_per_pass, per_pass);
        assert_eq!(back.cache.len(), shared.cache.len());
        for i in 0..400 {
            let x = Vec3::new((i as f32 * 0.013) % 1.0, 0.0, (i as f32 * 0.029) % 1.0);
            let (a, b) = (shared.cache.lookup(x, Vec3::Y), back.cache.lookup(x, Vec3::Y));
            assert_eq!(
                a.map(|v| v.to_array().map(f32::to_bits)),
                b.map(|v| v.to_array().map(f32::to_bits))
            );
        }
        // Every setting the records depend on is in the key.
        for (set, name) in [
            ("irradiance_cache.accuracy=0.3", "irradiance_cache.accuracy"),
            ("gather.stratified=7", "gather.stratified"),
            // Another width is another aspect: the importance Eavg's pass 1
            // (in the key first) looks through the camera.
            ("image.width=64", "split.eavg_aspect"),
            ("seed=9", "photons.seed"),
            ("photons.global=7", "photons.global"),
        ] {
            let e = read(&path, &key(&[set]), settings).err().unwrap().to_string();
            assert!(e.contains(&format!("made with {name} = ")), "{set}: {e}");
            assert!(e.contains("secondlight cache CONFIG --out FILE"), "{e}");
        }
        // Not in the key: where the outputs go, and the load path itself.
        assert_eq!(key(&["output.exr=x.exr", "threads=1"]), key(&[]));
        std::fs::remove_dir_all(&dir).ok();
    }
}
