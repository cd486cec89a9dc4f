//! Tiles for a render farm: `render --tile I/N` renders one band of the
//! image, writes it as a tile EXR that says where it belongs and which
//! render it is part of, and `assemble` checks a set of tiles for
//! completeness and consistency and merges them into the full image.
//!
//! The partition: the image's rows of 16-pixel film tiles (`film::TILE`),
//! `T = ⌈height / 16⌉` of them, are split into `N` contiguous bands; tile `I`
//! (0-based, `0 ≤ I < N ≤ T`) holds tile rows `⌊I·T/N⌋ .. ⌊(I+1)·T/N⌋`,
//! i.e. pixel rows `16·⌊I·T/N⌋ .. min(16·⌊(I+1)·T/N⌋, height)`, all columns.
//! Every pixel's random stream is keyed by its index in the whole image, so
//! a band's pixels are those of the full render bit for bit.
//!
//! A tile EXR is an ordinary OpenEXR whose display window is the full
//! image and whose data window is the band, with two header attributes:
//! `secondlightTile` = `"I/N"` and `secondlightRender` = a digest of
//! everything that decides the image (the config less output paths and
//! threads, the scene's digest, the program version).

use crate::config::{Config, GatherConfig, ImageConfig, IntegratorConfig, IrradianceCacheConfig};
use crate::error::RenderError;
use crate::film::{Film, TILE};
use crate::output::{write_exr, write_exr_with};
use exr::meta::attribute::{AttributeValue, IntegerBounds, Text};
use exr::prelude::Vec2;
use std::ops::Range;
use std::path::{Path, PathBuf};

const TILE_ATTRIBUTE: &str = "secondlightTile";
const RENDER_ATTRIBUTE: &str = "secondlightRender";

/// Tile `index` of `count` (0-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tile {
    /// Which tile, `0..count`.
    pub index: u32,
    /// How many tiles the image is split into.
    pub count: u32,
}

impl Tile {
    /// Parses `I/N` (`--tile 0/4`).
    pub fn parse(text: &str) -> Result<Self, RenderError> {
        let bad = || {
            RenderError::flag(format!(
                "--tile {text}: expected I/N with 0 ≤ I < N, e.g. --tile 0/4 for the first of 4 tiles"
            ))
        };
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse::<u32>().map_err(|_| bad())?,
            n.trim().parse::<u32>().map_err(|_| bad())?,
        );
        if index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// The pixel rows of this tile in an image `height` pixels high.
    pub fn rows(&self, height: u32) -> Result<Range<u32>, RenderError> {
        let t = height.div_ceil(TILE) as u64;
        if self.count as u64 > t {
            return Err(RenderError::invalid(format!(
                "--tile {}/{}: an image {height} pixels high has only {t} rows of {TILE}-pixel tiles; \
                 split it into at most {t} tiles",
                self.index, self.count
            )));
        }
        let row = |i: u32| ((i as u64 * t / self.count as u64) as u32 * TILE).min(height);
        Ok(row(self.index)..row(self.index + 1))
    }

    /// Checks that `cfg` can be rendered as this tile.
    pub fn check(&self, cfg: &Config) -> Result<(), RenderError> {
        self.rows(cfg.image.height)?;
        if cfg.output.exr.is_none() {
            return Err(RenderError::invalid(format!(
                "--tile {}/{}: the config sets no output.exr; a tile is written beside it as NAME.tile-I-of-N.exr \
                 (set it with --set output.exr=…)",
                self.index, self.count
            )));
        }
        if !cfg.output.aovs.is_empty() || !cfg.output.passes.is_empty() || cfg.output.half {
            return Err(RenderError::invalid(format!(
                "--tile {}/{}: output.aovs, output.passes and output.half are written for whole frames only \
                 (assemble merges R, G, B float32 tiles); render the AOVs in one process, or remove them with \
                 --set output.aovs=[] --set output.passes=[] --set output.half=false",
                self.index, self.count
            )));
        }
        Ok(())
    }

    /// Where this tile's version of output `path` goes:
    /// `out/a.exr` → `out/a.tile-I-of-N.exr`.
    pub fn path(&self, path: &Path) -> PathBuf {
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let ext = path
            .extension()
            .map(|e| format!(".{}", e.to_string_lossy()))
            .unwrap_or_default();
        path.with_file_name(format!("{stem}.tile-{}-of-{}{ext}", self.index, self.count))
    }
}

