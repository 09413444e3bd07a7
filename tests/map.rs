//! Manipulability maps computed through the library: every reported number against forward
//! kinematics, the paper's singular states, the numerical IK and the closed form's full
//! solution set; the same map with one and two threads.

use std::path::Path;

use nalgebra::{Matrix6, Vector3};
use rp_planner::ik::{JointBounds, NumericalIkSettings, TILT_JOINT, closed_form_ik, fit_to_limits, numerical_ik, wrap_angle};
use rp_planner::kinematics::{Configuration, JointVector, rotation_from_euler_zyx};
use rp_planner::map::{BranchRule, ManipulabilityMap, MapDefinition, MapKind, PointOutcome, Unreachable, compute_map};
use rp_planner::problem::MapProblem;

/// A shipped map file with its grid coarsened to `columns × rows` over the same ranges.
fn shipped(name: &str, columns: usize, rows: usize) -> MapProblem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems").join("maps").join(name);
    let mut problem = MapProblem::from_file(&path).expect("shipped map file is valid");
    problem.map.horizontal.points = columns;
    problem.map.vertical.points = rows;
    problem
}

fn compute(problem: &MapProblem) -> ManipulabilityMap {
    compute_map(&problem.robot, &problem.map, &|_| {}).expect("map computes")
}

/// Grid value `k` of an axis from its range alone.
fn grid_value(min: f64, max: f64, points: usize, k: usize) -> f64 {
    min + (max - min) * k as f64 / (points - 1) as f64
}

/// The tool position, orientation and tilt the map asks for at `[i, j]`, rebuilt from the
/// definition's numbers (not through `MapDefinition::target`).
fn asked(definition: &MapDefinition, [i, j]: [usize; 2]) -> (Vector3<f64>, nalgebra::Rotation3<f64>, f64) {
    let (h, v) = (&definition.horizontal, &definition.vertical);
    let u = grid_value(h.min, h.max, h.points, i);
    let w = grid_value(v.min, v.max, v.points, j);
    match definition.kind {
        MapKind::Section { fixed, at, orientation: [a, b, g], tilt } => {
            let mut p = Vector3::zeros();
            let (first, second) = fixed.section_axes();
            p[fixed.index()] = at;
            p[first.index()] = u;
            p[second.index()] = w;
            (p, rotation_from_euler_zyx(a, b, g), tilt)
        }
        MapKind::JointOrientation { position, alpha, gamma } => {
            (position, rotation_from_euler_zyx(alpha, u.to_radians(), gamma), w.to_radians())
        }
    }
}

/// Every grid index pair, row by row.
fn grid(definition: &MapDefinition) -> impl Iterator<Item = [usize; 2]> {
    let (columns, rows) = (definition.horizontal.points, definition.vertical.points);
    (0..rows).flat_map(move |j| (0..columns).map(move |i| [i, j]))
}

/// σ_min as the square root of the smallest eigenvalue of J Jᵀ (a second method).
fn sigma_min_from_gram(configuration: &Configuration) -> f64 {
    let j = configuration.jacobian();
    let gram: Matrix6<f64> = j * j.transpose();
    gram.symmetric_eigenvalues().min().max(0.0).sqrt()
}

/// Checks every reachable point of `map` against forward kinematics at its joint vector.
fn check_points(problem: &MapProblem, map: &ManipulabilityMap) -> usize {
    let robot = &problem.robot;
    let mut reached = 0;
    for point in grid(&map.definition) {
        let Some(found) = map.at(point).reached() else { continue };
        reached += 1;
        let configuration = Configuration::new(&robot.chain, &found.q);
        assert_eq!(found.manipulability, configuration.manipulability(), "w at {point:?}");
        let sigma = sigma_min_from_gram(&configuration);
        assert!((found.sigma_min - sigma).abs() <= 1e-6 * (1.0 + sigma), "σ_min at {point:?}: {} vs {sigma}", found.sigma_min);
        let (position, rotation, tilt) = asked(&map.definition, point);
        let tool = configuration.frames().tool();
        assert!((tool.translation.vector - position).norm() <= 1e-9, "tool point at {point:?}: {} vs {position}", tool.translation.vector);
        assert!((tool.rotation.matrix() - rotation.matrix()).norm() <= 1e-9, "orientation at {point:?}");
        assert_eq!(found.q[TILT_JOINT], tilt, "tilt at {point:?}");
        assert!(robot.position_limit_violations(configuration.q_slice()).is_empty(), "limits at {point:?}");
    }
    reached
}

