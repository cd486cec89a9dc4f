//! A farm frame's outputs: `secondlight assemble` merges the tile EXRs
//! (`tiles::assemble_tiles`) and writes the full EXR, optionally the PNG
//! preview and one report made of the tiles' reports — seconds summed per
//! stage, the counts of work done (rays, cache lookups, non-finite
//! samples, irradiance records estimated) summed, pass-1 counts (equal in every tile: they read one
//! photon file) kept, and one line per tile.
//!
//! Everything is read and checked before anything is written, so a refused
//! assembly leaves old outputs untouched; each output is written atomically.

use crate::error::RenderError;
use crate::film::Film;
use crate::output::{write_exr, write_json, write_png};
use crate::report::Report;
use crate::tiles::assemble_tiles;
use serde::Deserialize;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// What `assemble` writes besides checking the tiles.
#[derive(Clone, Debug, Default)]
pub struct FrameOutputs {
    /// The full EXR.
    pub exr: PathBuf,
    /// The sRGB PNG preview, with its exposure and view.
    pub png: Option<(PathBuf, crate::display::Preview)>,
    /// The merged report (needs each tile's `NAME.tile-I-of-N.json`).
    pub report: Option<PathBuf>,
}

/// `secondlight assemble TILE.exr... --out FULL.exr [--png P] [--report R]`:
/// returns the full image.
pub fn assemble_frame(tiles: &[PathBuf], out: &FrameOutputs) -> Result<Film, RenderError> {
    let film = assemble_tiles(tiles)?;
    let report = out.report.as_ref().map(|_| merge_reports(tiles)).transpose()?;
    write_exr(&out.exr, &film)?;
    if let Some((png, preview)) = &out.png {
        write_png(png, &film, preview)?;
    }
    if let (Some(path), Some(report)) = (&out.report, report) {
        write_json(path, &report)?;
    }
    Ok(film)
}

/// The report beside a tile EXR: `a.tile-0-of-3.exr` → `a.tile-0-of-3.json`.
fn report_of(tile: &Path) -> PathBuf {
    tile.with_extension("json")
}

/// The report of the tile EXR `tile`, refused unless it is a tile's.
fn read_report(tile: &Path) -> Result<Report, RenderError> {
    let path = report_of(tile);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        RenderError::file(
            &path,
            format!(
                "cannot read the tile's report ({e}); assemble --report merges the reports that tiles write \
                 beside their EXRs when output.report is set. Render the tile with --set output.report=… or \
                 assemble without --report."
            ),
        )
    })?;
    let json: Value = serde_json::from_str(&text)
        .map_err(|e| RenderError::file(&path, format!("not a JSON report ({e}); render the tile again")))?;
    if !json["tile"].is_object() {
        return Err(RenderError::file(
            &path,
            "not a tile's report (it has no `tile` entry); give the EXRs of `render --tile I/N`".into(),
        ));
    }
    Report::deserialize(json).map_err(|e| {
        RenderError::file(
            &path,
            format!("not a report this secondlight writes ({e}); render the tile again with this version"),
        )
    })
}

/// One report for the frame from the reports of `tiles` (their EXRs'
/// paths; `assemble_tiles` has checked that they form one render), merged
/// by [`Report::merge_tiles`].
pub fn merge_reports(tiles: &[PathBuf]) -> Result<Report, RenderError> {
    let reports = tiles.iter().map(|t| read_report(t)).collect::<Result<Vec<_>, _>>()?;
    Report::merge_tiles(reports).ok_or_else(|| RenderError::invalid("assemble needs at least one tile"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_tile_report_names_the_file_and_the_fix() {
        let e = merge_reports(&[PathBuf::from("/nonexistent/f.tile-0-of-2.exr")])
            .unwrap_err()
            .to_string();
        assert!(e.contains("f.tile-0-of-2.json") && e.contains("output.report"), "{e}");
    }
}
