//! The closed-form and numerical IK paths do not touch the heap once their output buffer
//! exists: counted with a global allocator (one test per binary, so no other thread counts).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::Vector3;
use rp_planner::ik::{ClosedForm, IkSolutions, JointBounds, NumericalIkSettings, TILT_JOINT, numerical_ik};
use rp_planner::kinematics::forward_kinematics;
use rp_planner::Pose;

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
fn inverse_kinematics_does_not_allocate_per_pose() {
    let robot = common::paper_robot();
    let chain = &robot.chain;
    let mut rng = common::rng(51);
    let poses: Vec<(Pose, f64)> = (0..64)
        .map(|_| {
            let q = common::random_q(&mut rng, 7, 3.0);
            (Pose::from_frame(forward_kinematics(chain, &q).tool()), q[TILT_JOINT])
        })
        .collect();
    let degenerate = Pose::from_position_euler(Vector3::new(4.0, 4.0, 2.0), 0.0, 0.0, 0.0);
    let solver = ClosedForm::new(chain).expect("applies");
    let mut solutions = IkSolutions::new();
    // The first degenerate solve grows the family's buffer; later ones reuse it.
    solver.solve_into(&degenerate, 0.0, &mut solutions).expect("reachable");
    let settings = NumericalIkSettings::default();
    let bounds: Vec<JointBounds> =
        poses.iter().map(|(_, tilt)| JointBounds::from_robot(&robot).with_fixed(TILT_JOINT, *tilt)).collect();

    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let mut count = 0;
    for ((pose, tilt), bounds) in poses.iter().zip(&bounds) {
        solver.solve_into(pose, *tilt, &mut solutions).expect("reachable");
        count += solutions.solutions().len();
        count += usize::from(numerical_ik(chain, bounds, pose, None, &settings).converged());
    }
    solver.solve_into(&degenerate, 0.0, &mut solutions).expect("reachable");
    count += solutions.solutions().len();
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert!(count > 64 * 3);
    assert_eq!(after - before, 0, "heap allocations in the IK path");
}
