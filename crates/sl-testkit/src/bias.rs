//! The bias table (`tests/BIAS.md`, issue 12): every scene of [`SCENES`] ×
//! every photon method × two photon budgets, measured against a committed
//! path-traced reference, and the accuracy contract of DESIGN.md each row
//! is held to.
//!
//! This module is plain data and arithmetic on pixels (no renderer), so
//! both the test suite (`tests/src/bias.rs`, which renders the rows) and
//! `cargo xtask bias` (which renders the references and writes the file)
//! use it. As with the stability suite ([`crate::stability`]): with
//! `SL_BIAS_OUT=DIR` set the tests append each row to `DIR/rows.jsonl`;
//! `cargo xtask bias` runs every row (`SL_BIAS_FULL`) and writes the
//! Markdown; the normal test command renders the [`QUICK`] rows and
//! [`check_listed`] asserts the committed file lists each with the same
//! result and figures.
//!
//! Each row is at least four independent renders (the config's `seed` and
//! `photons.seed`, then both plus one, plus two, …), so a row measures the
//! method's bias with its own noise known, as the reference's is: photon
//! noise is low-frequency (one photon map shifts a whole region), and one
//! render's mean or block cannot tell it from bias. Noisy rows take more
//! renders, in pairs, while the standard error of their mean is above a
//! quarter of the bound ([`renders_suffice`], up to [`MAX_RENDERS`]): a
//! bias is an expectation, and the test must be able to see a method off
//! by its bound. The renders form two halves, the even and the odd ones.
//!
//! The contract ([`verdict`]): the mean of the two halves' image means
//! within ±2 % of the reference at the default photon count and ±1 % at
//! 4×, and no 8×8 block whose mean is off by more than 10 % beyond
//! [`BLOCK_Z`] × the noise of the comparison in that block — the
//! reference's and the halves' own, added in quadrature. Both noises come
//! from two independent halves ([`HalvesNoise`]): pixel by pixel,
//! `((a − b)/2)²` estimates the variance of their mean, so a block's (or
//! the image's) noise is the root of their sum over its pixels over the
//! pixel count. A method too noisy to test at 10 % gets a wider block
//! bound, and the table shows its noise beside the reference's.

use crate::report::{ReportError, ReportRow, listed_or_out_of_date, markdown_table};
use crate::stability::{METHODS, MethodSpec, Outcome};
use glam::Vec3;
use serde_json::{Value, json};
use std::path::Path;

/// One scene of the table: its config (relative to the workspace root)
/// and the reference's samples per pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BiasScene {
    /// Name (the scene file's stem, `configs/bias/NAME.toml`,
    /// `tests/references/bias/NAME.exr`).
    pub name: &'static str,
    /// Samples per pixel of the path-traced reference (in two halves):
    /// enough that its image-mean noise is far below the 1 % tested.
    pub reference_spp: u32,
}

impl BiasScene {
    /// The config, relative to the workspace root.
    pub fn config(&self) -> String {
        format!("configs/bias/{}.toml", self.name)
    }

    /// The reference EXR, relative to the workspace root (its provenance
    /// and noise are in the `.json` beside it).
    pub fn reference(&self) -> String {
        format!("tests/references/bias/{}.exr", self.name)
    }
}

/// The scenes, in table order.
pub const SCENES: &[BiasScene] = &[
    BiasScene {
        name: "cornell-box",
        reference_spp: 4096,
    },
    BiasScene {
        name: "spotlight-room",
        reference_spp: 4096,
    },
    BiasScene {
        name: "sun-room",
        reference_spp: 4096,
    },
    BiasScene {
        name: "door-gap",
        reference_spp: 16384,
    },
    BiasScene {
        name: "glass-ball",
        reference_spp: 4096,
    },
    BiasScene {
        name: "narrow-spot",
        reference_spp: 32768,
    },
    BiasScene {
        name: "low-sofa",
        reference_spp: 4096,
    },
    BiasScene {
        name: "glossy-floor",
        reference_spp: 4096,
    },
    BiasScene {
        name: "sun-room-glazed",
        reference_spp: 4096,
    },
];

/// Photon budgets as multiples of the config's photon counts.
pub const BUDGETS: [u32; 2] = [1, 4];

