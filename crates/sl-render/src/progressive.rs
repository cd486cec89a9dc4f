//! Progressive rendering for time limits: passes of `image.spp` samples per
//! pixel until a time budget (`render --time S`, `[image] time`) or a pass
//! count (`--passes N`), with checkpoints (`--checkpoint FILE`, written at
//! most every few seconds, at the end and on SIGTERM/Ctrl-C) and resume
//! (`--resume FILE`).
//!
//! Determinism: pass `k` draws pixel `i`'s samples from the stream keyed by
//! `(seed, PURPOSE_PASS, k·2³² + i)`, and each pixel's f64 sum adds the
//! passes in order, so a render stopped after `m` passes and resumed to `n`
//! equals an uninterrupted render of `n` passes bit for bit, at any thread
//! count. (A progressive image differs from the one-shot render's, whose
//! streams are keyed by pixel alone, like any other seed would.)
//!
//! A checkpoint (little-endian): `SLCHECKP` · version (u32) · key length
//! (u32) · key (the render's identity, rows and spp: a checkpoint resumes
//! only the render it came from) · passes (u32) · non-finite samples (u64)
//! · width, rows (u32 each) · the f64 RGB sums · xxh3-64 checksum. It is
//! written to a temporary and renamed, so a kill mid-write keeps the last
//! good one.

use crate::error::{Partial, RenderError};
use crate::film::{Film, MergeStats, SampleSums, sample_rows};
use crate::output::write_atomically;
use glam::{DVec3, Vec2, Vec3};
use sl_geometry::sampling::RandomStream;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Random-stream purpose of progressive passes' camera samples.
pub const PURPOSE_PASS: u64 = 4;
const MAGIC: &[u8; 8] = b"SLCHECKP";
/// The checkpoint format version this build writes and reads.
pub const VERSION: u32 = 1;
/// At most one checkpoint write per this interval.
const EVERY: Duration = Duration::from_secs(5);

/// How a progressive render runs and stops.
#[derive(Clone, Debug, Default)]
pub struct Progressive {
    /// Stop before a pass that would end after this many seconds from
    /// the render's start (at least one pass is rendered).
    pub time: Option<f64>,
    /// Stop after this many passes in all (counting resumed ones).
    pub passes: Option<u32>,
    /// Save the accumulated film here (atomically).
    pub checkpoint: Option<PathBuf>,
    /// Continue from this checkpoint.
    pub resume: Option<PathBuf>,
}

impl Progressive {
    /// Whether any setting asks for a progressive render.
    pub fn requested(&self) -> bool {
        self.time.is_some() || self.passes.is_some() || self.checkpoint.is_some() || self.resume.is_some()
    }

    /// A job's settings: `job`'s, with `[image] time` as the budget when
    /// they name no stop; `None` when neither asks for passes.
    pub fn of_job(job: Option<&Progressive>, config_time: Option<f64>) -> Option<Progressive> {
        let mut p = job.cloned().unwrap_or_default();
        if p.time.is_none() && p.passes.is_none() {
            p.time = config_time;
        }
        p.requested().then_some(p)
    }

    /// Checks the settings: `Err` names the flag and the fix.
    pub fn check(&self) -> Result<(), RenderError> {
        if let Some(t) = self.time
            && !(t.is_finite() && t > 0.0)
        {
            return Err(RenderError::flag(format!(
                "--time {t}: give a time budget in seconds > 0"
            )));
        }
        if self.passes == Some(0) {
            return Err(RenderError::flag("--passes 0: give at least 1 pass".into()));
        }
        if self.time.is_none() && self.passes.is_none() && (self.checkpoint.is_some() || self.resume.is_some()) {
            return Err(RenderError::flag(
                "--checkpoint/--resume: say when to stop with --time SECONDS or --passes N".into(),
            ));
        }
        Ok(())
    }
}

/// The accumulated state of a progressive render.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// What it belongs to: render identity, rows, spp.
    pub key: String,
    /// Passes accumulated.
    pub passes: u32,
    /// Non-finite samples dropped so far.
    pub nonfinite: u64,
    /// Per-pixel sums over all passes.
    pub sums: SampleSums,
}

/// What a progressive render produced.
pub struct ProgressiveOutcome<S> {
    /// The image: sums / (passes · spp).
    pub film: Film,
    /// Statistics of the passes this process rendered.
    pub stats: S,
    /// Non-finite samples over all passes.
    pub nonfinite: u64,
    /// Passes in all, and how many came from the checkpoint.
    pub passes: (u32, u32),
}

