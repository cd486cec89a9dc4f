//! Same config and seed → bit-identical EXR at any thread count.

use crate::*;

#[test]
fn one_and_two_threads_write_identical_exrs() {
    let root = workspace_root();
    let dir = std::env::temp_dir().join(format!("sl-determinism-{}", std::process::id()));
    let mut bytes = Vec::new();
    for threads in [1, 2] {
        let exr = dir.join(format!("t{threads}.exr"));
        let overrides: Vec<String> = vec![
            format!("threads={threads}"),
            "image.width=48".into(),
            "image.height=36".into(),
            "image.spp=4".into(),
            format!("output.exr=\"{}\"", exr.display()),
        ];
        let cfg = sl_render::LoadedConfig::load(&root.join("configs/spotlight-room-path.toml"), &overrides).unwrap();
        let mut cfg = cfg;
        cfg.config.output.png = None;
        cfg.config.output.report = None;
        sl_render::render(&cfg, None).unwrap();
        bytes.push(std::fs::read(&exr).unwrap());
    }
    assert_eq!(bytes[0], bytes[1]);
    assert!(bytes[0].len() > 1000);
}
