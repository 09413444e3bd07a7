//! Any text given to the problem-file parser and validator either yields a problem whose
//! numbers are all finite, or a typed error with a one-line message; it never panics.

#![no_main]

use libfuzzer_sys::fuzz_target;
use rp_planner::{Origin, Problem};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match Problem::from_text(text, Origin::Builtin("fuzz.toml")) {
        Ok(problem) => {
            let robot = &problem.robot;
            for joint in &robot.joints {
                let l = joint.limits;
                assert!(l.min < l.max && l.velocity > 0.0 && l.acceleration > 0.0 && l.jerk > 0.0);
            }
            // The kinematics of a validated robot are finite wherever its joints may go.
            let q: Vec<f64> = robot.joints.iter().map(|j| 0.5 * (j.limits.min + j.limits.max)).collect();
            let configuration = robot.configuration(&q).expect("joint count matches");
            let (w, gradient) = configuration.manipulability_and_gradient(&robot.chain);
            assert!(w.is_finite() && gradient.iter().all(|g| g.is_finite()));
        }
        Err(error) => {
            let message = error.to_string();
            assert!(!message.contains('\n'), "one-line message: {message:?}");
        }
    }
});