#[test]
fn every_reported_w_and_sigma_min_belong_to_a_joint_vector_that_reaches_the_grid_pose() {
    for (name, columns, rows) in [
        ("case1_xy_table_singular_y0.toml", 9, 9),
        ("case4_xz_y0_singular_on_z_axis.toml", 9, 6),
        ("case5_xy_table_large_w.toml", 9, 9),
        ("fig9_beta_tilt.toml", 9, 9),
    ] {
        let problem = shipped(name, columns, rows);
        let map = compute(&problem);
        let reached = check_points(&problem, &map);
        assert!(reached >= columns * rows / 2, "{name}: only {reached} points reached");
    }
}

#[test]
fn the_case_1_map_is_singular_along_y_0_in_state_2_and_nowhere_else() {
    // 17 × 17 over −8..8 in: a grid step of 1 in, with a row on Y = 0.
    let problem = shipped("case1_xy_table_singular_y0.toml", 17, 17);
    let map = compute(&problem);
    let robot = &problem.robot;
    let (mut on_line, mut off_line) = (0, 0);
    for point in grid(&map.definition) {
        let Some(found) = map.at(point).reached() else { continue };
        let y = grid_value(-8.0, 8.0, 17, point[1]);
        let configuration = Configuration::new(&robot.chain, &found.q);
        let states = robot.singular_states(&configuration).expect("the paper's chain");
        if y == 0.0 {
            on_line += 1;
            assert!(found.manipulability < 1e-9, "w = {} on Y = 0 at {point:?}", found.manipulability);
            assert!(states[1].at, "not in singular state 2 on Y = 0 at {point:?}: {:?}", states[1]);
        } else {
            off_line += 1;
            assert!(found.manipulability > map.singular_threshold, "w = {} off Y = 0 at {point:?}", found.manipulability);
            assert!(!states[1].at && !states[2].at, "singular off Y = 0 at {point:?}");
        }
    }
    assert!(on_line >= 10 && off_line >= 150, "{on_line} points on Y = 0, {off_line} off it");
}

#[test]
fn the_case_3_map_is_singular_at_the_origin_in_state_3_only() {
    let problem = shipped("case3_xy_table_singular_at_origin.toml", 9, 9);
    let map = compute(&problem);
    for point in grid(&map.definition) {
        let found = map.at(point).reached().expect("case 3 reaches the whole table");
        let configuration = Configuration::new(&problem.robot.chain, &found.q);
        let states = problem.robot.singular_states(&configuration).expect("the paper's chain");
        if point == [4, 4] {
            assert!(found.manipulability < 1e-9 && states[2].at, "origin: w = {}, {:?}", found.manipulability, states[2]);
        } else {
            assert!(found.manipulability > map.singular_threshold, "w = {} at {point:?}", found.manipulability);
        }
    }
}

/// Reachable and unreachable grid points of `map`.
fn split(map: &ManipulabilityMap) -> (Vec<[usize; 2]>, Vec<[usize; 2]>) {
    grid(&map.definition).partition(|&p| map.at(p).reached().is_some())
}

/// Whether the numerical IK (24 random starts) reaches the pose of `point` with the tilt, and
/// the table angle when given, held at the map's values.
fn numerically_reached(problem: &MapProblem, map: &ManipulabilityMap, point: [usize; 2], table_angle: Option<f64>) -> bool {
    let robot = &problem.robot;
    let (pose, tilt) = map.definition.target(point);
    let mut bounds = JointBounds::from_robot(robot).with_fixed(TILT_JOINT, tilt);
    if let Some(q1) = table_angle {
        bounds = bounds.with_fixed(0, q1);
    }
    let settings = NumericalIkSettings { seeds: 24, ..NumericalIkSettings::default() };
    numerical_ik(&robot.chain, &bounds, &pose, None, &settings).converged()
}