/// The image region, sampling and clock of a progressive render.
pub struct PassSetup {
    /// Image width and height.
    pub size: (u32, u32),
    /// Pixel rows rendered (a tile's band or the whole image).
    pub rows: std::ops::Range<u32>,
    /// Samples per pixel per pass.
    pub spp: u32,
    /// The render's seed and sampler.
    pub streams: crate::film::PixelStreams,
    /// The render's identity ([`crate::tiles::render_identity`]).
    pub identity: String,
    /// When the render started (the time budget counts from here).
    pub started: Instant,
    /// The progress stage's name (the job's label).
    pub label: String,
}

impl PassSetup {
    fn key(&self) -> String {
        format!(
            "{} rows {}..{} of {}x{} spp {}",
            self.identity, self.rows.start, self.rows.end, self.size.0, self.size.1, self.spp
        )
    }
}

/// Renders passes of `sample` as `settings` say; see the module doc.
pub fn render<S, F>(settings: &Progressive, setup: &PassSetup, sample: F) -> Result<ProgressiveOutcome<S>, RenderError>
where
    S: Default + Send + MergeStats,
    F: Fn(Vec2, &mut RandomStream, &mut S) -> Vec3 + Sync,
{
    settings.check()?;
    let (w, h) = setup.size;
    let band = setup.rows.end - setup.rows.start;
    let mut state = match &settings.resume {
        Some(file) => Checkpoint::read(file, &setup.key())?,
        None => Checkpoint {
            key: setup.key(),
            passes: 0,
            nonfinite: 0,
            sums: SampleSums {
                width: w,
                height: band,
                pixels: vec![DVec3::ZERO; w as usize * band as usize],
            },
        },
    };
    let resumed = state.passes;
    let mut stats = S::default();
    let mut last_save = Instant::now();
    let mut pass_seconds = 0.0;
    // A pass count is known ahead; a time budget's is not (0: open-ended).
    let ahead = settings.passes.map_or(0, |n| n.saturating_sub(resumed));
    let progress = crate::progress::stage(&setup.label, "passes", ahead as u64);
    loop {
        if settings.passes.is_some_and(|n| state.passes >= n) {
            break;
        }
        let elapsed = setup.started.elapsed().as_secs_f64();
        if state.passes > 0 && settings.time.is_some_and(|t| elapsed + pass_seconds > t) {
            break;
        }
        let t = Instant::now();
        let k = state.passes as u64;
        // A Sobol pixel goes on with the samples after the last pass's.
        let first = (k as u32).wrapping_mul(setup.spp);
        let stream = |i: u64| {
            setup
                .streams
                .stream(PURPOSE_PASS, (i, (k << 32) | i), (first, setup.spp))
        };
        let (sums, s, nonfinite) = sample_rows(w, h, setup.rows.clone(), setup.spp, stream, &sample, &|| {});
        if crate::interrupt::requested() {
            progress.finish();
            // The pass is incomplete: keep what the finished passes hold.
            return Err(interrupted(settings, &state));
        }
        progress.advance();
        state.sums.add(&sums);
        state.passes += 1;
        state.nonfinite += nonfinite;
        stats.merge(s);
        pass_seconds = t.elapsed().as_secs_f64();
        if let Some(file) = &settings.checkpoint
            && last_save.elapsed() >= EVERY
        {
            state.write(file)?;
            last_save = Instant::now();
        }
    }
    progress.finish();
    if let Some(file) = &settings.checkpoint {
        state.write(file)?;
    }
    let n = (state.passes as f64) * setup.spp as f64;
    Ok(ProgressiveOutcome {
        film: state.sums.beauty::<Vec3>(n),
        stats,
        nonfinite: state.nonfinite,
        passes: (state.passes, resumed),
    })
}

/// The error of an interrupted progressive render, after saving its
/// checkpoint when one was asked for.
fn interrupted(settings: &Progressive, state: &Checkpoint) -> RenderError {
    let partial = match &settings.checkpoint {
        None => Partial::PassesLost,
        Some(file) => match state.write(file) {
            Ok(()) => Partial::Checkpoint {
                passes: state.passes,
                file: file.clone(),
            },
            Err(e) => Partial::CheckpointFailed(Box::new(e)),
        },
    };
    RenderError::Interrupted { partial }
}

