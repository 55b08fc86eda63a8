//! The learner's CPU budget as pure arithmetic: given how long each generation took, when and how
//! long to sleep so that the CGA uses at most a share of one core and at most a number of
//! generations per second. Time comes in as durations; the daemon's thread does the sleeping.

use std::time::Duration;

/// Work is accumulated into slices of about this length before sleeping, so the learner sleeps a
/// few times a second, not after every 50-microsecond generation.
pub const SLICE: Duration = Duration::from_millis(20);

#[derive(Clone, Debug)]
pub struct Pacer {
    share: f64,
    min_interval: Option<Duration>,
    worked: Duration,
    steps: u32,
}

impl Pacer {
    /// `share` in (0, 1]; `max_per_second` > 0 when set (the config validates both).
    pub fn new(share: f64, max_per_second: Option<f64>) -> Pacer {
        Pacer {
            share,
            min_interval: max_per_second.map(|rate| Duration::from_secs_f64(1.0 / rate)),
            worked: Duration::ZERO,
            steps: 0,
        }
    }

    /// Records one step that cost `took` (the learner charges its thread's CPU time since the
    /// last step, so everything it does counts); returns how long to sleep now, if at all.
    pub fn after_step(&mut self, took: Duration) -> Option<Duration> {
        self.worked += took;
        self.steps += 1;
        let by_rate = self.min_interval.map(|interval| interval * self.steps);
        let slice_full = self.worked >= SLICE || by_rate.is_some_and(|wall| wall >= SLICE);
        if !slice_full {
            return None;
        }
        // Wall time this slice must take: the work stretched by the share, or the rate's interval.
        let by_share = self.worked.div_f64(self.share);
        let wall = by_rate.map_or(by_share, |rate_wall| rate_wall.max(by_share));
        let sleep = wall.saturating_sub(self.worked);
        self.worked = Duration::ZERO;
        self.steps = 0;
        (!sleep.is_zero()).then_some(sleep)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn simulate(pacer: &mut Pacer, step: Duration, steps: u32) -> (Duration, Duration) {
        let (mut work, mut sleep) = (Duration::ZERO, Duration::ZERO);
        for _ in 0..steps {
            work += step;
            if let Some(s) = pacer.after_step(step) {
                sleep += s;
            }
        }
        (work, sleep)
    }

    #[test]
    fn half_a_core_sleeps_as_long_as_it_works() {
        let mut pacer = Pacer::new(0.5, None);
        let (work, sleep) = simulate(&mut pacer, Duration::from_micros(50), 4000);
        assert_eq!(work, Duration::from_millis(200));
        assert_eq!(sleep, Duration::from_millis(200));
    }

    #[test]
    fn a_full_core_never_sleeps() {
        let mut pacer = Pacer::new(1.0, None);
        assert_eq!(
            simulate(&mut pacer, Duration::from_micros(50), 4000).1,
            Duration::ZERO
        );
    }

    #[test]
    fn a_rate_cap_spaces_generations() {
        // 100 generations per second of 1 ms work each: 9 ms of sleep per generation.
        let mut pacer = Pacer::new(1.0, Some(100.0));
        let (work, sleep) = simulate(&mut pacer, Duration::from_millis(1), 100);
        assert_eq!(work + sleep, Duration::from_secs(1));
    }
}
