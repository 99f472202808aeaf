//! What a solving command shows while it shoots: a progress bar on stderr with
//! the unshot power, the shot rate and an estimated time to the residual.
//!
//! The unshot fraction of progressive refinement decays roughly geometrically
//! (each shot removes a share of what is left), so progress is shown on a log
//! scale from 1 down to the residual, and the time left is estimated from the
//! decay rate of ln(unshot) per shot over the last few seconds.

use super::interrupt;
use diffusor::solve::Progress;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// How much a command prints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Verbosity {
    /// Errors only.
    Quiet,
    /// A progress bar, warnings, a summary and per-phase timings.
    Normal,
    /// Also a line per decade of unshot power and the energy bookkeeping.
    Verbose,
}

/// The solve state at one moment.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    /// Seconds since the solve started.
    pub seconds: f64,
    /// Shots taken.
    pub shots: usize,
    /// ln(unshot fraction).
    pub ln_unshot: f64,
}

/// Rates and the time left, from two samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Shots per second between the samples.
    pub shots_per_second: f64,
    /// Seconds until the unshot fraction reaches the residual or the shot limit
    /// is reached, whichever is first; None while the fraction does not fall.
    pub seconds_left: Option<f64>,
}

/// Extrapolates the geometric decay seen between `old` and `now` to the
/// residual (given as its logarithm), capped at the shot limit.
pub fn estimate(old: Sample, now: Sample, ln_residual: f64, max_shots: usize) -> Option<Estimate> {
    let shots = now.shots.checked_sub(old.shots).filter(|&n| n > 0)? as f64;
    let seconds = now.seconds - old.seconds;
    if seconds <= 0.0 {
        return None;
    }
    let shots_per_second = shots / seconds;
    let decay_per_shot = (now.ln_unshot - old.ln_unshot) / shots;
    let to_limit = max_shots.saturating_sub(now.shots) as f64;
    let seconds_left = (decay_per_shot < 0.0 && decay_per_shot.is_finite()).then(|| {
        let to_residual = ((ln_residual - now.ln_unshot) / decay_per_shot).max(0.0);
        to_residual.min(to_limit) / shots_per_second
    });
    Some(Estimate {
        shots_per_second,
        seconds_left,
    })
}

/// A duration as "1h 02m", "3m 07s" or "12s".
pub fn human(seconds: f64) -> String {
    let s = seconds.round() as u64;
    match s {
        0..60 => format!("{s}s"),
        60..3600 => format!("{}m {:02}s", s / 60, s % 60),
        _ => format!("{}h {:02}m", s / 3600, s / 60 % 60),
    }
}

/// The observer of a solve: draws the bar and stops the solve on Ctrl-C.
pub struct SolveProgress {
    bar: ProgressBar,
    verbosity: Verbosity,
    start: Instant,
    last_draw: Option<Instant>,
    /// Samples of the last few seconds, oldest first.
    window: VecDeque<Sample>,
    ln_residual: f64,
    max_shots: usize,
    /// The next power of ten of the unshot fraction to report at -v (from 10⁰,
    /// so the first shot is reported: a sign the solve has started).
    next_decade: i32,
    told_interrupt: bool,
}

/// How far back the rate estimate looks.
const WINDOW: f64 = 5.0;
/// Bar positions from unshot = 1 (empty) to unshot = residual (full).
const STEPS: u64 = 1000;

impl SolveProgress {
    /// A bar for a solve that stops at `residual` or `max_shots`. Installs the
    /// Ctrl-C handler. The bar is drawn only when stderr is a terminal and not
    /// quiet.
    pub fn new(verbosity: Verbosity, residual: f64, max_shots: usize) -> Self {
        interrupt::install();
        let bar = if verbosity == Verbosity::Quiet {
            ProgressBar::hidden()
        } else {
            // indicatif hides a stderr target that is not a terminal.
            ProgressBar::with_draw_target(Some(STEPS), ProgressDrawTarget::stderr())
        };
        bar.set_style(
            ProgressStyle::with_template("solve [{bar:30}] {msg}")
                .expect("the template is valid")
                .progress_chars("=> "),
        );
        Self {
            bar,
            verbosity,
            start: Instant::now(),
            last_draw: None,
            window: VecDeque::new(),
            ln_residual: residual.ln(),
            max_shots,
            next_decade: 0,
            told_interrupt: false,
        }
    }