/// The rows `cargo test` renders (scene, method, budget): cheap ones.
pub const QUICK: &[(&str, &str, u32)] = &[
    ("cornell-box", "photon traditional", 1),
    ("cornell-box", "photon split", 1),
];

/// The photon methods of the stability suite (its table without the path
/// tracer, which is the reference).
pub fn methods() -> impl Iterator<Item = &'static MethodSpec> {
    METHODS.iter().filter(|m| m.name != "path")
}

/// A method by name.
pub fn method(name: &str) -> Option<&'static MethodSpec> {
    methods().find(|m| m.name == name)
}

/// The overrides of a budget: the config's photon counts × `factor`.
pub fn budget_overrides(global: u64, caustic: u64, factor: u32) -> Vec<String> {
    let f = u64::from(factor);
    vec![
        format!("photons.global={}", global * f),
        format!("photons.caustic={}", caustic * f),
    ]
}

/// Edge of the blocks, pixels.
pub const BLOCK: u32 = 8;
/// A block fails when its mean is off by more than this …
pub const BLOCK_TOL: f64 = 0.10;
/// … plus this many times the comparison's noise in the block (the
/// reference's and the halves', in quadrature).
pub const BLOCK_Z: f64 = 3.0;
/// Blocks darker than this fraction of the reference's image mean are not
/// tested (their ratio is noise over nearly nothing).
pub const DARK_BLOCK: f64 = 0.01;

/// The image-mean tolerance at a photon budget (×1: 2 %, ×4: 1 %).
pub fn mean_tolerance(factor: u32) -> f64 {
    if factor >= 4 { 0.01 } else { 0.02 }
}

fn value(p: Vec3) -> f64 {
    (f64::from(p.x) + f64::from(p.y) + f64::from(p.z)) / 3.0
}

/// Pixel indices of each [`BLOCK`]² block, row by row (edge blocks may be
/// smaller).
fn blocks(width: u32, height: u32) -> Vec<Vec<usize>> {
    let (bw, bh) = (width.div_ceil(BLOCK), height.div_ceil(BLOCK));
    let mut out = vec![Vec::new(); (bw * bh) as usize];
    for y in 0..height {
        for x in 0..width {
            out[((y / BLOCK) * bw + x / BLOCK) as usize].push((y * width + x) as usize);
        }
    }
    out
}

/// The mean (of the channels' mean) of every block.
pub fn block_means(pixels: &[Vec3], width: u32, height: u32) -> Vec<f64> {
    blocks(width, height)
        .iter()
        .map(|b| b.iter().map(|&i| value(pixels[i])).sum::<f64>() / b.len() as f64)
        .collect()
}

/// The image mean (of the channels' mean).
pub fn image_mean(pixels: &[Vec3]) -> f64 {
    pixels.iter().map(|&p| value(p)).sum::<f64>() / pixels.len().max(1) as f64
}

/// Standard deviation of the mean of two independent halves `a`, `b` over
/// the pixels `which`, relative to that mean (0 where the mean is 0).
fn relative_noise(a: &[Vec3], b: &[Vec3], which: impl Iterator<Item = usize>) -> f64 {
    let (mut sum, mut var) = (0.0, 0.0);
    for i in which {
        let (x, y) = (value(a[i]), value(b[i]));
        sum += 0.5 * (x + y);
        var += 0.25 * (x - y) * (x - y);
    }
    if sum > 0.0 { var.sqrt() / sum } else { 0.0 }
}

/// The noise of an image that is the mean of two independent halves (a
/// reference, or a row's renders): of its image mean and of every block
/// mean, relative.
#[derive(Clone, Debug, PartialEq)]
pub struct HalvesNoise {
    /// Relative standard deviation of the image mean.
    pub mean: f64,
    /// Relative standard deviation of each block's mean, row by row.
    pub blocks: Vec<f64>,
}

impl HalvesNoise {
    /// From the halves of an image of `width × height`.
    pub fn from_halves(a: &[Vec3], b: &[Vec3], width: u32, height: u32) -> Self {
        assert_eq!(a.len(), b.len());
        Self {
            mean: relative_noise(a, b, 0..a.len()),
            blocks: blocks(width, height)
                .into_iter()
                .map(|px| relative_noise(a, b, px.into_iter()))
                .collect(),
        }
    }

