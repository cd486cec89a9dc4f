//! Convergence in time (`sl_measure::converge`, the library behind
//! `secondlight converge`): the path tracer's relMSE falls as 1/time
//! (fitted log–log slope −1 ± 0.25), while photon mapping with few photons
//! flattens at its bias. Both against the committed path-traced reference
//! of the Cornell regression case.

use crate::workspace_root;
use sl_measure::converge::{ConvergeRun, ConvergeSettings, Sweep, converge};

fn run(config: &str, sets: &[&str], sweeps: Vec<Sweep>, steps: u32) -> sl_measure::converge::ConvergeCurve {
    let root = workspace_root();
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let settings = ConvergeSettings {
        runs: vec![ConvergeRun::new(&root.join("configs/regress").join(config), &sets)],
        reference: root.join("tests/references/regress/cornell-path.exr"),
        sweeps,
        steps,
    };
    converge(&settings, |_, _| {}).unwrap().remove(0)
}

#[test]
fn path_tracer_error_falls_as_one_over_time_and_photon_mapping_flattens_at_its_bias() {
    // Budgets from 16 to 256 spp: large enough that render time, not fixed
    // costs, dominates each point.
    let path = run(
        "cornell-path.toml",
        &[],
        vec!["image.spp=16,32,64,128,256".parse().unwrap()],
        0,
    );
    // relMSE ∝ 1/time, split in its two deterministic-enough halves:
    // relMSE ∝ 1/spp (no timing in it), and time grows with spp. Wall time
    // alone jitters with whatever else the machine runs (other tests of
    // this binary run beside it), so the time check is loose.
    let points = path.relmse_against_time();
    let per_spp: Vec<(f64, f64)> = points
        .iter()
        .enumerate()
        .map(|(i, &(_, e))| (16.0 * 2f64.powi(i as i32), e))
        .collect();
    let slope = sl_measure::converge::loglog_slope(&per_spp).unwrap();
    assert!(
        (slope + 1.0).abs() < 0.25,
        "path tracer: log–log slope against spp {slope:.3}, expected −1 ± 0.25: {points:?}"
    );
    let (t0, t1) = (points[0].0, points[points.len() - 1].0);
    assert!(
        t1 > 4.0 * t0,
        "16× the samples took {:.1}× the time: {points:?}",
        t1 / t0
    );
    // 20 photons, 15 per estimate within up to 3 m: a map so coarse that
    // its error is frozen into every render; doubling the rays of pass 2
    // (from 8 spp and 128 gather rays a pixel) no longer helps once their
    // noise is below it. (1000 photons, 500 per estimate within 1 m
    // flattened here until estimates were cut at walls, `DiscRegion`:
    // since then its blur costs so little that the curve still falls,
    // slope −0.70 over five points.)
    let photon = run(
        "cornell-photon.toml",
        &[
            "photons.global=20",
            "photons.k=15",
            "photons.radius=3.0",
            "image.spp=8",
            "gather.stratified=128",
        ],
        Vec::new(),
        4,
    );
    let (slope, tail) = (photon.slope().unwrap(), photon.tail_slope().unwrap());
    assert!(
        slope > -0.5 && tail > -0.5,
        "biased photon mapping: slope {slope:.3}, tail slope {tail:.3}, expected flat (> −0.5): {:?}",
        photon.relmse_against_time()
    );
}