/// Up to `count` items spread over `items`.
fn sample<T: Copy>(items: &[T], count: usize) -> Vec<T> {
    items.iter().step_by(items.len().div_ceil(count).max(1)).copied().collect()
}

#[test]
fn out_of_reach_points_have_no_w_and_the_numerical_ik_does_not_reach_them_either() {
    // Case 5's orientation and tilt over X up to 40 in: the far side is out of reach.
    let mut problem = shipped("case5_xy_table_large_w.toml", 9, 9);
    problem.map.horizontal.max = 40.0;
    let map = compute(&problem);
    let (reachable, unreachable) = split(&map);
    assert!(unreachable.len() >= 10 && reachable.len() >= 30, "{} unreachable, {} reachable", unreachable.len(), reachable.len());
    for point in sample(&unreachable, 6) {
        assert!(matches!(map.at(point), PointOutcome::Unreachable(Unreachable::OutOfReach(_))), "{point:?}: {:?}", map.at(point));
        assert!(map.at(point).manipulability().is_none());
        assert!(!numerically_reached(&problem, &map, point, None), "the numerical IK reaches unreachable {point:?}");
    }
    // The same solver reaches points the map reports reached, so its failures above mean
    // something.
    for point in sample(&reachable, 4) {
        assert!(numerically_reached(&problem, &map, point, None), "the numerical IK misses reachable {point:?}");
    }
}

#[test]
fn points_a_family_reaches_only_at_other_table_angles_are_unreachable_and_say_so() {
    let problem = shipped("case1_xy_table_singular_y0.toml", 9, 9);
    let map = compute(&problem);
    let (reachable, unreachable) = split(&map);
    assert!(unreachable.len() >= 8, "{} unreachable", unreachable.len());
    for point in sample(&unreachable, 5) {
        assert!(matches!(map.at(point), PointOutcome::Unreachable(Unreachable::NotAtFamilyTableAngle)), "{point:?}: {:?}", map.at(point));
        // Out of reach with the table held at 0, as the map says, but reachable by turning it.
        assert!(!numerically_reached(&problem, &map, point, Some(0.0)), "reached at q1 = 0: {point:?}");
        assert!(numerically_reached(&problem, &map, point, None), "not reached at any table angle: {point:?}");
    }
    let clear: Vec<_> = reachable.into_iter().filter(|&p| map.at(p).manipulability().is_some_and(|w| w > 100.0)).collect();
    for point in sample(&clear, 3) {
        assert!(numerically_reached(&problem, &map, point, Some(0.0)), "the numerical IK misses reachable {point:?}");
    }
}

#[test]
fn a_degenerate_pose_family_is_taken_at_the_table_angle_the_map_names() {
    let problem = shipped("case1_xy_table_singular_y0.toml", 9, 9);
    assert_eq!(problem.map.family_table_angle, Some(0.0));
    let map = compute(&problem);
    let degenerate: Vec<_> = map.points.iter().filter_map(PointOutcome::reached).filter(|p| p.degenerate).collect();
    assert!(degenerate.len() >= 40, "{} degenerate points", degenerate.len());
    for point in degenerate {
        assert!(wrap_angle(point.q[0]).abs() < 1e-12, "q1 = {}", point.q[0]);
    }
}

#[test]
fn the_maximum_rule_reports_the_best_closed_form_solution_within_the_limits() {
    let problem = shipped("case5_xy_table_large_w.toml", 7, 7);
    let map = compute(&problem);
    let robot = &problem.robot;
    for point in grid(&map.definition) {
        let found = map.at(point).reached().expect("case 5 reaches the whole table");
        let (pose, tilt) = map.definition.target(point);
        let all = closed_form_ik(&robot.chain, &pose, tilt).expect("reachable");
        let best = all
            .solutions()
            .iter()
            .filter(|s| fit_to_limits(robot, &s.q, &s.q).is_ok())
            .map(|s| s.manipulability)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!((found.manipulability - best).abs() <= 1e-9 * best, "{point:?}: {} vs best {best}", found.manipulability);
    }
}