    /// Its fields for the reference's sidecar.
    pub fn to_json(&self) -> Value {
        json!({
            "block_size": BLOCK,
            "mean_noise": self.mean,
            "block_noise": self.blocks,
            "noise_rule": "relative std of the mean of the two halves: sqrt(Σ ((a−b)/2)²) / Σ (a+b)/2 \
                           over the pixels (xtask/src/bias.rs)",
        })
    }

    /// Reads it back from a sidecar; `None` when a field is missing.
    pub fn from_json(v: &Value) -> Option<Self> {
        if v["block_size"].as_u64()? != u64::from(BLOCK) {
            return None;
        }
        let blocks = v["block_noise"]
            .as_array()?
            .iter()
            .map(Value::as_f64)
            .collect::<Option<Vec<_>>>()?;
        Some(Self {
            mean: v["mean_noise"].as_f64()?,
            blocks,
        })
    }
}

/// Renders a row takes at least: four independent ones (`seed` and
/// `photons.seed` as configured, then one higher each time), because photon
/// noise moves whole regions and one render cannot tell it from bias — and
/// two cannot tell their own spread: one time in five, two renders put it
/// below a quarter of its true size (the door gap's traditional ×4 row read
/// ± 0.07 % from two renders whose spread is ± 1.5 %).
pub const MIN_RENDERS: usize = 4;
/// Renders a row takes at most; more pairs are added while the image mean
/// is still noisier than a quarter of the row's bound ([`renders_suffice`]).
/// Sixty-four, not sixteen: traditional gathering of the narrow spot's
/// patch spreads its renders' means by ±2.8 % (how many of a render's
/// gather rays hit the patch: with the photon seed fixed and the camera
/// seed varied the spread is the same, with the camera seed fixed ±0.5 %),
/// and sixteen such renders leave a standard error of 0.7 %, so the 4× row
/// failed its 1 % bound by noise about one run in six. Sixty-four bring it
/// to 0.35 %; only such rows pay for them, and more renders cut photon
/// noise too, which more samples per render would not.
pub const MAX_RENDERS: usize = 64;
/// A row's mean-ratio cell lists each render's ratio up to this many
/// renders, and their range beyond.
const LISTED_RENDERS: usize = 16;

/// The standard error of the mean of `ratios` (each render's image-mean
/// ratio): their sample standard deviation over √n (0 for fewer than two).
pub fn standard_error(ratios: &[f64]) -> f64 {
    let n = ratios.len() as f64;
    if ratios.len() < 2 {
        return 0.0;
    }
    let mean = ratios.iter().sum::<f64>() / n;
    let var = ratios.iter().map(|r| (r - mean) * (r - mean)).sum::<f64>() / (n - 1.0);
    (var / n).sqrt()
}

/// Whether a row's renders so far, `ratios` (each one's image-mean ratio),
/// suffice at budget `factor`: the standard error of their mean is at
/// most a quarter of the mean bound — so a method exactly unbiased passes
/// and one off by the bound fails, each but rarely by noise — or
/// [`MAX_RENDERS`] are done. Only the renders' spread decides, never their
/// mean, so rendering more cannot steer a row towards passing.
pub fn renders_suffice(factor: u32, ratios: &[f64]) -> bool {
    ratios.len() >= MAX_RENDERS
        || (ratios.len() >= MIN_RENDERS && standard_error(ratios) <= 0.25 * mean_tolerance(factor))
}

/// The pixel-by-pixel mean of `images` (the same size, at least one).
pub fn mean_image(images: &[&[Vec3]]) -> Vec<Vec3> {
    let n = images.len() as f32;
    (0..images[0].len())
        .map(|i| images.iter().map(|im| im[i]).sum::<Vec3>() / n)
        .collect()
}

/// A row's two halves measured against the reference: each half is one
/// render, or the mean of as many renders as the other half has.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measures {
    /// The halves' mean image's mean / the reference's.
    pub mean_ratio: f64,
    /// Each half's image mean / the reference's.
    pub half_ratios: [f64; 2],
    /// The ratio of the block furthest beyond its tolerance.
    pub block_ratio: f64,
    /// That block's reference noise (relative).
    pub block_noise: f64,
    /// That block's noise of the halves' mean (relative).
    pub block_own_noise: f64,
    /// `|block_ratio − 1| − BLOCK_Z · √(block_noise² + block_own_noise²)`
    /// (the block test fails when it exceeds [`BLOCK_TOL`]).
    pub block_excess: f64,
}

