//! The streaming loop does not allocate: a counting global allocator counts allocations made on
//! the streamer thread once it is running, while the loop plays the simulated robot and takes
//! over new gaits.

use gaitd::activation::Activation;
use gaitd::body::BodyPlan;
use gaitd::capabilities::Capabilities;
use gaitd::gait::{Gait, reference};
use gaitd::guard::GuardLimits;
use gaitd::link::settings::{ReconnectPolicy, StreamerSettings};
use gaitd::link::sim::SimRobot;
use gaitd::link::{LinkError, RobotDriver, Streamer};
use gaitd::model::Model;
use gaitd::published::DriverState;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

struct Counting;

static ON_STREAMER: AtomicU64 = AtomicU64::new(0);

thread_local! {
    static COUNT_HERE: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNT_HERE.with(|c| c.get()) {
            ON_STREAMER.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if COUNT_HERE.with(|c| c.get()) {
            ON_STREAMER.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// The simulated robot, switching on counting at its first write (on the streamer thread).
struct Counted(SimRobot);

impl RobotDriver for Counted {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn state(&self) -> DriverState {
        self.0.state()
    }
    fn write(&mut self, activation: Activation) -> Result<(), LinkError> {
        COUNT_HERE.with(|c| c.set(true));
        self.0.write(activation)
    }
    fn reconnect(&mut self) -> Result<(), LinkError> {
        self.0.reconnect()
    }
}

#[test]
fn the_streaming_loop_neither_allocates_nor_frees() {
    let model = Model::new(&Capabilities::defaults(BodyPlan::Six)).unwrap();
    let (robot, sim) = SimRobot::new(model);
    let settings = StreamerSettings {
        period: Duration::from_millis(2),
        late_threshold: Duration::from_millis(1),
        spin: Duration::ZERO,
        ..StreamerSettings::default()
    };
    let (mut sender, handle) = Streamer::spawn(
        &settings,
        ReconnectPolicy::default(),
        GuardLimits::default(),
        Counted(robot),
    )
    .unwrap();
    let wave = reference::wave();
    for round in 0..6 {
        let next: Gait = if round % 2 == 0 {
            reference::tripod()
        } else {
            wave.clone()
        };
        sender.publish(next).unwrap();
        std::thread::sleep(Duration::from_millis(40));
    }
    let stats = handle.stats();
    let allocations = ON_STREAMER.load(Ordering::Relaxed);
    handle.stop().unwrap();
    assert!(stats.ticks_sent > 50, "{stats:?}");
    assert!(stats.gait_switches >= 5, "{stats:?}");
    assert!(sim.snapshot().distance > 0.0);
    assert_eq!(allocations, 0, "the streamer thread allocated or freed");
}