/// Joint distance with revolute differences taken the short way round (rad).
fn wrapped_distance(a: &JointVector, b: &JointVector, dof: usize) -> f64 {
    (0..dof).map(|k| wrap_angle(a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
}

/// Case 5 with the continuity rule, from the maximum-rule solution at the grid point `[5, 5]`.
fn continuous_case5(columns: usize, rows: usize) -> MapProblem {
    let mut problem = shipped("case5_xy_table_large_w.toml", columns, rows);
    let start = compute(&problem).at([5, 5]).reached().expect("reached").q;
    let mut reference = start;
    reference[3] += 0.05; // not exactly a solution: the nearest one is taken
    problem.map.branch = BranchRule::Continuous { reference: [5, 5], q: reference };
    problem
}

#[test]
fn the_continuity_rule_takes_at_each_point_the_solution_nearest_to_the_point_before_it() {
    let problem = continuous_case5(9, 7);
    let map = compute(&problem);
    check_points(&problem, &map);
    let BranchRule::Continuous { reference, q: reference_q } = map.definition.branch else { unreachable!() };
    let robot = &problem.robot;
    let dof = robot.dof();
    for point @ [i, j] in grid(&map.definition) {
        // The walk: the reference row outward from the reference point, then each column
        // outward from the reference row.
        let previous = if point == reference {
            reference_q
        } else {
            let before = if j == reference[1] {
                [if i > reference[0] { i - 1 } else { i + 1 }, j]
            } else {
                [i, if j > reference[1] { j - 1 } else { j + 1 }]
            };
            map.at(before).reached().expect("case 5 reaches the whole table").q
        };
        let found = map.at(point).reached().expect("case 5 reaches the whole table");
        let (pose, tilt) = map.definition.target(point);
        let all = closed_form_ik(&robot.chain, &pose, tilt).expect("reachable");
        let nearest = all.solutions().iter().map(|s| wrapped_distance(&s.q, &previous, dof)).fold(f64::INFINITY, f64::min);
        let distance = wrapped_distance(&found.q, &previous, dof);
        assert!(distance <= nearest + 1e-9, "{point:?}: {distance} from the point before, the nearest solution is {nearest}");
        // Revolute angles are unwrapped toward the point before, so the walk has no 2π jumps.
        assert!(((found.q - previous).rows(0, dof).norm() - distance).abs() < 1e-9, "{point:?} jumps by 2π");
    }
}

#[test]
fn a_map_is_the_same_with_one_and_with_two_threads() {
    for problem in [shipped("case1_xy_table_singular_y0.toml", 13, 11), shipped("fig9_beta_tilt.toml", 11, 9), continuous_case5(11, 9)] {
        let with = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
            pool.install(|| compute(&problem))
        };
        let (one, two) = (with(1), with(2));
        assert_eq!(one, two, "{}", problem.map.title);
    }
}

#[test]
fn progress_counts_every_point_once() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    for problem in [shipped("case5_xy_table_large_w.toml", 7, 5), continuous_case5(7, 6)] {
        let counted = AtomicUsize::new(0);
        compute_map(&problem.robot, &problem.map, &|n| {
            counted.fetch_add(n, Ordering::Relaxed);
        })
        .expect("map computes");
        assert_eq!(counted.into_inner(), problem.map.len(), "{}", problem.map.title);
    }
}

/// A shipped map file read with its `robot_file` replaced by `robot_file`, its grid coarsened.
fn shipped_with_robot(name: &str, robot_file: &str, columns: usize, rows: usize) -> MapProblem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems").join("maps").join(name);
    let text = std::fs::read_to_string(&path).expect("shipped");
    let replaced = text.replacen("robot_file = \"../rhino_xr3_positioner.toml\"", &format!("robot_file = \"{robot_file}\""), 1);
    assert_ne!(replaced, text, "{name} names the paper's DH robot");
    let mut problem = MapProblem::from_text(&replaced, rp_planner::problem::Origin::File(path)).expect("valid");
    problem.map.horizontal.points = columns;
    problem.map.vertical.points = rows;
    problem
}