/// Measures the mean of `halves` (two independent renders, or means of as many renders each, the size of
/// `reference`) against `reference`, with the reference's noise.
pub fn measure(halves: [&[Vec3]; 2], reference: &[Vec3], noise: &HalvesNoise, width: u32, height: u32) -> Measures {
    let [a, b] = halves;
    let ours = mean_image(&[a, b]);
    let own = HalvesNoise::from_halves(a, b, width, height);
    let ref_mean = image_mean(reference);
    let (o, r) = (block_means(&ours, width, height), block_means(reference, width, height));
    let mut worst = (1.0, 0.0, 0.0, f64::NEG_INFINITY);
    for (((o, r), s), t) in o.iter().zip(&r).zip(&noise.blocks).zip(&own.blocks) {
        if *r <= DARK_BLOCK * ref_mean {
            continue;
        }
        let ratio = o / r;
        let excess = (ratio - 1.0).abs() - BLOCK_Z * s.hypot(*t);
        if excess > worst.3 {
            worst = (ratio, *s, *t, excess);
        }
    }
    Measures {
        mean_ratio: image_mean(&ours) / ref_mean,
        half_ratios: [image_mean(a) / ref_mean, image_mean(b) / ref_mean],
        block_ratio: worst.0,
        block_noise: worst.1,
        block_own_noise: worst.2,
        block_excess: worst.3.max(0.0),
    }
}

/// The contract on a row measured at photon budget `factor`.
pub fn verdict(factor: u32, m: &Measures) -> Outcome {
    let mut failed = Vec::new();
    let tol = mean_tolerance(factor);
    let mean_ok = (m.mean_ratio - 1.0).abs() <= tol; // false for NaN
    if !mean_ok {
        failed.push(format!(
            "mean off by {:+.1} % > {:.0} %",
            100.0 * (m.mean_ratio - 1.0),
            100.0 * tol
        ));
    }
    let blocks_ok = m.block_excess <= BLOCK_TOL;
    if !blocks_ok {
        failed.push(format!(
            "block off by {:+.1} % > {:.0} % + {BLOCK_Z}σ",
            100.0 * (m.block_ratio - 1.0),
            100.0 * BLOCK_TOL
        ));
    }
    if failed.is_empty() {
        Outcome::Pass
    } else {
        Outcome::Fail(failed.join("; "))
    }
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Scene name.
    pub scene: String,
    /// Method name ([`MethodSpec::name`]).
    pub method: String,
    /// Budget factor (1 or 4).
    pub factor: u32,
    /// Global photons emitted.
    pub photons: u64,
    /// The figures.
    pub measures: Measures,
    /// Each render's image mean / the reference's, in seed order (their
    /// spread is the render-to-render noise a single render shows).
    pub render_ratios: Vec<f64>,
    /// relMSE against the reference (DESIGN.md).
    pub relmse: f64,
    /// Wall seconds of the render.
    pub seconds: f64,
    /// Pass or fail (with why).
    pub outcome: Outcome,
}

impl Row {
    /// The result column: "pass" or "FAIL: …".
    pub fn result(&self) -> String {
        self.outcome.text()
    }

    /// The mean-ratio column: the row's with its standard error, then
    /// each render's.
    pub fn mean_text(&self) -> String {
        let ratios = &self.render_ratios;
        let each = if ratios.len() <= LISTED_RENDERS {
            ratios.iter().map(|r| format!("{r:.4}")).collect::<Vec<_>>().join(", ")
        } else {
            let (lo, hi) = ratios.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &r| {
                (lo.min(r), hi.max(r))
            });
            format!("{} renders, {lo:.4} to {hi:.4}", ratios.len())
        };
        format!(
            "{:.4} ± {:.4} ({each})",
            self.measures.mean_ratio,
            standard_error(ratios),
        )
    }

    /// The worst-block column: its ratio, the reference's noise there and
    /// the halves'.
    pub fn block_text(&self) -> String {
        format!(
            "{:.3} (±{:.1} %, ±{:.1} %)",
            self.measures.block_ratio,
            100.0 * self.measures.block_noise,
            100.0 * self.measures.block_own_noise
        )
    }

    /// The row's cells in the table.
    fn cells(&self) -> Vec<String> {
        vec![
            self.scene.clone(),
            self.method.clone(),
            format!("{} (×{})", self.photons, self.factor),
            self.mean_text(),
            self.block_text(),
            format!("{:.3e}", self.relmse),
            format!("{:.2}", self.seconds),
            self.result(),
        ]
    }
}

