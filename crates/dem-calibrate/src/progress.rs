//! Progress of long work: an indicatif bar on a terminal, plain log lines anywhere else.
//!
//! indicatif hides its bars when standard error is not a terminal, which left a Slurm log or a
//! piped run silent until the end (issue #31). A [`Meter`] draws the bar on a terminal and
//! otherwise writes a line — UTC time, phase, position of the total, percentage, elapsed, ETA and
//! the last message — at the first update, then at most every `PEANUT_LOG_INTERVAL` seconds
//! (default 30), and when it finishes. The ETA is extrapolated from the progress made since the
//! meter started, not from work that was already done (piles found in the store).

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};

/// A progress bar on a terminal, plain log lines elsewhere.
pub struct Meter {
    bar: ProgressBar,
    plain: Option<Mutex<PlainLog>>,
}

/// The state of the plain log lines.
struct PlainLog {
    phase: String,
    unit: &'static str,
    len: u64,
    position: u64,
    first_position: u64,
    message: String,
    started: Instant,
    last_line: Option<Instant>,
    every: Duration,
    finished: bool,
}

/// Whether progress goes to a terminal (and is drawn as bars).
pub fn on_terminal() -> bool {
    std::io::stderr().is_terminal()
}

/// The plain-line interval: `PEANUT_LOG_INTERVAL` seconds, 30 if unset or unreadable.
fn log_interval() -> Duration {
    std::env::var("PEANUT_LOG_INTERVAL")
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s >= 0.0)
        .map_or(Duration::from_secs(30), Duration::from_secs_f64)
}

impl Meter {
    /// A meter of `len` units (`unit`, e.g. "piles") for `phase`, drawn with the indicatif
    /// `template` on a terminal (an unreadable template falls back to indicatif's default).
    pub fn new(phase: &str, unit: &'static str, len: u64, template: &str) -> Self {
        Self::build(None, phase, unit, len, template)
    }

    /// As [`Meter::new`], one of several bars drawn together.
    pub fn in_group(
        group: &MultiProgress,
        phase: &str,
        unit: &'static str,
        len: u64,
        template: &str,
    ) -> Self {
        Self::build(Some(group), phase, unit, len, template)
    }

    fn build(
        group: Option<&MultiProgress>,
        phase: &str,
        unit: &'static str,
        len: u64,
        template: &str,
    ) -> Self {
        if !on_terminal() {
            let plain = PlainLog {
                phase: phase.to_owned(),
                unit,
                len,
                position: 0,
                first_position: 0,
                message: String::new(),
                started: Instant::now(),
                last_line: None,
                every: log_interval(),
                finished: false,
            };
            return Self { bar: ProgressBar::hidden(), plain: Some(Mutex::new(plain)) };
        }
        let style = ProgressStyle::with_template(template)
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> ");
        let bar = ProgressBar::new(len);
        let bar = match group {
            Some(group) => group.add(bar),
            None => bar,
        };
        bar.set_style(style);
        bar.set_prefix(phase.to_owned());
        Self { bar, plain: None }
    }

    /// Sets the position without a log line: work found done before the meter started.
    pub fn start_at(&self, position: u64) {
        self.bar.set_position(position);
        self.with_plain(|p| {
            p.position = position;
            p.first_position = position;
        });
    }

    /// Sets the position.
    pub fn set_position(&self, position: u64) {
        self.bar.set_position(position);
        self.with_plain(|p| {
            p.position = position;
            p.maybe_log(false);
        });
    }

    /// Advances by `n`.
    pub fn inc(&self, n: u64) {
        self.bar.inc(n);
        self.with_plain(|p| {
            p.position += n;
            p.maybe_log(false);
        });
    }

    /// Sets the message shown after the bar (and at the end of a plain line).
    pub fn set_message(&self, message: String) {
        self.with_plain(|p| p.message.clone_from(&message));
        self.bar.set_message(message);
    }

