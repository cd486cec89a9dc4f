//! Regression renders (`cargo xtask regress`, and a quick subset in the
//! tests): every config under `configs/regress/` is rendered (they are
//! small) and compared with its committed reference
//! `tests/references/regress/<name>.exr`, a path-traced image written by
//! [`crate::reference`]. Beside each reference, `<name>.json` holds its
//! provenance and the case's `threshold`: a case fails when its relMSE
//! exceeds it. `--bless` re-renders the references and sets each
//! threshold to [`THRESHOLD_FACTOR`] × the relMSE the case has against its
//! new reference, so the noise of a re-seeded render passes while a bias
//! of that size (a 10 % brighter image, a lost light path) fails.
//!
//! The Markdown report shows every case's table row and its images side by
//! side: ours, the reference, and the false-colour difference
//! ([`crate::compare::difference_image`]).

use crate::MeasureError;
use crate::compare::write_difference_png;
use crate::reference::{render_reference, write_reference};
use sl_render::RenderError;
use sl_render::config::LoadedConfig;
use sl_render::display::{Preview, auto_exposure};
use sl_render::film::Film;
use sl_render::metrics::{ImageError, image_error};
use sl_render::output::{read_exr, write_atomically, write_png};
use sl_render::pipeline::render;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A blessed threshold is this many times the relMSE at blessing.
pub const THRESHOLD_FACTOR: f64 = 1.5;

/// One config of `configs/regress/`.
#[derive(Clone, Debug)]
pub struct RegressCase {
    /// The config's file stem.
    pub name: String,
    /// The config.
    pub config: PathBuf,
    /// Its reference EXR; the threshold is in the `.json` beside it.
    pub reference: PathBuf,
}

impl RegressCase {
    /// The reference's sidecar (provenance and threshold).
    pub fn sidecar(&self) -> PathBuf {
        self.reference.with_extension("json")
    }
}

/// The cases of the workspace at `root`, sorted by name.
pub fn cases(root: &Path) -> Result<Vec<RegressCase>, RenderError> {
    let dir = root.join("configs/regress");
    let entries =
        std::fs::read_dir(&dir).map_err(|e| RenderError::io(&dir, "cannot list the regression configs", e))?;
    let mut cases: Vec<RegressCase> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|config| {
            let name = config.file_stem().unwrap_or_default().to_string_lossy().into_owned();
            let reference = root.join("tests/references/regress").join(format!("{name}.exr"));
            RegressCase {
                name,
                config,
                reference,
            }
        })
        .collect();
    cases.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(cases)
}

/// A case's render compared with its reference.
pub struct CaseResult {
    /// The case.
    pub case: RegressCase,
    /// Our image.
    pub film: Film,
    /// The reference image.
    pub reference: Film,
    /// Our error against the reference.
    pub error: ImageError,
    /// The threshold on relMSE.
    pub threshold: f64,
    /// Render wall seconds.
    pub seconds: f64,
    /// The config's preview settings (view, exposure).
    pub preview: Preview,
}

impl CaseResult {
    /// Whether relMSE is within the threshold.
    pub fn passed(&self) -> bool {
        self.error.relmse <= self.threshold
    }
}

/// A case rendered (outputs off): image, seconds, preview settings.
pub struct CaseRender {
    /// The image.
    pub film: Film,
    /// Wall seconds.
    pub seconds: f64,
    /// The config's preview settings.
    pub preview: Preview,
}

/// Renders a case.
pub fn render_case(case: &RegressCase) -> Result<CaseRender, RenderError> {
    let loaded = LoadedConfig::load(&case.config, &[])?.without_outputs();
    let out = render(&loaded, None)?;
    Ok(CaseRender {
        film: out.film,
        seconds: out.report.seconds.total,
        preview: loaded.config.output.preview(),
    })
}

/// The committed threshold of a case.
pub fn threshold(case: &RegressCase) -> Result<f64, MeasureError> {
    let p = case.sidecar();
    let text = std::fs::read_to_string(&p).map_err(|e| {
        MeasureError::file(
            &p,
            format!("cannot read the reference's threshold: {e}. Run `cargo xtask regress --bless` to write it."),
        )
    })?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| MeasureError::file(&p, format!("not valid JSON: {e}")))?;
    v["threshold"]
        .as_f64()
        .filter(|t| t.is_finite() && *t >= 0.0)
        .ok_or_else(|| MeasureError::file(&p, "needs a number `threshold` ≥ 0 (relMSE)".into()))
}