impl ReportRow for Row {
    const KIND: &'static str = "bias";

    fn to_json(&self) -> Value {
        let m = &self.measures;
        json!({
            "scene": self.scene, "method": self.method, "factor": self.factor, "photons": self.photons,
            "mean_ratio": m.mean_ratio, "half_ratios": m.half_ratios, "render_ratios": self.render_ratios, "block_ratio": m.block_ratio,
            "block_noise": m.block_noise, "block_own_noise": m.block_own_noise, "block_excess": m.block_excess, "relmse": self.relmse, "seconds": self.seconds,
            "result": self.result(),
        })
    }

    fn from_json(v: &Value) -> Option<Row> {
        let f = |k: &str| v[k].as_f64();
        let outcome = Outcome::parse(v["result"].as_str()?);
        Some(Row {
            scene: v["scene"].as_str()?.to_owned(),
            method: v["method"].as_str()?.to_owned(),
            factor: u32::try_from(v["factor"].as_u64()?).ok()?,
            photons: v["photons"].as_u64()?,
            measures: Measures {
                mean_ratio: f("mean_ratio")?,
                half_ratios: [v["half_ratios"][0].as_f64()?, v["half_ratios"][1].as_f64()?],
                block_ratio: f("block_ratio")?,
                block_noise: f("block_noise")?,
                block_own_noise: f("block_own_noise")?,
                block_excess: f("block_excess")?,
            },
            render_ratios: v["render_ratios"]
                .as_array()?
                .iter()
                .map(Value::as_f64)
                .collect::<Option<Vec<_>>>()?,
            relmse: f("relmse")?,
            seconds: f("seconds")?,
            outcome,
        })
    }
}

/// Environment variable naming the directory rows are appended to.
pub const OUT_ENV: &str = "SL_BIAS_OUT";
/// Environment variable that makes the test render every row.
pub const FULL_ENV: &str = "SL_BIAS_FULL";

/// Whether this run renders every row (`cargo xtask bias`).
pub fn full_run() -> bool {
    std::env::var_os(FULL_ENV).is_some()
}

/// Appends `row` to `$SL_BIAS_OUT/rows.jsonl` when that is set.
pub fn record(row: &Row) -> std::io::Result<()> {
    crate::report::record(OUT_ENV, row)
}

/// Reads the rows a run recorded, in table order (scenes, then methods,
/// then budgets).
pub fn read_rows(dir: &Path) -> Result<Vec<Row>, ReportError> {
    let mut rows: Vec<Row> = crate::report::read_rows(dir)?;
    rows.sort_by_key(|r| {
        (
            SCENES.iter().position(|s| s.name == r.scene),
            methods().position(|m| m.name == r.method),
            r.factor,
        )
    });
    Ok(rows)
}

/// A reference as the table's header lists it.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceLine {
    /// Scene name.
    pub scene: String,
    /// Samples per pixel.
    pub spp: u64,
    /// Its noise.
    pub noise: HalvesNoise,
    /// Seconds it took.
    pub seconds: f64,
}

/// The first line of the file.
pub const HEADER: &str = "# Bias against the path tracer: every scene × photon method × photon budget";

