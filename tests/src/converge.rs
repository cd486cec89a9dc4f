//! Convergence in time (`sl_render::converge`, the library behind
//! `secondlight converge`): the path tracer's relMSE falls as 1/time
//! (fitted log–log slope −1 ± 0.25), while photon mapping with few photons
//! flattens at its bias. Both against the committed path-traced reference
//! of the Cornell regression case.

use crate::workspace_root;
use sl_render::converge::{ConvergeRun, ConvergeSettings, Sweep, converge};

fn run(config: &str, sets: &[&str], sweeps: Vec<Sweep>, steps: u32) -> sl_render::converge::ConvergeCurve {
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
    // Budgets from 8 to 128 spp: large enough that render time, not fixed
    // costs, dominates each point.
    let path = run(
        "cornell-path.toml",
        &[],
        vec!["image.spp=8,16,32,64,128".parse().unwrap()],
        0,
    );
    let slope = path.slope().unwrap();
    assert!(
        (slope + 1.0).abs() < 0.25,
        "path tracer: log–log slope {slope:.3}, expected −1 ± 0.25: {:?}",
        path.relmse_against_time()
    );
    // 3000 photons: a blurry, biased estimate; doubling the gather rays
    // no longer helps once the noise is below the bias.
    let photon = run("cornell-photon.toml", &["photons.global=3000"], Vec::new(), 4);
    let tail = photon.tail_slope().unwrap();
    assert!(
        tail > -0.5,
        "photon mapping with 3000 photons: tail slope {tail:.3}, expected flat (> −0.5): {:?}",
        photon.relmse_against_time()
    );
}