/// A digest of everything that decides a render's pixels: the config less
/// what does not (the scene's path, threads, outputs, `photons.load`, the
/// debug image, the reference), the scene's content digest and the program
/// version. Tiles of one image agree on it; tiles of different renders do
/// not. Every config field is named (no `..`): a new one does not compile
/// until it is declared part of the pixels or not.
pub fn render_identity(cfg: &Config, scene_digest: u64) -> String {
    let Config {
        scene: _,
        seed,
        threads: _,
        image,
        output: _,
        integrator,
        // These three through the pass-1 key, which names their every field.
        photons: _,
        split: _,
        environment: _,
        gather,
        irradiance_cache,
        reference: _,
    } = cfg;
    let pass1 = crate::stages::Pass1Key::of(cfg, scene_digest).text();
    let ImageConfig {
        width,
        height,
        spp,
        time,
        sampler,
    } = image;
    let IntegratorConfig {
        method,
        max_depth: _, // in the pass-1 key
    } = integrator;
    let GatherConfig {
        mode,
        stratified,
        explicit,
        selection,
        target,
        secondary_within,
    } = gather;
    // `load` stays in, as before: a tile that read its cache and one that
    // built it do not assemble together.
    let IrradianceCacheConfig {
        accuracy,
        min_spacing,
        max_spacing,
        gradients,
        stratified: record_stratified,
        explicit: record_explicit,
        load,
    } = irradiance_cache;
    let text = format!(
        "{} {pass1} seed={seed} image={width}x{height} spp={spp} time={time:?} sampler={} method={method:?} \
         gather={},{stratified},{explicit},{},{},{secondary_within:?} cache={accuracy:?},{min_spacing:?},{max_spacing:?},{gradients},\
         {record_stratified},{record_explicit},{load:?}",
        env!("CARGO_PKG_VERSION"),
        sampler.name(),
        mode.name(),
        selection.name(),
        target.name(),
    );
    format!("{:016x}", xxhash_rust::xxh3::xxh3_64(text.as_bytes()))
}

/// Writes `band` (the pixel rows from `y0` of an image `height` high) as
/// tile `tile` of the render `identity`.
pub fn write_tile_exr(
    path: &Path,
    band: &Film,
    tile: Tile,
    (height, y0): (u32, u32),
    identity: &str,
) -> Result<(), RenderError> {
    write_exr_with(path, band, |image, layer| {
        layer.layer_position = Vec2(0, y0 as i32);
        image.display_window = IntegerBounds::new((0, 0), (band.width as usize, height as usize));
        let tile = format!("{}/{}", tile.index, tile.count);
        image.other.insert(
            Text::from(TILE_ATTRIBUTE),
            AttributeValue::Text(Text::from(tile.as_str())),
        );
        image
            .other
            .insert(Text::from(RENDER_ATTRIBUTE), AttributeValue::Text(Text::from(identity)));
    })
}

/// A tile EXR read back.
struct TileImage {
    path: PathBuf,
    band: Film,
    tile: Tile,
    /// Full image size.
    size: (u32, u32),
    y0: u32,
    identity: String,
}

fn read_tile_exr(path: &Path) -> Result<TileImage, RenderError> {
    let not_a_tile = |why: &str| {
        RenderError::file(
            path,
            format!("not a secondlight tile ({why}). Give the EXRs that `secondlight render CONFIG --tile I/N` wrote."),
        )
    };
    let image =
        crate::output::read_exr_layer(path).map_err(|e| not_a_tile(&format!("cannot read it as an EXR: {e}")))?;
    // Custom attributes are written with the header; a reader may file them
    // under the image or the layer.
    let text = |name: &str| match image
        .attributes
        .other
        .get(&Text::from(name))
        .or_else(|| image.layer_data.attributes.other.get(&Text::from(name)))
    {
        Some(AttributeValue::Text(t)) => Ok(t.to_string()),
        _ => Err(not_a_tile(&format!("its header has no `{name}` attribute"))),
    };
    let tile = Tile::parse(&text(TILE_ATTRIBUTE)?).map_err(|e| not_a_tile(&e.to_string()))?;
    let identity = text(RENDER_ATTRIBUTE)?;
    let display = image.attributes.display_window;
    let pos = image.layer_data.attributes.layer_position;
    let band = image.layer_data.channel_data.pixels;
    Ok(TileImage {
        path: path.to_path_buf(),
        band,
        tile,
        size: (display.size.width() as u32, display.size.height() as u32),
        y0: pos.y().max(0) as u32,
        identity,
    })
}