/// `tests/BIAS.md` from the rows of a full run and the references.
pub fn markdown(rows: &[Row], references: &[ReferenceLine], machine: &str) -> String {
    let mut s = format!(
        "{HEADER}\n\n\
         Generated by `cargo xtask bias` (do not edit by hand). Each row renders `configs/bias/<scene>.toml`\n\
         with a photon method's overrides (the stability suite's methods: `crates/sl-testkit/src/stability.rs`)\n\
         at the config's photon counts (×1) and at 4× (`photons.global`, `photons.caustic`) several\n\
         times — as configured, then with `seed` and `photons.seed` one higher each time — and compares\n\
         the mean of the renders with the committed path-traced reference\n\
         `tests/references/bias/<scene>.exr` (the same size and `max_depth`; its provenance and noise in\n\
         the `.json` beside it). Independent renders show the method's own noise: photon noise moves\n\
         whole regions, and one render cannot tell it from bias. A row takes {MIN_RENDERS} renders, and\n\
         pairs more while the standard error of their mean exceeds a quarter of its bound, up to\n\
         {MAX_RENDERS}: only the spread decides, never the mean. To reproduce a render: `secondlight render\n\
         configs/bias/<scene>.toml --set split.enabled=false --reference tests/references/bias/<scene>.exr`\n\
         (traditional; `split.enabled=true` is the split, `--set gather.mode=\"cache\"` adds the cache;\n\
         `--set photons.global=N` the 4× budget; the k-th render adds `--set seed=1+k --set\n\
         photons.seed=1+k`).\n\n\
         The contract (DESIGN.md): the image mean within ±2 % of the reference at ×1 and ±1 % at 4×,\n\
         and no {BLOCK}×{BLOCK} block's mean off by more than {:.0} % beyond {BLOCK_Z} × the noise of the\n\
         comparison in that block: the reference's and the renders' own, each from two independent\n\
         halves (the renders' halves: the even and the odd ones), added in quadrature (blocks darker\n\
         than {:.0} % of the image mean are not tested). `mean ratio` is the renders' mean ± its standard\n\
         error, then each render's; `worst block` is the block furthest\n\
         beyond its bound, with the reference's noise and the renders' there — a noisy method gets a\n\
         wide block bound, and this column shows how wide. `cargo test` renders the quick rows (`QUICK`\n\
         in `crates/sl-testkit/src/bias.rs`) again and fails unless each meets the contract and is\n\
         listed here with the same figures.\n\
         {machine}\n\n",
        100.0 * BLOCK_TOL,
        100.0 * DARK_BLOCK
    );
    let columns = [
        "scene",
        "method",
        "photons",
        "mean ratio (each render)",
        "worst block (noise: ref., ours)",
        "relMSE",
        "seconds",
        "result",
    ];
    s += &markdown_table(&columns, rows.iter().map(Row::cells));
    let failed = rows.iter().filter(|r| matches!(r.outcome, Outcome::Fail(_))).count();
    s += &format!(
        "\n{} rows: {} passed, {failed} failed.\n",
        rows.len(),
        rows.len() - failed
    );
    s += "\n## References\n\n";
    let columns = [
        "scene",
        "spp",
        "image-mean noise",
        "median block noise",
        "largest block noise",
        "seconds",
    ];
    s += &markdown_table(
        &columns,
        references.iter().map(|r| {
            let mut b = r.noise.blocks.clone();
            b.sort_by(f64::total_cmp);
            let median = b.get(b.len() / 2).copied().unwrap_or(0.0);
            let max = b.last().copied().unwrap_or(0.0);
            vec![
                r.scene.clone(),
                r.spp.to_string(),
                format!("{:.3} %", 100.0 * r.noise.mean),
                format!("{:.2} %", 100.0 * median),
                format!("{:.2} %", 100.0 * max),
                format!("{:.0}", r.seconds),
            ]
        }),
    );
    s
}

