//! The per-step kinematics path does not touch the heap: counted with a global allocator.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use rp_planner::kinematics::Configuration;

struct CountingAllocator;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn kinematics_jacobian_gradient_and_singular_values_do_not_allocate() {
    let robot = common::paper_robot();
    let chain = &robot.chain;
    let mut rng = common::rng(31);
    // Include near-singular configurations, which take the SVD path of the gradient.
    let configurations: Vec<_> = (0..64)
        .map(|i| common::random_q(&mut rng, 7, if i % 2 == 0 { 3.0 } else { 1e-6 }))
        .collect();
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let mut sink = 0.0;
    for q in &configurations {
        let configuration = Configuration::new(chain, q);
        let (w, gradient) = configuration.manipulability_and_gradient(chain);
        let sigma = configuration.singular_values();
        sink += w + gradient[2] + sigma.smallest() + configuration.manipulability();
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert!(sink.is_finite());
    assert_eq!(after - before, 0, "heap allocations in the kinematics path");
}
