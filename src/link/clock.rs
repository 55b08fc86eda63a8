//! Time for the streamer: the monotonic clock with absolute sleeping for the real thread, and a
//! simulated clock so that tests of the playback logic are deterministic.

use nix::time::{ClockId, ClockNanosleepFlags, clock_gettime, clock_nanosleep};
use std::collections::VecDeque;

/// A source of monotonic nanoseconds that can sleep until an absolute instant.
pub trait Clock: Send {
    /// Nanoseconds on this clock's own scale (only differences mean anything).
    fn now_ns(&self) -> u64;
    /// Returns once `now_ns() >= deadline_ns` (at once if the deadline has passed).
    fn sleep_until_ns(&mut self, deadline_ns: u64);
}

/// CLOCK_MONOTONIC with `clock_nanosleep(TIMER_ABSTIME)`: sleeping to absolute deadlines means an
/// overslept tick does not push the later ones back, so the schedule cannot drift.
///
/// With a spin margin the thread sleeps to `deadline - spin` and busy-waits the rest. On a kernel
/// without full preemption a woken thread waits until the CPU's current task leaves the kernel,
/// which can take milliseconds; a thread that is already running when the deadline comes does not
/// need that wake-up. It costs `spin / period` of a core.
#[derive(Copy, Clone, Debug, Default)]
pub struct MonotonicClock {
    spin_ns: u64,
}

impl MonotonicClock {
    pub const fn new() -> Self {
        MonotonicClock { spin_ns: 0 }
    }

    pub const fn with_spin(spin: std::time::Duration) -> Self {
        MonotonicClock {
            spin_ns: spin.as_nanos() as u64,
        }
    }
}

/// Nanoseconds of CLOCK_MONOTONIC (the scale of [`MonotonicClock`] and of the heartbeat).
pub fn monotonic_now_ns() -> u64 {
    // CLOCK_MONOTONIC cannot fail on Linux with a valid clock id.
    let now = clock_gettime(ClockId::CLOCK_MONOTONIC).expect("CLOCK_MONOTONIC is readable");
    now.tv_sec() as u64 * 1_000_000_000 + now.tv_nsec() as u64
}

impl Clock for MonotonicClock {
    fn now_ns(&self) -> u64 {
        monotonic_now_ns()
    }

    fn sleep_until_ns(&mut self, deadline_ns: u64) {
        let wake_ns = deadline_ns.saturating_sub(self.spin_ns);
        let request = nix::sys::time::TimeSpec::new(
            (wake_ns / 1_000_000_000) as _,
            (wake_ns % 1_000_000_000) as _,
        );
        // A signal interrupts the sleep with EINTR; sleeping again to the same absolute deadline
        // is exactly right.
        while let Err(nix::errno::Errno::EINTR) = clock_nanosleep(
            ClockId::CLOCK_MONOTONIC,
            ClockNanosleepFlags::TIMER_ABSTIME,
            &request,
        ) {}
        while self.spin_ns > 0 && monotonic_now_ns() < deadline_ns {
            std::hint::spin_loop();
        }
    }
}

/// A clock that only moves when slept on: each sleep jumps to the deadline, plus an optional
/// scripted oversleep per sleep (to simulate a late wake-up).
#[derive(Clone, Debug, Default)]
pub struct SimClock {
    now_ns: u64,
    oversleeps_ns: VecDeque<u64>,
}

impl SimClock {
    pub fn new(start_ns: u64) -> Self {
        SimClock {
            now_ns: start_ns,
            oversleeps_ns: VecDeque::new(),
        }
    }

    /// The next sleeps wake this much after their deadline, in order.
    pub fn oversleep(mut self, delays_ns: impl IntoIterator<Item = u64>) -> Self {
        self.oversleeps_ns.extend(delays_ns);
        self
    }
}

impl Clock for SimClock {
    fn now_ns(&self) -> u64 {
        self.now_ns
    }

    fn sleep_until_ns(&mut self, deadline_ns: u64) {
        let extra = self.oversleeps_ns.pop_front().unwrap_or(0);
        self.now_ns = self.now_ns.max(deadline_ns) + extra;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_sleep_reaches_its_absolute_deadline() {
        let mut clock = MonotonicClock::new();
        let deadline = clock.now_ns() + 2_000_000;
        clock.sleep_until_ns(deadline);
        assert!(clock.now_ns() >= deadline);
        let mut spinning = MonotonicClock::with_spin(std::time::Duration::from_millis(1));
        let deadline = spinning.now_ns() + 2_000_000;
        spinning.sleep_until_ns(deadline);
        assert!(spinning.now_ns() >= deadline);
        // A deadline in the past returns at once.
        clock.sleep_until_ns(deadline - 1_000_000);
    }

    #[test]
    fn sim_clock_jumps_to_deadlines_plus_scripted_oversleep() {
        let mut clock = SimClock::new(10).oversleep([5]);
        clock.sleep_until_ns(100);
        assert_eq!(clock.now_ns(), 105);
        clock.sleep_until_ns(50);
        assert_eq!(clock.now_ns(), 105);
    }
}