/// Checks that the committed file lists every row of `rows` with the same
/// mean ratio, worst block and result. The error names each row that
/// differs and the fix (`cargo xtask bias`).
pub fn check_listed(rows: &[Row], md: &str) -> Result<(), ReportError> {
    let mut wrong = Vec::new();
    for r in rows {
        let key = format!("| {} | {} | {} (×{}) |", r.scene, r.method, r.photons, r.factor);
        let want = format!("{key} {} | {} |", r.mean_text(), r.block_text());
        match md.lines().find(|l| l.starts_with(&key)) {
            Some(line) if line.starts_with(&want) && line.ends_with(&format!("| {} |", r.result())) => {}
            Some(line) => wrong.push(format!(
                "{key}: file says `{line}`, run says `{want} … | {} |`",
                r.result()
            )),
            None => wrong.push(format!("{key}: not in the file")),
        }
    }
    listed_or_out_of_date(wrong, "tests/BIAS.md", "cargo xtask bias")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn film(w: u32, h: u32, v: f32) -> Vec<Vec3> {
        vec![Vec3::splat(v); (w * h) as usize]
    }

    fn row(outcome: Outcome, mean_ratio: f64) -> Row {
        Row {
            scene: "door-gap".into(),
            method: "photon split".into(),
            factor: 1,
            photons: 500_000,
            measures: Measures {
                mean_ratio,
                half_ratios: [mean_ratio - 0.01, mean_ratio + 0.01],
                block_ratio: 1.02,
                block_noise: 0.01,
                block_own_noise: 0.03,
                block_excess: 0.0,
            },
            render_ratios: vec![mean_ratio - 0.01, mean_ratio + 0.01],
            relmse: 1e-3,
            seconds: 1.5,
            outcome,
        }
    }

    #[test]
    fn a_five_percent_bias_fails_and_the_blocks_catch_a_local_one() {
        let (w, h) = (16, 16);
        let reference = film(w, h, 1.0);
        let noise = HalvesNoise::from_halves(&film(w, h, 0.99), &film(w, h, 1.01), w, h);
        assert!(
            (noise.mean - 0.01 / (16.0 * 16.0f64).sqrt()).abs() < 1e-6,
            "{}",
            noise.mean
        );
        assert_eq!(noise.blocks.len(), 4);
        let quiet = |v: f32| {
            let f = film(w, h, v);
            measure([&f, &f], &reference, &noise, w, h)
        };
        let ok = quiet(1.005);
        assert_eq!(verdict(1, &ok), Outcome::Pass);
        assert!((ok.mean_ratio - 1.005).abs() < 1e-6);
        assert!(matches!(verdict(1, &quiet(1.05)), Outcome::Fail(_)));
        assert!(matches!(verdict(4, &quiet(1.015)), Outcome::Fail(_)));
        // One block of four 30 % dark: the block test names it.
        let mut local = film(w, h, 1.0);
        for y in 0..8 {
            for x in 0..8 {
                local[y * 16 + x] = Vec3::splat(0.7);
            }
        }
        let m = measure([&local, &local], &reference, &noise, w, h);
        assert!((m.block_ratio - 0.7).abs() < 1e-6);
        let Outcome::Fail(why) = verdict(1, &m) else {
            panic!("a 30 % dark block passed")
        };
        assert!(why.contains("block"), "{why}");
    }

    /// The halves' own noise widens a block's bound (a 30 % block whose
    /// two renders disagree by ±20 % pixel to pixel is noise, not bias),
    /// but not the mean's: two renders 5 % bright on average fail however
    /// far apart they are.
    #[test]
    fn the_renders_own_noise_widens_the_block_bound_not_the_mean() {
        let (w, h) = (16, 16);
        let reference = film(w, h, 1.0);
        let noise = HalvesNoise::from_halves(&reference, &reference, w, h);
        // Pixel by pixel ±(1.6 · 0.2) apart: a block's own noise is
        // 0.32 / 2 / √64 = 2 %; the dark block's bound becomes 10 % + 6 %.
        let (mut a, mut b) = (film(w, h, 1.0), film(w, h, 1.0));
        for i in 0..a.len() {
            let d = if i % 2 == 0 { 0.16 } else { -0.16 };
            a[i] = Vec3::splat(1.0 + d);
            b[i] = Vec3::splat(1.0 - d);
        }
        let m = measure([&a, &b], &reference, &noise, w, h);
        assert!((m.block_own_noise - 0.02).abs() < 1e-3, "{m:?}");
        assert!(
            (m.mean_ratio - 1.0).abs() < 1e-6 && m.half_ratios == [1.0, 1.0],
            "{m:?}"
        );
        for i in 0..8 * 8 {
            let (x, y) = (i % 8, i / 8);
            a[y * 16 + x] *= 0.86;
            b[y * 16 + x] *= 0.86;
        }
        let m = measure([&a, &b], &reference, &noise, w, h);
        assert!((m.block_ratio - 0.86).abs() < 1e-6, "{m:?}");
        assert!(m.block_excess <= BLOCK_TOL, "a 14 % block within 10 % + 3·2 %: {m:?}");
        // The same mean image from two identical renders: no noise, so the
        // 14 % block fails.
        let mean = mean_image(&[&a, &b]);
        let m = measure([&mean, &mean], &reference, &noise, w, h);
        assert!(m.block_excess > BLOCK_TOL, "{m:?}");
        let (a, b) = (film(w, h, 1.20), film(w, h, 0.90));
        let m = measure([&a, &b], &reference, &noise, w, h);
        assert!((m.mean_ratio - 1.05).abs() < 1e-6 && (m.half_ratios[0] - 1.2).abs() < 1e-6);
        assert!(m.block_excess <= BLOCK_TOL, "{m:?}");
        assert!(matches!(verdict(1, &m), Outcome::Fail(_)), "a 5 % mean passed: {m:?}");
    }

    /// More renders are taken while the image mean is noisier than a
    /// quarter of the bound, whatever the mean; never fewer than four or
    /// more than the cap.
    #[test]
    fn noisy_rows_take_more_renders_and_the_mean_does_not_decide() {
        assert!((standard_error(&[0.99, 1.01]) - 0.01).abs() < 1e-12);
        assert!(!renders_suffice(1, &[1.0]), "one render never suffices");
        assert!(!renders_suffice(1, &[1.001, 0.999]), "two renders never suffice");
        assert!(renders_suffice(1, &[1.001, 0.999, 1.001, 0.999]), "quiet at ×1");
        // 5 % apart: a 2.5 % standard error, above a quarter of 2 %.
        assert!(!renders_suffice(1, &[1.025, 0.975, 1.025, 0.975]));
        // The same spread around a mean 30 % off: the same answer.
        assert!(!renders_suffice(1, &[1.325, 1.275, 1.325, 1.275]));
        // Renders spread by ±2.8 % (the narrow spot's traditional rows)
        // are still above a quarter of the 4× bound at sixteen, not at the cap.
        let spread: Vec<f64> = (0..MAX_RENDERS)
            .map(|i| if i % 2 == 0 { 1.028 } else { 0.972 })
            .collect();
        assert!(!renders_suffice(4, &spread[..16]), "sixteen ±2.8 % renders");
        assert!(renders_suffice(4, &spread), "the cap");
        assert!(!renders_suffice(4, &spread[..MAX_RENDERS - 2]));
        // The bound at 4× is half as wide: what suffices at ×1 may not.
        let r = [1.006, 0.994, 1.006, 0.994];
        assert!(renders_suffice(1, &r) && !renders_suffice(4, &r));
    }

    #[test]
    fn rows_round_trip_and_the_check_finds_changes() {
        let rows = vec![row(Outcome::Pass, 1.004), row(Outcome::Fail("mean".into()), 0.8)];
        let rows: Vec<Row> = rows
            .into_iter()
            .enumerate()
            .map(|(i, mut r)| {
                r.factor = [1, 4][i];
                r
            })
            .collect();
        for r in &rows {
            assert_eq!(Row::from_json(&r.to_json()).as_ref(), Some(r));
        }
        let md = markdown(&rows, &[], "");
        assert!(md.starts_with(HEADER));
        check_listed(&rows, &md).unwrap();
        let moved = row(Outcome::Pass, 1.010);
        let e = check_listed(&[moved], &md).unwrap_err();
        let ReportError::OutOfDate { differences, .. } = &e else {
            panic!("{e}")
        };
        assert!(differences.len() == 1 && differences[0].contains("door-gap"), "{e}");
        assert!(e.to_string().contains("cargo xtask bias"), "{e}");
        let mut other = row(Outcome::Pass, 1.004);
        other.scene = "glass-ball".into();
        assert!(check_listed(&[other], &md).is_err());
    }

    #[test]
    fn the_table_names_real_methods_and_quick_rows() {
        assert_eq!(methods().count(), 3);
        for (scene, m, f) in QUICK {
            assert!(SCENES.iter().any(|s| s.name == *scene), "{scene}");
            assert!(method(m).is_some(), "{m}");
            assert!(BUDGETS.contains(f));
        }
        let noise = HalvesNoise {
            mean: 1e-3,
            blocks: vec![0.01, 0.02],
        };
        assert_eq!(HalvesNoise::from_json(&noise.to_json()), Some(noise));
    }
}