    /// Prints a line above the bar (on a terminal) or as it is (elsewhere).
    pub fn say(&self, line: &str) {
        if self.plain.is_some() {
            eprintln!("{line}");
        } else {
            self.bar.suspend(|| eprintln!("{line}"));
        }
    }

    /// Finishes: the bar stays drawn; a last plain line.
    pub fn finish(&self) {
        self.bar.finish();
        self.with_plain(|p| p.maybe_log(true));
    }

    /// Finishes and removes the bar; a last plain line.
    pub fn finish_and_clear(&self) {
        self.bar.finish_and_clear();
        self.with_plain(|p| p.maybe_log(true));
    }

    /// Leaves the bar where it stopped (an interruption); a last plain line.
    pub fn abandon(&self) {
        self.bar.abandon();
        self.with_plain(|p| p.maybe_log(true));
    }

    fn with_plain(&self, f: impl FnOnce(&mut PlainLog)) {
        if let Some(plain) = &self.plain
            && let Ok(mut plain) = plain.lock()
        {
            f(&mut plain);
        }
    }
}

impl PlainLog {
    /// Writes a line if one is due (the first, one per interval, or the last).
    fn maybe_log(&mut self, last: bool) {
        let now = Instant::now();
        let due = last || self.last_line.is_none_or(|t| now.duration_since(t) >= self.every);
        if !due {
            return;
        }
        self.last_line = Some(now);
        self.finished = last;
        eprintln!("{}", self.line(now));
    }

    fn line(&self, now: Instant) -> String {
        let elapsed = now.duration_since(self.started);
        let done = self.position.saturating_sub(self.first_position);
        let left = self.len.saturating_sub(self.position);
        let eta = if self.finished || left == 0 {
            "done".to_owned()
        } else if done > 0 {
            clock(elapsed.mul_f64(left as f64 / done as f64))
        } else {
            "?".to_owned()
        };
        let percent =
            if self.len > 0 { 100.0 * self.position as f64 / self.len as f64 } else { 100.0 };
        let mut line = format!(
            "{} {}: {}/{} {} ({percent:.0} %), elapsed {}, ETA {eta}",
            utc_now(),
            self.phase,
            self.position,
            self.len,
            self.unit,
            clock(elapsed)
        );
        if !self.message.is_empty() {
            line.push_str(" | ");
            line.push_str(&self.message);
        }
        line
    }
}

/// A duration as `H:MM:SS`.
fn clock(d: Duration) -> String {
    let s = d.as_secs();
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

/// The time now in UTC, `YYYY-MM-DD HH:MM:SS`.
fn utc_now() -> String {
    let secs = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, day_secs) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02}",
        day_secs / 3600,
        day_secs / 60 % 60,
        day_secs % 60
    )
}

/// The proleptic Gregorian date of a day count since 1970-01-01 (H. Hinnant's `civil_from_days`,
/// <https://howardhinnant.github.io/date_algorithms.html>).
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn days_become_dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(59), (1970, 3, 1));
        // 2000-02-29, a leap day of a century year divisible by 400.
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
        assert_eq!(civil_from_days(20_812), (2026, 12, 25));
    }

    #[test]
    fn a_plain_line_names_phase_position_and_eta() {
        let started = Instant::now();
        let log = PlainLog {
            phase: "piles".into(),
            unit: "piles",
            len: 23,
            position: 8,
            first_position: 3,
            message: "t = 0.4 s".into(),
            started,
            last_line: None,
            every: Duration::from_secs(30),
            finished: false,
        };
        // 5 piles in 100 s, 15 left: 300 s.
        let line = log.line(started + Duration::from_secs(100));
        assert!(line.contains("piles: 8/23 piles (35 %)"), "{line}");
        assert!(line.contains("elapsed 0:01:40, ETA 0:05:00 | t = 0.4 s"), "{line}");
    }
}