impl Checkpoint {
    /// Writes the checkpoint atomically.
    pub fn write(&self, path: &Path) -> Result<(), RenderError> {
        let mut b = Vec::with_capacity(self.sums.pixels.len() * 24 + self.key.len() + 64);
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&VERSION.to_le_bytes());
        b.extend_from_slice(&(self.key.len() as u32).to_le_bytes());
        b.extend_from_slice(self.key.as_bytes());
        b.extend_from_slice(&self.passes.to_le_bytes());
        b.extend_from_slice(&self.nonfinite.to_le_bytes());
        b.extend_from_slice(&self.sums.width.to_le_bytes());
        b.extend_from_slice(&self.sums.height.to_le_bytes());
        for p in &self.sums.pixels {
            for c in p.to_array() {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
        let checksum = xxhash_rust::xxh3::xxh3_64(&b);
        b.extend_from_slice(&checksum.to_le_bytes());
        write_atomically(path, |tmp| {
            std::fs::write(tmp, &b).map_err(|e| RenderError::io(path, "cannot write the checkpoint", e))
        })
    }

    /// Reads a checkpoint and checks that it belongs to the render `key`.
    pub fn read(path: &Path, key: &str) -> Result<Self, RenderError> {
        let bad = |why: &str| RenderError::file(path, why.to_owned());
        let b = std::fs::read(path).map_err(|e| bad(&format!("cannot read the checkpoint ({e}); check --resume")))?;
        let corrupt = || bad("not a complete secondlight checkpoint (truncated or damaged); render without --resume");
        if b.len() < 8 + 4 + 4 + 8 || &b[..8] != MAGIC {
            return Err(bad("not a secondlight checkpoint (written by render --checkpoint)"));
        }
        let (body, sum) = b.split_at(b.len() - 8);
        if xxhash_rust::xxh3::xxh3_64(body).to_le_bytes() != sum {
            return Err(corrupt());
        }
        let mut r = Reader(body, 8);
        let version = r.u32().ok_or_else(corrupt)?;
        if version != VERSION {
            return Err(bad(&format!(
                "checkpoint format version {version}, this build reads {VERSION}; render without --resume"
            )));
        }
        let len = r.u32().ok_or_else(corrupt)? as usize;
        let file_key = String::from_utf8(r.take(len).ok_or_else(corrupt)?.to_vec()).map_err(|_| corrupt())?;
        if file_key != key {
            return Err(bad(&format!(
                "the checkpoint is of another render ({file_key}; this one is {key}): the config, seed, scene, \
                 image size, spp, tile or program version differ. Resume with the command that wrote it, or \
                 render without --resume"
            )));
        }
        let passes = r.u32().ok_or_else(corrupt)?;
        let nonfinite = r.u64().ok_or_else(corrupt)?;
        let (width, height) = (r.u32().ok_or_else(corrupt)?, r.u32().ok_or_else(corrupt)?);
        let n = width as usize * height as usize;
        let raw = r.take(n * 24).ok_or_else(corrupt)?;
        let f = |i: usize| f64::from_le_bytes(raw[i * 8..i * 8 + 8].try_into().unwrap_or_default());
        let pixels = (0..n)
            .map(|i| DVec3::new(f(3 * i), f(3 * i + 1), f(3 * i + 2)))
            .collect();
        Ok(Self {
            key: file_key,
            passes,
            nonfinite,
            sums: SampleSums { width, height, pixels },
        })
    }
}

struct Reader<'a>(&'a [u8], usize);

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let s = self.0.get(self.1..self.1.checked_add(n)?)?;
        self.1 += n;
        Some(s)
    }
    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::film::tests::Count;

    fn setup() -> PassSetup {
        PassSetup {
            size: (19, 21),
            rows: 0..21,
            spp: 2,
            streams: crate::film::PixelStreams {
                seed: 5,
                sampler: crate::film::Sampler::Sobol,
            },
            identity: "r".into(),
            started: Instant::now(),
            label: "render".into(),
        }
    }

    fn sample(p: Vec2, rng: &mut RandomStream, c: &mut Count) -> Vec3 {
        c.0 += 1;
        Vec3::new(p.x, rng.uniform(), rng.uniform() * 0.1)
    }

    #[test]
    fn stopped_and_resumed_equals_uninterrupted() {
        let dir = std::env::temp_dir().join(format!("sl-progressive-{}", std::process::id()));
        let ck = dir.join("c.slck");
        let run = |passes, checkpoint: Option<&Path>, resume: Option<&Path>| {
            let p = Progressive {
                passes: Some(passes),
                checkpoint: checkpoint.map(Path::to_path_buf),
                resume: resume.map(Path::to_path_buf),
                ..Default::default()
            };
            render::<Count, _>(&p, &setup(), sample).unwrap()
        };
        let whole = run(5, None, None);
        assert_eq!(whole.stats.0, 19 * 21 * 2 * 5);
        run(2, Some(&ck), None);
        let resumed = run(5, None, Some(&ck));
        assert_eq!(resumed.passes, (5, 2));
        assert_eq!(resumed.film, whole.film);
        let e = Checkpoint::read(&ck, "other").unwrap_err().to_string();
        assert!(e.contains("another render"), "{e}");
        let mut bytes = std::fs::read(&ck).unwrap();
        bytes[40] ^= 1;
        std::fs::write(&ck, &bytes).unwrap();
        assert!(
            Checkpoint::read(&ck, &setup().key())
                .unwrap_err()
                .to_string()
                .contains("truncated or damaged")
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