#[test]
fn the_paper_cell_as_urdf_maps_like_the_dh_table() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems").join("maps");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("maps dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml") && std::fs::read_to_string(dir.join(n)).unwrap().contains("../rhino_xr3_positioner.toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 9, "{names:?}");
    let (mut compared, mut ties) = (0, 0);
    for name in &names {
        let dh = shipped(name, 11, 9);
        let urdf = shipped_with_robot(name, "../rhino_xr3_positioner_urdf.toml", 11, 9);
        assert!(urdf.robot.chain.dh_rows().is_none(), "a URDF chain");
        let (a, b) = (compute(&dh), compute(&urdf));
        assert_eq!(b.numerical_because, None, "{name}: the URDF cell is solved in closed form");
        for point in grid(&a.definition) {
            let (x, y) = (a.at(point), b.at(point));
            match (x.reached(), y.reached()) {
                (Some(x), Some(y)) => {
                    compared += 1;
                    assert!((x.manipulability - y.manipulability).abs() <= 1e-9 * x.manipulability.max(1.0), "{name} {point:?} w");
                    assert_eq!(x.degenerate, y.degenerate, "{name} {point:?}");
                    if (x.q - y.q).rows(0, 7).abs().max() <= 1e-9 {
                        assert!((x.sigma_min - y.sigma_min).abs() <= 1e-9 * x.sigma_min.max(1.0), "{name} {point:?} sigma_min");
                    } else {
                        // Two solutions of equal w (mirror images of the elbow, say): rounding
                        // picks one or the other. Both must be solutions of the map's pose.
                        ties += 1;
                        let (tool_x, tool_y) = (Configuration::new(&dh.robot.chain, &x.q), Configuration::new(&dh.robot.chain, &y.q));
                        let (tx, ty) = (tool_x.frames().tool().to_homogeneous(), tool_y.frames().tool().to_homogeneous());
                        assert!((tx - ty).abs().max() <= 1e-9, "{name} {point:?}: {:?} vs {:?}", x.q, y.q);
                    }
                }
                (None, None) => {
                    let label = |o: &PointOutcome| match o {
                        PointOutcome::Unreachable(u) => u.label(),
                        PointOutcome::Reachable(_) => "reachable",
                    };
                    assert_eq!(label(x), label(y), "{name} {point:?}");
                }
                _ => panic!("{name} {point:?}: {x:?} vs {y:?}"),
            }
        }
    }
    println!("{} maps, {compared} reached points, each equal for the URDF and the DH cell ({ties} ties of w broken the other way)", names.len());
}

/// `w = sqrt(det(J Jᵀ))` with `J` by central differences of forward kinematics (position
/// columns; the rotation columns from the difference of rotation matrices), a second method.
fn w_by_finite_differences(chain: &rp_planner::kinematics::Chain, q: &JointVector) -> f64 {
    use rp_planner::kinematics::forward_kinematics;
    let h = 1e-6;
    let n = chain.dof();
    let mut j = nalgebra::DMatrix::<f64>::zeros(6, n);
    for k in 0..n {
        let (mut plus, mut minus) = (*q, *q);
        plus[k] += h;
        minus[k] -= h;
        let (a, b) = (*forward_kinematics(chain, &plus).tool(), *forward_kinematics(chain, &minus).tool());
        let dp = (a.translation.vector - b.translation.vector) / (2.0 * h);
        // ω× = Ṙ Rᵀ.
        let r = forward_kinematics(chain, q).tool().rotation.matrix().to_owned();
        let omega = (a.rotation.matrix() - b.rotation.matrix()) / (2.0 * h) * r.transpose();
        let column = [dp.x, dp.y, dp.z, omega[(2, 1)], omega[(0, 2)], omega[(1, 0)]];
        for (row, value) in column.iter().enumerate() {
            j[(row, k)] = *value;
        }
    }
    (&j * j.transpose()).determinant().max(0.0).sqrt()
}

