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
    // Budgets from 16 to 256 spp: large enough that render time, not fixed
    // costs, dominates each point.
    let path = run(
        "cornell-path.toml",
        &[],
        vec!["image.spp=16,32,64,128,256".parse().unwrap()],
        0,
    );
    let slope = path.slope().unwrap();
    assert!(
        (slope + 1.0).abs() < 0.25,
        "path tracer: log–log slope {slope:.3}, expected −1 ± 0.25: {:?}",
        path.relmse_against_time()
    );
    // 1000 photons, 500 per estimate within up to 1 m: a strongly blurred,
    // biased estimate; doubling the rays of pass 2 no longer helps once its
    // noise is below the bias.
    let photon = run(
        "cornell-photon.toml",
        &["photons.global=1000", "photons.k=500", "photons.radius=1.0"],
        Vec::new(),
        3,
    );
    let (slope, tail) = (photon.slope().unwrap(), photon.tail_slope().unwrap());
    assert!(
        slope > -0.5 && tail > -0.5,
        "biased photon mapping: slope {slope:.3}, tail slope {tail:.3}, expected flat (> −0.5): {:?}",
        photon.relmse_against_time()
    );
}
