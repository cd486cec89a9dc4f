//! The numerical-stability report (`tests/STABILITY.md`): the methods every
//! stress case runs on, one result row per case × method, how rows are
//! recorded by the test suites, rendered as Markdown, and checked against
//! the committed file.
//!
//! Rows come from two test binaries (the render cases in
//! `tests/src/stress`, the command-line cases in
//! `crates/secondlight/tests/stability_cli.rs`). With `SL_STABILITY_OUT=DIR`
//! set, each appends its rows to `DIR/rows.jsonl`; `cargo xtask stress`
//! runs both with every case (fast and long) and writes the Markdown. In the
//! normal test command the fast cases run and [`check_listed`] asserts that
//! the committed file lists each of them as passing, so the file stays true.

use crate::report::{ReportError, ReportRow, listed_or_out_of_date, markdown_table};
use serde_json::{Value, json};
use std::path::Path;

/// One way of rendering: a name and the config overrides (`--set` syntax)
/// that select it. Every stress case runs on each.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MethodSpec {
    /// Name in the report.
    pub name: &'static str,
    /// `key=value` overrides applied to the case's config.
    pub overrides: &'static [&'static str],
    /// Whether the split is on (cases about the split alone apply only to these).
    pub split: bool,
}

/// The methods, as a table: adding one (as the irradiance cache was,
/// `gather.mode = "cache"`) is one entry here.
pub const METHODS: &[MethodSpec] = &[
    MethodSpec {
        name: "path",
        overrides: &["integrator.method=\"path\""],
        split: false,
    },
    MethodSpec {
        name: "photon traditional",
        overrides: &["integrator.method=\"photon\"", "split.enabled=false"],
        split: false,
    },
    MethodSpec {
        name: "photon split",
        overrides: &["integrator.method=\"photon\"", "split.enabled=true"],
        split: true,
    },
    MethodSpec {
        name: "photon split + cache",
        overrides: &[
            "integrator.method=\"photon\"",
            "split.enabled=true",
            "gather.mode=\"cache\"",
        ],
        split: true,
    },
];

/// Which part of the suite a case belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// Runs in the normal test command (tiny renders).
    Fast,
    /// Runs only in `cargo xtask stress`.
    Long,
}

impl Part {
    fn name(self) -> &'static str {
        match self {
            Part::Fast => "fast",
            Part::Long => "long",
        }
    }
}

/// How a case ended on one method.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Every assertion held.
    Pass,
    /// The case does not apply to this method (the reason is the figure).
    NotApplicable,
    /// An assertion failed (or the case panicked): what failed.
    Fail(String),
}

impl Outcome {
    /// The result column: "pass", "n/a" or "FAIL: …".
    pub fn text(&self) -> String {
        match self {
            Outcome::Pass => "pass".into(),
            Outcome::NotApplicable => "n/a".into(),
            Outcome::Fail(why) => format!("FAIL: {why}"),
        }
    }

    /// Parses [`Outcome::text`]'s output.
    pub fn parse(text: &str) -> Outcome {
        match text {
            "pass" => Outcome::Pass,
            "n/a" => Outcome::NotApplicable,
            other => Outcome::Fail(other.trim_start_matches("FAIL: ").to_owned()),
        }
    }
}

/// One case on one method.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Fast or long.
    pub part: Part,
    /// The case group ("scale", "stiff transport", …).
    pub group: String,
    /// The case.
    pub case: String,
    /// The method's name ([`MethodSpec::name`]).
    pub method: String,
    /// Pass, n/a or failure.
    pub outcome: Outcome,
    /// The measured figure with its bound, e.g. "relMSE 2.1e-4 ≤ 1e-2".
    pub figure: String,
    /// Wall seconds of the case on this method.
    pub seconds: f64,
    /// Peak resident memory of the process during the case, in bytes,
    /// where it was measured (a single-threaded run: `cargo xtask stress`).
    pub peak_rss: Option<u64>,
}

impl Row {
    /// The result column: "pass", "n/a" or "FAIL: …".
    pub fn result(&self) -> String {
        self.outcome.text()
    }
}

impl ReportRow for Row {
    const KIND: &'static str = "stability";

    fn to_json(&self) -> Value {
        json!({
            "part": self.part.name(),
            "group": self.group,
            "case": self.case,
            "method": self.method,
            "result": self.result(),
            "figure": self.figure,
            "seconds": self.seconds,
            "peak_rss": self.peak_rss,
        })
    }

    fn from_json(v: &Value) -> Option<Row> {
        let s = |k: &str| v[k].as_str().map(str::to_owned);
        let outcome = Outcome::parse(&s("result")?);
        Some(Row {
            part: if s("part")? == "long" { Part::Long } else { Part::Fast },
            group: s("group")?,
            case: s("case")?,
            method: s("method")?,
            outcome,
            figure: s("figure")?,
            seconds: v["seconds"].as_f64()?,
            peak_rss: v["peak_rss"].as_u64(),
        })
    }
}

/// Environment variable naming the directory rows are appended to.
pub const OUT_ENV: &str = "SL_STABILITY_OUT";
/// Environment variable that makes the suites run their long cases too.
pub const LONG_ENV: &str = "SL_STRESS_LONG";

/// Whether this run includes the long cases (`cargo xtask stress`).
pub fn long_run() -> bool {
    std::env::var_os(LONG_ENV).is_some()
}

/// Appends `row` to `$SL_STABILITY_OUT/rows.jsonl` when that is set.
pub fn record(row: &Row) -> std::io::Result<()> {
    crate::report::record(OUT_ENV, row)
}

