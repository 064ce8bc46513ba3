//! A funnel pour's speed by phase, for our runs and LIGGGHTS's alike (issue #32).
//!
//! Two phases: the **pour**, until every body of the deck is inserted (the stream from the
//! insertion region through the funnel, the heap growing), and the **settle**, the rest (the
//! funnel draining and the heap coming to rest). Each phase reports its steps, its wall time
//! and its sphere-steps (steps × spheres in the world, summed over intervals with the count at
//! each interval's end), so that the codes compare per step and per unit of work.
//!
//! - Ours: [`Timeline`] is fed the run's progress reports; an interval belongs to the pour when
//!   insertion was not complete at its start. The wall time includes everything the run does
//!   between two reports (its output too).
//! - LIGGGHTS: [`liggghts_speed`] reads the screen of `in.aor`, whose loop runs chunks of steps,
//!   each ending with a `Loop time of X on P procs for N steps with A atoms` line and the deck's
//!   `CHECK t=… inserted=I …` line; a chunk belongs to the pour when the previous CHECK showed
//!   fewer bodies inserted than the last one. Loop times leave out LIGGGHTS's set-up (reading
//!   the meshes), which ours counts: a few tenths of a second in a run of minutes.

use std::time::Instant;

use dem_integrator::scenario::Progress;
use serde::{Deserialize, Serialize};
use statrs::statistics::{Data, OrderStatistics};

/// The median of repeated speed figures (statrs: the mean of the middle two for an even count);
/// `None` for none. Every speed report (`bench-pour`, `bench-pile`, `liggghts-aor`) takes its
/// medians here.
pub fn median(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let values: Vec<f64> = values.into_iter().collect();
    (!values.is_empty()).then(|| Data::new(values).median())
}

/// One phase's work and wall time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseSpeed {
    /// Steps taken.
    pub steps: u64,
    /// Wall time (s).
    pub wall_s: f64,
    /// Steps × spheres in the world.
    pub sphere_steps: f64,
}

impl PhaseSpeed {
    /// Steps per second of wall time (`None` without time).
    pub fn steps_per_s(&self) -> Option<f64> {
        (self.wall_s > 0.0).then(|| self.steps as f64 / self.wall_s)
    }

    /// Sphere-steps per second of wall time.
    pub fn sphere_steps_per_s(&self) -> Option<f64> {
        (self.wall_s > 0.0).then(|| self.sphere_steps / self.wall_s)
    }

    fn add(&mut self, steps: u64, wall_s: f64, spheres: usize) {
        self.steps += steps;
        self.wall_s += wall_s;
        self.sphere_steps += steps as f64 * spheres as f64;
    }

    /// The two phases together.
    pub fn plus(&self, other: &PhaseSpeed) -> PhaseSpeed {
        PhaseSpeed {
            steps: self.steps + other.steps,
            wall_s: self.wall_s + other.wall_s,
            sphere_steps: self.sphere_steps + other.sphere_steps,
        }
    }
}

/// A pour's speed by phase.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PourSpeed {
    /// Until every body is inserted.
    pub pour: PhaseSpeed,
    /// The rest: draining and settling.
    pub settle: PhaseSpeed,
}

impl PourSpeed {
    /// Both phases.
    pub fn whole(&self) -> PhaseSpeed {
        self.pour.plus(&self.settle)
    }

    /// The pour, the settle and the whole run, with their names.
    pub fn phases(&self) -> [(&'static str, PhaseSpeed); 3] {
        [("pour", self.pour), ("settle", self.settle), ("whole run", self.whole())]
    }
}

/// Our run's speed, built from its progress reports.
#[derive(Debug)]
pub struct Timeline {
    last_time: f64,
    last_wall: Instant,
    inserted_all: bool,
    speed: PourSpeed,
}

impl Timeline {
    /// A timeline whose clock starts now, at simulated time 0.
    pub fn start() -> Self {
        Self {
            last_time: 0.0,
            last_wall: Instant::now(),
            inserted_all: false,
            speed: PourSpeed::default(),
        }
    }