/// Reads tile EXRs, checks that they are all the tiles of one render (same
/// render digest, tile count and image size; each index once; each band
/// where the partition puts it) and returns the full image.
pub fn assemble_tiles(paths: &[PathBuf]) -> Result<Film, RenderError> {
    let tiles = paths.iter().map(|p| read_tile_exr(p)).collect::<Result<Vec<_>, _>>()?;
    let Some(first) = tiles.first() else {
        return Err(RenderError::invalid(
            "assemble: no tiles given. Pass every TILE.exr of the render.",
        ));
    };
    let (w, h) = first.size;
    let mut film = Film::new(w, h);
    let mut seen: Vec<Option<&Path>> = vec![None; first.tile.count as usize];
    for t in &tiles {
        if (t.identity.as_str(), t.tile.count, t.size) != (first.identity.as_str(), first.tile.count, first.size) {
            return Err(RenderError::invalid(format!(
                "{} and {} are not tiles of the same render (render digest {} vs {}, {} vs {} tiles, {}×{} vs {}×{}): \
                 the config, seed, scene or program version differ. Re-render the odd tiles with the same config.",
                first.path.display(),
                t.path.display(),
                first.identity,
                t.identity,
                first.tile.count,
                t.tile.count,
                w,
                h,
                t.size.0,
                t.size.1
            )));
        }
        if let Some(other) = seen[t.tile.index as usize] {
            return Err(RenderError::invalid(format!(
                "{} and {} are both tile {}/{}: give each tile once",
                other.display(),
                t.path.display(),
                t.tile.index,
                t.tile.count
            )));
        }
        seen[t.tile.index as usize] = Some(&t.path);
        let rows = t.tile.rows(h)?;
        if t.y0 != rows.start || t.band.height != rows.end - rows.start || t.band.width != w {
            return Err(RenderError::file(
                &t.path,
                format!(
                    "tile {}/{} should hold rows {}..{} of a {w}×{h} image but holds {}×{} pixels from row {}: \
                     the file is damaged or was edited; re-render it",
                    t.tile.index, t.tile.count, rows.start, rows.end, t.band.width, t.band.height, t.y0
                ),
            ));
        }
        let start = (rows.start * w) as usize;
        film.pixels[start..start + t.band.pixels.len()].copy_from_slice(&t.band.pixels);
    }
    let missing: Vec<String> = (0..first.tile.count)
        .filter(|&i| seen[i as usize].is_none())
        .map(|i| format!("{i}/{}", first.tile.count))
        .collect();
    if !missing.is_empty() {
        return Err(RenderError::invalid(format!(
            "assemble: tile(s) {} missing: render them with `secondlight render CONFIG --tile I/N` and pass \
             all {} tiles",
            missing.join(", "),
            first.tile.count
        )));
    }
    Ok(film)
}

/// `secondlight assemble TILE.exr... --out FULL.exr`.
pub fn assemble(paths: &[PathBuf], out: &Path) -> Result<Film, RenderError> {
    let film = assemble_tiles(paths)?;
    write_exr(out, &film)?;
    Ok(film)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partition_covers_every_row_once() {
        for (height, count) in [(1, 1), (48, 3), (100, 4), (100, 7), (240, 15), (17, 2)] {
            let mut next = 0;
            for index in 0..count {
                let rows = Tile { index, count }.rows(height).unwrap();
                assert_eq!(rows.start, next, "{height} {count}");
                assert!(rows.start.is_multiple_of(TILE) && rows.end > rows.start);
                next = rows.end;
            }
            assert_eq!(next, height);
        }
        assert!(
            Tile { index: 0, count: 8 }
                .rows(100)
                .unwrap_err()
                .to_string()
                .contains("at most 7")
        );
    }

    #[test]
    fn tile_names_parse_and_map_to_paths() {
        assert_eq!(Tile::parse("2/4").unwrap(), Tile { index: 2, count: 4 });
        for bad in ["4/4", "x/2", "1", "-1/2"] {
            assert!(Tile::parse(bad).unwrap_err().to_string().contains("I/N"), "{bad}");
        }
        let t = Tile { index: 1, count: 3 };
        assert_eq!(t.path(Path::new("out/a.exr")), PathBuf::from("out/a.tile-1-of-3.exr"));
    }
}
