//! A Ctrl-C during pass 1 stops the render in pass 1: photon tracing reads
//! the interrupt flag per block of photons (through `sl_photon::Cancel`),
//! so the render returns `RenderError::Interrupted` within a few blocks,
//! not after the whole pass. Before, pass 1 ran to its end and the
//! interrupt was noticed only at the first check after it.
//!
//! Its own test binary: the flag is process-wide and, once raised, stays
//! raised until `interrupt::reset`, so no other test may share the process.

use sl_render::progress::{Observer, StageProgress, Warning, install};
use sl_render::{LoadedConfig, Partial, RenderError, render};
use std::path::Path;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Global photons of the calibration render.
const SMALL: u64 = 200_000;
/// The interrupted render traces this many times more.
const SCALE: u64 = 32;
/// How long after pass 1 starts the interrupt comes.
const DELAY: Duration = Duration::from_millis(200);

/// Whether the next pass 1 gets an interrupt.
static ARMED: AtomicBool = AtomicBool::new(false);
/// When the interrupt was raised.
static RAISED: OnceLock<Instant> = OnceLock::new();

/// Raises the interrupt [`DELAY`] after an armed pass 1 starts, as Ctrl-C
/// from a user watching the log would.
struct InterruptPass1;

struct Quiet;

impl StageProgress for Quiet {
    fn advance(&self) {}
    fn finish(&self) {}
}

impl Observer for InterruptPass1 {
    fn stage(&self, what: &str, _unit: &str, _len: u64) -> Box<dyn StageProgress> {
        if what == "pass 1" && ARMED.swap(false, Ordering::SeqCst) {
            std::thread::spawn(|| {
                std::thread::sleep(DELAY);
                RAISED.set(Instant::now()).expect("raised once");
                sl_render::interrupt::request();
            });
        }
        Box::new(Quiet)
    }

    fn warning(&self, _: &Warning) {}
}

/// The committed spotlight room, tiny image, `global` photons, writing
/// nothing.
fn spotlight(global: u64) -> LoadedConfig {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let text = format!(
        "scene = \"scenes/spotlight-room.gltf\"\n[image]\nwidth = 16\nheight = 12\nspp = 1\n\
         [photons]\nglobal = {global}\ncaustic = 0\n[gather]\nstratified = 4\nexplicit = 4\n"
    );
    LoadedConfig::from_text(&text, &root.join("pass1-interrupt.toml"), &[])
        .unwrap()
        .without_outputs()
}

#[test]
fn ctrl_c_during_pass_1_returns_interrupted_well_before_pass_1_would_end() {
    install(Box::new(InterruptPass1)).unwrap();
    // Calibration: tracing is linear in the photons emitted, so the large
    // render's tracing alone would take SCALE times this one's.
    let small = render(&spotlight(SMALL), None).unwrap();
    let traced = small.report.seconds.pass1.expect("photon mapping has pass 1").photons;
    let tracing_big = SCALE as f64 * traced;
    assert!(
        tracing_big > 4.0 * DELAY.as_secs_f64(),
        "the large pass 1 ({tracing_big:.2} s) is too short to interrupt in: raise SMALL"
    );

    ARMED.store(true, Ordering::SeqCst);
    let result = render(&spotlight(SCALE * SMALL), None);
    let raised = *RAISED.get().expect("pass 1 started and the interrupt was raised in it");
    let stopped = raised.elapsed().as_secs_f64();
    match result {
        Err(RenderError::Interrupted {
            partial: Partial::Nothing,
        }) => {}
        Err(e) => panic!("not an interrupt: {e}"),
        Ok(_) => panic!("the render finished despite the interrupt"),
    }
    eprintln!("stopped {stopped:.3} s after the interrupt; pass 1's tracing alone takes about {tracing_big:.2} s");
    // Well before pass 1 would end: within a tenth of its tracing alone.
    assert!(
        stopped < tracing_big / 10.0,
        "stopped {stopped:.3} s after the interrupt; pass 1's tracing alone takes about {tracing_big:.2} s"
    );
    // The request stays raised: the next render stops at once, until a
    // library user lowers it; then the same process renders again.
    assert!(matches!(
        render(&spotlight(SMALL), None),
        Err(RenderError::Interrupted { .. })
    ));
    sl_render::interrupt::reset();
    let again = render(&spotlight(SMALL), None).expect("renders again after reset");
    assert!(
        again.film.pixels == small.film.pixels,
        "the same config renders the same image"
    );
}