    /// Adds the interval since the last report.
    pub fn record(&mut self, p: &Progress) {
        let now = Instant::now();
        let steps = if p.time_step > 0.0 {
            ((p.time - self.last_time) / p.time_step).round().max(0.0) as u64
        } else {
            0
        };
        let phase = if self.inserted_all { &mut self.speed.settle } else { &mut self.speed.pour };
        phase.add(steps, (now - self.last_wall).as_secs_f64(), p.spheres);
        self.last_time = p.time;
        self.last_wall = now;
        self.inserted_all = p.inserted.0 >= p.inserted.1;
    }

    /// The speed so far.
    pub fn speed(&self) -> PourSpeed {
        self.speed
    }
}

/// LIGGGHTS's speed by phase from the screen output of `in.aor` (`None` when it has no chunk
/// followed by a CHECK line).
pub fn liggghts_speed(screen: &str) -> Option<PourSpeed> {
    // (loop seconds, steps, atoms, inserted at the chunk's end)
    let mut chunks: Vec<(f64, u64, usize, u64)> = Vec::new();
    let mut pending: Option<(f64, u64, usize)> = None;
    for line in screen.lines() {
        if let Some(rest) = line.strip_prefix("Loop time of ") {
            pending = parse_loop_line(rest);
        } else if let Some(rest) = line.strip_prefix("CHECK ") {
            let inserted = rest
                .split_whitespace()
                .find_map(|w| w.strip_prefix("inserted="))
                .and_then(|v| v.parse::<f64>().ok());
            if let (Some((wall, steps, atoms)), Some(inserted)) = (pending.take(), inserted) {
                chunks.push((wall, steps, atoms, inserted as u64));
            }
        }
    }
    let total = chunks.iter().map(|c| c.3).max()?;
    let mut speed = PourSpeed::default();
    let mut inserted_before = 0;
    for (wall, steps, atoms, inserted) in chunks {
        let phase = if inserted_before < total { &mut speed.pour } else { &mut speed.settle };
        phase.add(steps, wall, atoms);
        inserted_before = inserted;
    }
    Some(speed)
}

/// `X on P procs for N steps with A atoms…` → (X, N, A).
fn parse_loop_line(rest: &str) -> Option<(f64, u64, usize)> {
    let words: Vec<&str> = rest.split_whitespace().collect();
    let wall = words.first()?.parse().ok()?;
    let after = |key: &str| words.iter().position(|w| *w == key).and_then(|i| words.get(i + 1));
    let steps = after("for")?.parse().ok()?;
    let atoms = after("with")?.parse().ok()?;
    Some((wall, steps, atoms))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn liggghts_chunks_are_split_where_insertion_ends() {
        let screen = "\
Loop time of 0.5 on 1 procs for 10000 steps with 150 atoms, finish time x
CHECK t=0.1 inserted=150 in_funnel=150 on_plate=0 vrms=0.5
Loop time of 1.5 on 1 procs for 10000 steps with 300 atoms, finish time x
CHECK t=0.2 inserted=300 in_funnel=250 on_plate=0 vrms=0.5
Loop time of 2 on 1 procs for 10000 steps with 290 atoms, finish time x
CHECK t=0.3 inserted=300 in_funnel=0 on_plate=290 vrms=0.1
Loop time of 9 on 1 procs for 5 steps with 1 atoms
";
        let s = liggghts_speed(screen).unwrap();
        assert_eq!(s.pour, PhaseSpeed { steps: 20_000, wall_s: 2.0, sphere_steps: 4.5e6 });
        assert_eq!(s.settle, PhaseSpeed { steps: 10_000, wall_s: 2.0, sphere_steps: 2.9e6 });
        assert_eq!(s.whole().steps_per_s(), Some(7500.0));
        assert_eq!(liggghts_speed("no loop here"), None);
    }

    #[test]
    fn our_intervals_count_steps_from_the_simulated_time() {
        let mut t = Timeline::start();
        let report = |time: f64, inserted: u64| Progress {
            time,
            max_time: 1.0,
            bodies: 10,
            spheres: 20,
            contacts: 0,
            inserted: (inserted, 10),
            rms_speed: 0.0,
            time_step: 1e-5,
        };
        t.record(&report(0.01, 5));
        t.record(&report(0.02, 10));
        t.record(&report(0.03, 10));
        let s = t.speed();
        assert_eq!(s.pour.steps, 2000);
        assert_eq!(s.settle.steps, 1000);
        assert_eq!(s.pour.sphere_steps, 40_000.0);
        assert!(s.whole().wall_s >= 0.0);
    }
}