    /// Prints a line above the bar (or plainly when there is no bar).
    fn say(&self, line: String) {
        if self.bar.is_hidden() {
            eprintln!("{line}");
        } else {
            self.bar.println(line);
        }
    }

    /// Takes one shot's progress; returns false to stop the solve.
    pub fn observe(&mut self, p: &Progress) -> bool {
        let now = Sample {
            seconds: self.start.elapsed().as_secs_f64(),
            shots: p.shots,
            ln_unshot: p.unshot_fraction.max(f64::MIN_POSITIVE).ln(),
        };
        self.window.push_back(now);
        while self.window.len() > 2 && self.window[0].seconds < now.seconds - WINDOW {
            self.window.pop_front();
        }
        if self.verbosity >= Verbosity::Verbose {
            while p.unshot_fraction < 10f64.powi(self.next_decade) {
                self.say(format!(
                    "shot {}: unshot {:.4} % after {:.1} s",
                    p.shots,
                    100.0 * p.unshot_fraction,
                    now.seconds
                ));
                self.next_decade -= 1;
            }
        }
        if interrupt::requested() {
            if !self.told_interrupt && self.verbosity > Verbosity::Quiet {
                self.say(format!(
                    "interrupted: stopping after shot {}; writing this anytime result (Ctrl-C again to quit without writing)",
                    p.shots
                ));
            }
            self.told_interrupt = true;
            return false;
        }
        // Formatting costs more than a cheap shot: refresh ten times a second.
        let due = self
            .last_draw
            .is_none_or(|t| t.elapsed() >= Duration::from_millis(100));
        if due && !self.bar.is_hidden() {
            self.last_draw = Some(Instant::now());
            let done = (now.ln_unshot / self.ln_residual).clamp(0.0, 1.0);
            self.bar.set_position((done * STEPS as f64) as u64);
            let mut msg = format!(
                "unshot {:.3} % (stop at {} %), {} shots",
                100.0 * p.unshot_fraction,
                100.0 * p.residual,
                p.shots
            );
            if let Some(e) = estimate(self.window[0], now, self.ln_residual, self.max_shots) {
                msg += &format!(", {:.1} shots/s", e.shots_per_second);
                if let Some(s) = e.seconds_left {
                    msg += &format!(", ETA {}", human(s));
                }
            }
            self.bar.set_message(msg);
        }
        true
    }
}

impl Drop for SolveProgress {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(seconds: f64, shots: usize, unshot: f64) -> Sample {
        Sample {
            seconds,
            shots,
            ln_unshot: unshot.ln(),
        }
    }

    #[test]
    fn extrapolates_geometric_decay_to_the_residual() {
        // unshot = 0.9^n, 10 shots per second; the residual is 0.9^100.
        let (old, now) = (
            sample(1.0, 10, 0.9f64.powi(10)),
            sample(5.0, 50, 0.9f64.powi(50)),
        );
        let e = estimate(old, now, 100.0 * 0.9f64.ln(), 10_000).unwrap();
        assert!((e.shots_per_second - 10.0).abs() < 1e-9);
        assert!((e.seconds_left.unwrap() - 5.0).abs() < 1e-9, "{e:?}");
        // The shot limit comes first.
        let e = estimate(old, now, 100.0 * 0.9f64.ln(), 60).unwrap();
        assert!((e.seconds_left.unwrap() - 1.0).abs() < 1e-9, "{e:?}");
    }

    #[test]
    fn no_eta_without_decay_or_elapsed_shots() {
        let e = estimate(sample(0.0, 1, 0.5), sample(1.0, 2, 0.5), -7.0, 100).unwrap();
        assert_eq!(e.seconds_left, None);
        assert_eq!(
            estimate(sample(1.0, 2, 0.5), sample(1.0, 2, 0.4), -7.0, 100),
            None
        );
    }

    #[test]
    fn durations_read_naturally() {
        assert_eq!(human(12.4), "12s");
        assert_eq!(human(187.0), "3m 07s");
        assert_eq!(human(3720.0), "1h 02m");
    }
}
