//! The quick subset of `cargo xtask regress` (the same library code,
//! `sl_measure::regress`): the Cornell-box cases must stay within their
//! committed thresholds, and the thresholds must catch a real bug — a
//! 10 % brighter (or darker) image fails.

use crate::workspace_root;
use sl_measure::regress::{CaseRender, RegressCase, cases, check, render_case};
use std::sync::OnceLock;

/// The quick subset (each renders in well under a second).
const QUICK: [&str; 3] = ["cornell-path", "cornell-photon", "spotlight-cache"];

fn case(name: &str) -> RegressCase {
    let all = cases(&workspace_root()).unwrap();
    all.into_iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("configs/regress/{name}.toml is missing"))
}

fn cornell_path() -> &'static CaseRender {
    static R: OnceLock<CaseRender> = OnceLock::new();
    R.get_or_init(|| render_case(&case("cornell-path")).unwrap())
}

fn copy(r: &CaseRender, scale: f32) -> CaseRender {
    let mut film = r.film.clone();
    film.pixels.iter_mut().for_each(|p| *p *= scale);
    CaseRender {
        film,
        seconds: r.seconds,
        preview: r.preview,
    }
}

#[test]
fn quick_subset_is_within_thresholds() {
    for name in QUICK {
        let c = case(name);
        let rendered = if name == "cornell-path" {
            copy(cornell_path(), 1.0)
        } else {
            render_case(&c).unwrap()
        };
        let r = check(&c, rendered).unwrap();
        assert!(
            r.passed(),
            "{name}: relMSE {:.4e} exceeds its threshold {:.4e} (run `cargo xtask regress` for the report)",
            r.error.relmse,
            r.threshold
        );
    }
}

#[test]
fn a_ten_percent_brighter_or_darker_render_fails() {
    let c = case("cornell-path");
    for scale in [1.1, 0.9] {
        let r = check(&c, copy(cornell_path(), scale)).unwrap();
        assert!(
            !r.passed(),
            "×{scale}: relMSE {:.4e} within the threshold {:.4e}: it cannot catch a 10 % bias",
            r.error.relmse,
            r.threshold
        );
    }
}

#[test]
fn every_regress_config_has_a_reference_and_threshold() {
    let all = cases(&workspace_root()).unwrap();
    assert!(all.len() >= 3);
    for c in &all {
        assert!(c.reference.exists(), "{} has no reference", c.name);
        let t = sl_measure::regress::threshold(c).unwrap();
        assert!(t > 0.0 && t < 1.0, "{}: threshold {t}", c.name);
        let bytes = std::fs::metadata(&c.reference).unwrap().len();
        assert!(
            bytes < 100_000,
            "{}: reference of {bytes} bytes is too big to commit",
            c.name
        );
    }
}
