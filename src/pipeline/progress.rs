//! Progress bars and stage timings: every stage a user waits on shows a bar (indicatif) and
//! reports its time and the peak memory so far.

use indicatif::{ProgressBar, ProgressStyle};
use std::time::Instant;

/// Time and memory of one finished stage, for the report.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct StageTiming {
    pub stage: String,
    pub seconds: f64,
    /// Peak resident memory of the process so far, in MiB (Linux; 0 elsewhere).
    pub peak_memory_mib: f64,
}

/// Creates stage bars and collects their timings.
pub struct Progress {
    quiet: bool,
    pub timings: Vec<StageTiming>,
}

/// A running stage.
pub struct Stage {
    name: String,
    bar: ProgressBar,
    start: Instant,
}

impl Stage {
    /// A closure reporting work done, for the library's `progress` parameters.
    pub fn counter(&self) -> impl Fn(u64) + Sync + '_ {
        move |n| self.bar.inc(n)
    }

    /// A closure reporting the fraction done (0 to 1) of a stage started with a total, for
    /// solvers that know how far they are rather than how much they did.
    pub fn fraction(&self) -> impl Fn(f32) + Sync + '_ {
        move |f| {
            let total = self.bar.length().unwrap_or(0);
            self.bar
                .set_position((f.clamp(0.0, 1.0) as f64 * total as f64) as u64)
        }
    }
}

impl Progress {
    pub fn new(quiet: bool) -> Progress {
        Progress {
            quiet,
            timings: Vec::new(),
        }
    }

    /// Starts stage `name` with `total` units of work (0: a spinner).
    pub fn stage(&self, name: &str, total: u64) -> Stage {
        let bar = if self.quiet {
            ProgressBar::hidden()
        } else if total == 0 {
            let b = ProgressBar::new_spinner();
            b.set_style(
                ProgressStyle::with_template("{spinner} {msg:<12} {elapsed_precise}")
                    .expect("valid template"),
            );
            b.enable_steady_tick(std::time::Duration::from_millis(120));
            b
        } else {
            let b = ProgressBar::new(total);
            b.set_style(
                ProgressStyle::with_template(
                    "{msg:<12} [{bar:32}] {percent:>3}% {human_pos}/{human_len} {per_sec} \
                     {elapsed_precise} eta {eta}",
                )
                .expect("valid template")
                .progress_chars("=> "),
            );
            b
        };
        bar.set_message(name.to_string());
        Stage {
            name: name.to_string(),
            bar,
            start: Instant::now(),
        }
    }

    /// Ends a stage: prints its time and records it; returns the seconds it took.
    pub fn finish(&mut self, stage: Stage) -> f64 {
        let seconds = stage.start.elapsed().as_secs_f64();
        stage.bar.finish_and_clear();
        let peak_memory_mib = peak_memory_mib();
        // What the stage freed goes back to the system, so that later stages' peaks count
        // what is alive (see `pipeline::memory`).
        super::memory::release_free_memory();
        if !self.quiet {
            eprintln!(
                "{:<12} {:>8.2} s   peak {:>7.1} MiB",
                stage.name, seconds, peak_memory_mib
            );
        }
        self.timings.push(StageTiming {
            stage: stage.name,
            seconds,
            peak_memory_mib,
        });
        seconds
    }

    /// A line for the user, unless quiet.
    pub fn note(&self, line: &str) {
        if !self.quiet {
            eprintln!("{line}");
        }
    }
}

/// Peak resident set size of this process in MiB (`VmHWM` from /proc; 0 where unavailable).
pub fn peak_memory_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(0.0, |kib| kib / 1024.0)
}
