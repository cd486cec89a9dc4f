//! The binary's progress observer (sl-render's `progress::Observer`): a
//! progress bar per stage when stderr is a terminal; otherwise — a farm
//! job's or CI's log file — plain lines a person or `grep` can read:
//!
//! ```text
//! secondlight: render: started (300 tiles)
//! secondlight: render: 45% (135/300 tiles), 12.3 s elapsed, ETA 15.0 s
//! secondlight: render: done in 27.3 s (300/300 tiles)
//! ```
//!
//! One `started` and one `done` line per stage (`stopped at` when it ends
//! early: an error or Ctrl-C), and between them at most one line every
//! [`INTERVAL`]. Warnings are worded here too.

use sl_render::progress::{StageProgress, Warning};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Least time between two progress lines of a stage in a log.
pub const INTERVAL: Duration = Duration::from_secs(5);

/// The observer of every render in this process.
pub struct Console;

impl sl_render::progress::Observer for Console {
    fn stage(&self, what: &str, unit: &str, len: u64) -> Box<dyn StageProgress> {
        if !std::io::stderr().is_terminal() {
            let stage = LogStage::new(what, unit, len, INTERVAL);
            eprintln!("{}", stage.started_line());
            return Box::new(stage);
        }
        // An open-ended stage (len 0) counts up without a bar or an ETA.
        let (bar, template) = if len == 0 {
            (
                indicatif::ProgressBar::no_length(),
                format!("{{msg}} {{pos}} {unit}, {{elapsed}}"),
            )
        } else {
            (
                indicatif::ProgressBar::new(len),
                format!("{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{elapsed}} (eta {{eta}})"),
            )
        };
        if let Ok(style) = indicatif::ProgressStyle::with_template(&template) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(what.to_owned());
        Box::new(Bar(bar))
    }

    fn warning(&self, warning: &Warning) {
        match warning {
            Warning::TileHasNoMetrics => {
                eprintln!("warning: --tile: a tile has no error metrics; they need the assembled image")
            }
            Warning::NoLights { scene } => eprintln!(
                "warning: {}: the scene has no lights; the image is black",
                scene.display()
            ),
        }
    }
}

struct Bar(indicatif::ProgressBar);

impl StageProgress for Bar {
    fn advance(&self) {
        self.0.inc(1);
    }

    fn finish(&self) {
        self.0.finish_and_clear();
    }
}

/// A stage written to a log: its steps counted from any thread, a line
/// when one is due.
struct LogStage {
    what: String,
    unit: String,
    len: u64,
    done: AtomicU64,
    started: Instant,
    throttle: Mutex<Throttle>,
}

impl LogStage {
    fn new(what: &str, unit: &str, len: u64, interval: Duration) -> Self {
        let started = Instant::now();
        Self {
            what: what.to_owned(),
            unit: unit.to_owned(),
            len,
            done: AtomicU64::new(0),
            started,
            throttle: Mutex::new(Throttle {
                interval,
                last: started,
            }),
        }
    }

    fn started_line(&self) -> String {
        if self.len == 0 {
            return format!("secondlight: {}: started ({}, open-ended)", self.what, self.unit);
        }
        format!("secondlight: {}: started ({} {})", self.what, self.len, self.unit)
    }
}

impl StageProgress for LogStage {
    fn advance(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        // A worker that finds the lock taken skips the line: another one
        // is writing it.
        let Ok(mut throttle) = self.throttle.try_lock() else {
            return;
        };
        let now = Instant::now();
        if (self.len == 0 || done < self.len) && throttle.due(now) {
            let elapsed = now.duration_since(self.started).as_secs_f64();
            eprintln!("{}", progress_line(&self.what, &self.unit, (done, self.len), elapsed));
        }
    }

    fn finish(&self) {
        let done = self.done.load(Ordering::Relaxed);
        let steps = if self.len == 0 {
            format!("{done} {}", self.unit)
        } else {
            format!("{done}/{} {}", self.len, self.unit)
        };
        eprintln!(
            "secondlight: {}: {} {:.1} s ({steps})",
            self.what,
            // Tiles skipped after Ctrl-C count as steps: the flag tells.
            if done >= self.len && !sl_render::interrupt::requested() {
                "done in"
            } else {
                "stopped at"
            },
            self.started.elapsed().as_secs_f64(),
        );
    }
}

/// At most one line per `interval`.
struct Throttle {
    interval: Duration,
    last: Instant,
}

impl Throttle {
    /// Whether a line is due at `now`; if so, the next one is `interval` later.
    fn due(&mut self, now: Instant) -> bool {
        if now.duration_since(self.last) < self.interval {
            return false;
        }
        self.last = now;
        true
    }
}

/// `secondlight: WHAT: P% (DONE/LEN UNIT), E s elapsed, ETA R s`, the ETA
/// from the mean rate so far; `secondlight: WHAT: DONE UNIT, E s elapsed`
/// for an open-ended stage (`len` 0).
fn progress_line(what: &str, unit: &str, (done, len): (u64, u64), elapsed: f64) -> String {
    if len == 0 {
        return format!("secondlight: {what}: {done} {unit}, {elapsed:.1} s elapsed");
    }
    let fraction = if len == 0 { 1.0 } else { done as f64 / len as f64 };
    let eta = if done == 0 {
        "unknown".to_owned()
    } else {
        format!("{:.1} s", elapsed * (len.saturating_sub(done)) as f64 / done as f64)
    };
    format!(
        "secondlight: {what}: {:.0}% ({done}/{len} {unit}), {elapsed:.1} s elapsed, ETA {eta}",
        100.0 * fraction
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_progress_line_has_percent_elapsed_and_eta() {
        assert_eq!(
            progress_line("render", "tiles", (135, 300), 12.3),
            "secondlight: render: 45% (135/300 tiles), 12.3 s elapsed, ETA 15.0 s"
        );
        assert!(progress_line("render", "tiles", (0, 300), 1.0).ends_with("ETA unknown"));
        assert_eq!(
            progress_line("render", "passes", (7, 0), 30.31),
            "secondlight: render: 7 passes, 30.3 s elapsed",
            "open-ended: no percent, no ETA"
        );
    }

    #[test]
    fn lines_are_at_most_one_per_interval() {
        let t0 = Instant::now();
        let mut t = Throttle {
            interval: Duration::from_secs(5),
            last: t0,
        };
        let at = |s: f64| t0 + Duration::from_secs_f64(s);
        let due: Vec<bool> = [1.0, 4.9, 5.0, 6.0, 9.9, 10.5, 30.0]
            .iter()
            .map(|&s| t.due(at(s)))
            .collect();
        assert_eq!(due, [false, false, true, false, false, true, true]);
    }
}
