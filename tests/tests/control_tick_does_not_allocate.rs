//! The 1 kHz tick never allocates: after start-up, running the loop (commands in from a queue
//! and an in-loop source, controller, supervisor, physics, telemetry out) makes no heap
//! allocation at all. Counted by a global allocator on this test's thread.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use nalgebra::Translation3;
use robot_bridge::{Command, Gains, LoopConfig, LoopIo, Robot, TelemetryRing, runtime};
use studio_server::drive::GoalTour;

struct Counting;

thread_local! {
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator unchanged; only counts calls on this thread.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|a| a.set(a.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new: usize) -> *mut u8 {
        ALLOCS.with(|a| a.set(a.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCS.with(|a| a.get())
}

#[test]
fn the_loop_makes_no_allocation_per_tick() {
    let mut cell = studio_tests::cell("contact_surface.xml");
    // A snapshot viewer makes the tick publish its joint positions too.
    let _viewer = cell.viewer();
    let start = cell.state().base_from_ee;
    // A tour that also dips into the surface (contacts), and external commands via the queue.
    let mut tour = GoalTour::new(
        vec![
            Translation3::new(0.05, 0.0, 0.0) * start,
            Translation3::new(0.0, 0.0, -0.05) * start,
            Translation3::new(0.0, 0.0, -0.05) * start,
        ],
        Gains::TABLE_I,
        0.7,
    );
    let ring = TelemetryRing::new(512);
    let (mut producer, mut consumer) = robot_bridge::runtime::command_queue();
    let cfg = LoopConfig {
        max_ticks: Some(200),
        ..LoopConfig::default()
    };
    // Warm-up: first calls may size internal buffers.
    runtime::run(
        &mut cell,
        Some(&mut tour),
        &cfg,
        LoopIo {
            commands: Some(&mut consumer),
            telemetry: Some(&ring),
            ..LoopIo::default()
        },
    );
    producer
        .push(Command::Gripper { g: 0.5 })
        .expect("queue has room");
    let before = allocations();
    let cfg = LoopConfig {
        max_ticks: Some(1800),
        ..LoopConfig::default()
    };
    let report = runtime::run(
        &mut cell,
        Some(&mut tour),
        &cfg,
        LoopIo {
            commands: Some(&mut consumer),
            telemetry: Some(&ring),
            ..LoopIo::default()
        },
    );
    let during = allocations() - before;
    assert_eq!(report.ticks, 1800);
    assert!(cell.state().wrench_base[2] > 1.0, "the run reached contact");
    assert_eq!(during, 0, "{during} allocations in 1800 ticks");
}

/// Swapping the in-loop source (a live cell's guiding, demonstration, executor…) allocates
/// nothing on the loop's thread either: sources arrive boxed from the controller's side, and
/// leave to be freed there.
#[test]
fn swapping_the_in_loop_source_makes_no_allocation() {
    let mut cell = studio_tests::cell("contact_surface.xml");
    let start = cell.state().base_from_ee;
    let tour = |dx: f64| {
        Box::new(GoalTour::new(
            vec![Translation3::new(dx, 0.0, 0.0) * start, start],
            Gains::TABLE_I,
            0.3,
        ))
    };
    let (mut switch, mut control) = robot_bridge::source_switch(10);
    let stretch = |cell: &mut robot_bridge::SimCell, switch: &mut robot_bridge::SourceSwitch| {
        let cfg = LoopConfig {
            max_ticks: Some(300),
            ..LoopConfig::default()
        };
        runtime::run(cell, Some(switch), &cfg, LoopIo::default())
    };
    // Warm-up with a source running.
    assert!(control.start(1, tour(0.03)).is_ok());
    stretch(&mut cell, &mut switch);
    assert_eq!(control.active(), Some(1));
    // Boxed here, before counting: what the controller's side does.
    let (second, third) = (tour(-0.03), tour(0.02));
    let before = allocations();
    assert!(control.start(2, second).is_ok());
    stretch(&mut cell, &mut switch);
    assert!(control.start(3, third).is_ok());
    stretch(&mut cell, &mut switch);
    assert!(control.stop());
    stretch(&mut cell, &mut switch);
    let during = allocations() - before;
    assert_eq!(during, 0, "{during} allocations across three swaps");
    let back: Vec<_> = std::iter::from_fn(|| control.retired())
        .map(|r| (r.id, r.why))
        .collect();
    use robot_bridge::Retirement::{Replaced, Stopped};
    assert_eq!(back, vec![(1, Replaced), (2, Replaced), (3, Stopped)]);
    assert_eq!(control.active(), None);
}