/// Compares a render of `case` with its committed reference and threshold.
pub fn check(case: &RegressCase, rendered: CaseRender) -> Result<CaseResult, MeasureError> {
    let reference = read_exr(&case.reference).map_err(MeasureError::Unblessed)?;
    if (reference.width, reference.height) != (rendered.film.width, rendered.film.height) {
        return Err(MeasureError::file(
            &case.reference,
            format!(
                "the reference is {}×{} but {} renders {}×{}. Run `cargo xtask regress --bless`.",
                reference.width,
                reference.height,
                case.config.display(),
                rendered.film.width,
                rendered.film.height
            ),
        ));
    }
    Ok(CaseResult {
        error: image_error(&rendered.film, &reference),
        threshold: threshold(case)?,
        case: case.clone(),
        film: rendered.film,
        reference,
        seconds: rendered.seconds,
        preview: rendered.preview,
    })
}

/// Renders and checks a case.
pub fn run_case(case: &RegressCase) -> Result<CaseResult, MeasureError> {
    check(case, render_case(case)?)
}

/// Re-renders a case's reference (path-traced at `spp`, at the case's
/// size) and sets its threshold from the case's render.
pub fn bless_case(case: &RegressCase, spp: u32) -> Result<CaseResult, MeasureError> {
    let mut reference = render_reference(&case.config, &[], spp)?;
    let rendered = render_case(case)?;
    let error = image_error(&rendered.film, &reference.film);
    let threshold = (THRESHOLD_FACTOR * error.relmse).max(1e-6);
    reference.provenance["threshold"] = serde_json::json!(threshold);
    reference.provenance["relmse_at_bless"] = serde_json::json!(error.relmse);
    reference.provenance["threshold_rule"] = serde_json::json!(format!(
        "{THRESHOLD_FACTOR} × relmse_at_bless (crates/sl-measure/src/regress.rs)"
    ));
    write_reference(&reference, &case.reference)?;
    check(case, rendered)
}

/// Writes `report.md` with the table and, per case, `<name>-ours.png`,
/// `<name>-reference.png` and `<name>-difference.png` into `dir`; returns
/// the report's path.
pub fn write_report(results: &[CaseResult], dir: &Path) -> Result<PathBuf, RenderError> {
    let mut md = String::from(
        "# Regression renders\n\nEach config of `configs/regress/` against its path-traced reference \
         `tests/references/regress/<name>.exr`; a case fails when relMSE exceeds the threshold stored beside \
         the reference. Difference: red where ours is brighter, blue where darker (full colour at 100 %).\n\n\
         | case | relMSE | threshold | relMSE / threshold | SSIM | seconds | result |\n|---|---|---|---|---|---|---|\n",
    );
    for r in results {
        let _ = writeln!(
            md,
            "| {} | {:.3e} | {:.3e} | {:.2} | {:.4} | {:.2} | {} |",
            r.case.name,
            r.error.relmse,
            r.threshold,
            r.error.relmse / r.threshold.max(1e-300),
            r.error.ssim,
            r.seconds,
            if r.passed() { "pass" } else { "**FAIL**" }
        );
    }
    md += "\n| case | ours | reference | difference |\n|---|---|---|---|\n";
    for r in results {
        let n = &r.case.name;
        // One exposure for both (the reference's when the config gives
        // none), so the two previews compare.
        let preview = Preview {
            exposure: Some(r.preview.exposure.unwrap_or_else(|| auto_exposure(&r.reference))),
            ..r.preview
        };
        write_png(&dir.join(format!("{n}-ours.png")), &r.film, &preview)?;
        write_png(&dir.join(format!("{n}-reference.png")), &r.reference, &preview)?;
        write_difference_png(&dir.join(format!("{n}-difference.png")), &r.film, &r.reference)?;
        let _ = writeln!(
            md,
            "| {n} | ![]({n}-ours.png) | ![]({n}-reference.png) | ![]({n}-difference.png) |"
        );
    }
    let path = dir.join("report.md");
    write_atomically(&path, |tmp| {
        std::fs::write(tmp, &md).map_err(|e| RenderError::io(&path, "cannot write", e))
    })?;
    Ok(path)
}
