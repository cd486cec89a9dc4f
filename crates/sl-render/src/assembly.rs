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
use crate::tiles::assemble_tiles;
use serde_json::{Value, json};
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

/// Counts that are work done by each tile process, summed over tiles
/// (paths into `counts`); every other count is pass 1's or the cache's,
/// the same in every tile.
const SUMMED_COUNTS: &[&[&str]] = &[
    &["rays"],
    &["nonfinite_samples"],
    &["records_estimated"],
    &["irradiance_cache", "lookups"],
    &["irradiance_cache", "fallbacks"],
];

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

fn read_report(tile: &Path) -> Result<Value, RenderError> {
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
    let report: Value = serde_json::from_str(&text)
        .map_err(|e| RenderError::file(&path, format!("not a JSON report ({e}); render the tile again")))?;
    if !report["tile"].is_object() {
        return Err(RenderError::file(
            &path,
            "not a tile's report (it has no `tile` entry); give the EXRs of `render --tile I/N`".into(),
        ));
    }
    Ok(report)
}

/// One report for the frame from the reports of `tiles` (their EXRs'
/// paths; `assemble_tiles` has checked that they form one render).
pub fn merge_reports(tiles: &[PathBuf]) -> Result<Value, RenderError> {
    let mut reports = tiles.iter().map(|t| read_report(t)).collect::<Result<Vec<_>, _>>()?;
    reports.sort_by_key(|r| r["tile"]["index"].as_u64());
    let first = reports[0].clone();
    let mut seconds = serde_json::Map::new();
    let mut counts = first["counts"].clone();
    for path in SUMMED_COUNTS {
        if let Some(slot) = pointer_mut(&mut counts, path) {
            *slot = Value::Null;
        }
    }
    for r in &reports {
        for (stage, s) in r["seconds"].as_object().into_iter().flatten() {
            let sum = seconds.get(stage).and_then(Value::as_f64).unwrap_or(0.0) + s.as_f64().unwrap_or(0.0);
            seconds.insert(stage.clone(), json!(sum));
        }
        for path in SUMMED_COUNTS {
            if let (Some(slot), Some(v)) = (pointer_mut(&mut counts, path), pointer(&r["counts"], path)) {
                add_into(slot, v);
            }
        }
    }
    if let Some(ic) = counts.get_mut("irradiance_cache").and_then(Value::as_object_mut) {
        // A per-pixel ratio of one tile is not the frame's; the sums are.
        ic.remove("gather_rays_per_pixel");
    }
    let per_tile: Vec<Value> = reports
        .iter()
        .map(|r| {
            json!({
                "index": r["tile"]["index"],
                "rows": r["tile"]["rows"],
                "threads": r["threads"],
                "seconds": r["seconds"]["total"],
            })
        })
        .collect();
    let slowest = per_tile
        .iter()
        .filter_map(|t| t["seconds"].as_f64())
        .fold(0.0, f64::max);
    let mut merged = first;
    let obj = merged
        .as_object_mut()
        .ok_or_else(|| RenderError::invalid("a tile's report is not a JSON object"))?;
    obj.remove("tile");
    obj.remove("threads");
    obj.insert("seconds".into(), Value::Object(seconds));
    obj.insert("counts".into(), counts);
    obj.insert(
        "tiles".into(),
        json!({
            "count": reports.len(),
            "seconds_slowest": slowest,
            "note": "seconds and the counts of rays, cache lookups, non-finite samples and irradiance records \
                     estimated are summed over the tiles; the other counts are pass 1's and the cache's, the same \
                     in every tile",
            "each": per_tile,
        }),
    );
    Ok(merged)
}

fn pointer<'a>(v: &'a Value, path: &[&str]) -> Option<&'a Value> {
    path.iter().try_fold(v, |v, k| v.get(k))
}

fn pointer_mut<'a>(v: &'a mut Value, path: &[&str]) -> Option<&'a mut Value> {
    path.iter().try_fold(v, |v, k| v.get_mut(k))
}

/// Adds `v` into `slot`: numbers add (integers stay integers), objects add
/// key by key; `Null` is zero.
fn add_into(slot: &mut Value, v: &Value) {
    match (slot.take(), v) {
        (Value::Null, v) => *slot = v.clone(),
        (Value::Object(mut a), Value::Object(b)) => {
            for (k, bv) in b {
                add_into(a.entry(k.clone()).or_insert(Value::Null), bv);
            }
            *slot = Value::Object(a);
        }
        (a, b) => {
            *slot = match (a.as_u64(), b.as_u64()) {
                (Some(x), Some(y)) => json!(x + y),
                _ => json!(a.as_f64().unwrap_or(0.0) + b.as_f64().unwrap_or(0.0)),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_of_work_add_and_others_stay() {
        let mut slot = Value::Null;
        add_into(&mut slot, &json!({"camera": 3, "total": 5}));
        add_into(&mut slot, &json!({"camera": 4, "total": 1.5}));
        assert_eq!(slot, json!({"camera": 7, "total": 6.5}));
    }

    #[test]
    fn a_missing_tile_report_names_the_file_and_the_fix() {
        let e = merge_reports(&[PathBuf::from("/nonexistent/f.tile-0-of-2.exr")])
            .unwrap_err()
            .to_string();
        assert!(e.contains("f.tile-0-of-2.json") && e.contains("output.report"), "{e}");
    }
}