/// Reads the rows a run recorded.
pub fn read_rows(dir: &Path) -> Result<Vec<Row>, ReportError> {
    crate::report::read_rows(dir)
}

/// The first line of the file's header (how it was made and what checks it).
pub const HEADER: &str = "# Numerical stability: every stress case on every method";

/// `tests/STABILITY.md` from the rows of a full run.
pub fn markdown(rows: &[Row], machine: &str) -> String {
    let mut s = format!(
        "{HEADER}\n\n\
         Generated by `cargo xtask stress` (do not edit by hand): it runs every case of\n\
         `tests/src/stress` (renders: fast and long) and of `crates/secondlight/tests/stability_cli.rs`\n\
         (the real `secondlight` binary: bad input, interrupt) on every method, one test thread at\n\
         a time, and records a row per case × method. The normal test command (`cargo test\n\
         --workspace`) runs the **fast** rows again and fails unless each is listed below with the\n\
         same result, so this file stays true; long rows run only in `cargo xtask stress`.\n\n\
         Every render row asserts finite pixels and `counts.nonfinite_samples == 0`, the figure's\n\
         bound (error against an analytic value, or against a reference rendered in the same run),\n\
         and its time: at most 60 × the method's baseline budget of the same run + 30 s (times scaled\n\
         by the case's stated work; one baseline budget is the baseline case's time over its work). `peak RSS` is the process's VmHWM over the row (reset before\n\
         it through /proc/self/clear_refs; it includes heap the allocator kept from earlier rows,\n\
         so it is an upper bound). {machine}\n\n"
    );
    let columns = [
        "part", "group", "case", "method", "result", "figure", "seconds", "peak RSS",
    ];
    s += &markdown_table(
        &columns,
        rows.iter().map(|r| {
            let rss = r
                .peak_rss
                .map_or_else(|| "—".to_owned(), |b| format!("{:.0} MB", b as f64 / 1e6));
            vec![
                r.part.name().into(),
                r.group.clone(),
                r.case.clone(),
                r.method.clone(),
                r.result(),
                r.figure.replace('|', "/"),
                format!("{:.2}", r.seconds),
                rss,
            ]
        }),
    );
    let failed = rows.iter().filter(|r| matches!(r.outcome, Outcome::Fail(_))).count();
    let na = rows.iter().filter(|r| r.outcome == Outcome::NotApplicable).count();
    s += &format!(
        "\n{} rows: {} passed, {failed} failed, {na} not applicable.\n",
        rows.len(),
        rows.len() - failed - na
    );
    s
}

/// (case, method) → result column of every row of a STABILITY.md text.
fn listed(md: &str) -> Vec<(String, String, String)> {
    md.lines()
        .filter(|l| l.starts_with("| fast |") || l.starts_with("| long |"))
        .filter_map(|l| {
            let cols: Vec<&str> = l.split('|').map(str::trim).collect();
            // ["", part, group, case, method, result, …]
            (cols.len() > 6).then(|| (cols[3].to_owned(), cols[4].to_owned(), cols[5].to_owned()))
        })
        .collect()
}

/// Checks that the committed report lists every row of `rows` with the
/// same result ("pass" or "n/a"). The error names each row that differs
/// and the fix (`cargo xtask stress`).
pub fn check_listed(rows: &[Row], md: &str) -> Result<(), ReportError> {
    let table = listed(md);
    let mut wrong = Vec::new();
    for r in rows {
        let want = r.result();
        match table.iter().find(|(c, m, _)| *c == r.case && *m == r.method) {
            Some((_, _, got)) if *got == want => {}
            Some((_, _, got)) => wrong.push(format!(
                "{} × {}: file says {got:?}, run says {want:?}",
                r.case, r.method
            )),
            None => wrong.push(format!("{} × {}: not in the file", r.case, r.method)),
        }
    }
    listed_or_out_of_date(wrong, "tests/STABILITY.md", "cargo xtask stress")
}

/// Resets the process's peak resident set (Linux: `5` into
/// /proc/self/clear_refs); false where that is not possible.
pub fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// The process's peak resident set in bytes since start or the last
/// [`reset_peak_rss`] (Linux VmHWM), if known.
pub fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(case: &str, method: &str, outcome: Outcome) -> Row {
        Row {
            part: Part::Fast,
            group: "g".into(),
            case: case.into(),
            method: method.into(),
            outcome,
            figure: "relMSE 1e-4 ≤ 1e-2".into(),
            seconds: 0.5,
            peak_rss: Some(12_000_000),
        }
    }

    #[test]
    fn rows_round_trip_and_the_check_finds_changes() {
        let rows = vec![
            row("a", "path", Outcome::Pass),
            row("a", "photon split", Outcome::NotApplicable),
            row("b", "path", Outcome::Fail("relMSE 1 > 1e-2".into())),
        ];
        for r in &rows {
            assert_eq!(Row::from_json(&r.to_json()).as_ref(), Some(r));
        }
        let md = markdown(&rows, "");
        assert!(md.starts_with(HEADER));
        check_listed(&rows, &md).unwrap();
        let e = check_listed(&[row("b", "path", Outcome::Pass)], &md).unwrap_err();
        let ReportError::OutOfDate { differences, .. } = &e else {
            panic!("{e}")
        };
        assert!(differences.len() == 1 && differences[0].starts_with("b × path"), "{e}");
        assert!(e.to_string().contains("cargo xtask stress"), "{e}");
        assert!(check_listed(&[row("c", "path", Outcome::Pass)], &md).is_err());
    }

    #[test]
    fn peak_memory_is_measured_on_linux() {
        if cfg!(target_os = "linux") {
            assert!(peak_rss().unwrap() > 0);
        }
    }
}