#[test]
fn a_map_on_the_ur10e_cell_is_solved_numerically_and_checked_independently() {
    let problem = shipped("ur10e_xy_table_torch_45.toml", 9, 9);
    let robot = &problem.robot;
    assert!(rp_planner::ik::ClosedForm::new(&robot.chain).is_err(), "not the paper's structure");
    let map = compute(&problem);
    assert!(map.numerical_because.as_deref().is_some_and(|r| r.contains("8 joints")), "{:?}", map.numerical_because);
    let reached = check_points(&problem, &map);
    assert!(reached >= 60, "{reached} of 81 reached");
    let (reachable, unreachable) = split(&map);
    for point in sample(&reachable, 6) {
        let found = map.at(point).reached().expect("reached");
        let w = w_by_finite_differences(&robot.chain, &found.q);
        assert!((found.manipulability - w).abs() <= 1e-5 * w, "{point:?}: w {} vs {w} by finite differences", found.manipulability);
        assert!(!found.degenerate, "the numerical IK does not detect families");
        // The maximum rule: no solution that independent starts (another generator seed, twice
        // as many, no climbing) find within the limits has a larger w than the map's, which
        // climbed each of its samples to the local maximum along the self-motion.
        let (pose, tilt) = map.definition.target(point);
        let bounds = JointBounds::from_robot(robot).with_fixed(TILT_JOINT, tilt);
        let settings = NumericalIkSettings { seeds: 48, random_seed: 0xfeed_5eed, ..NumericalIkSettings::default() };
        let others = rp_planner::ik::numerical_ik_solutions(&robot.chain, &bounds, &pose, &settings);
        assert!(!others.is_empty(), "{point:?}: independent starts reach it too");
        let best = others.iter().map(|o| Configuration::new(&robot.chain, &o.q).manipulability()).fold(0.0, f64::max);
        println!("{point:?}: map w {:.4e}, best of {} independent solutions {best:.4e}", found.manipulability, others.len());
        assert!(found.manipulability >= 0.99 * best, "{point:?}: map w {} below {best}", found.manipulability);
    }
    assert!(unreachable.len() <= 2, "{} of 81 not reached", unreachable.len());
    // Far out (2.3 to 3 m from the table axis) nothing reaches: no start, and no start of 200
    // from another generator either.
    let mut far = shipped("ur10e_xy_table_torch_45.toml", 4, 3);
    (far.map.horizontal.min, far.map.horizontal.max) = (2300.0, 3000.0);
    let far_map = compute(&far);
    let (reached_far, unreachable) = split(&far_map);
    assert!(reached_far.is_empty() && unreachable.len() == 12, "{reached_far:?}");
    let map = far_map;
    for point in sample(&unreachable, 4) {
        assert!(matches!(map.at(point), PointOutcome::Unreachable(Unreachable::NotFound)), "{point:?}: {:?}", map.at(point));
        let (pose, tilt) = map.definition.target(point);
        let bounds = JointBounds::from_robot(robot).with_fixed(TILT_JOINT, tilt);
        let settings = NumericalIkSettings { seeds: 200, random_seed: 0xfeed_5eed, ..NumericalIkSettings::default() };
        assert!(!numerical_ik(&robot.chain, &bounds, &pose, None, &settings).converged(), "{point:?} is reachable");
    }
    // Thread count: the same numbers.
    let with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        pool.install(|| compute(&problem))
    };
    assert_eq!(with(1), with(2));
}

#[test]
fn maps_of_chains_without_the_closed_form_refuse_what_needs_it() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems").join("maps").join("ur10e_xy_table_torch_45.toml");
    let text = std::fs::read_to_string(&path).expect("shipped");
    let with_family = text.replacen("branch = \"max_manipulability\"", "branch = \"max_manipulability\"\nfamily_table_angle = 0.0", 1);
    let error = MapProblem::from_text(&with_family, rp_planner::problem::Origin::File(path.clone())).expect_err("refused").to_string();
    assert!(error.contains("map.family_table_angle") && error.contains("8 joints"), "{error}");
}
