//! `map.csv`: one row per grid point.

use std::io::Write;

use super::compute::{ManipulabilityMap, PointOutcome};
use super::definition::GridAxis;
use crate::error::{Error, Result};
use crate::output::csv_write_error;
use crate::kinematics::JointKind;
use crate::robot::Robot;

/// The header of `map.csv`: the two map coordinates with their unit (`x_in, y_in` or
/// `beta_deg, tilt_deg`), `q1_rad … qn_rad` (length unit for prismatic joints),
/// `manipulability` (length³), `sigma_min`, `reachable`, `degenerate`, `status`.
pub fn csv_header(map: &ManipulabilityMap, robot: &Robot) -> Vec<String> {
    let unit = robot.length_unit.symbol();
    let axis_column = |axis: &GridAxis| {
        format!("{}_{}", axis.quantity.name(), if axis.quantity.is_angle() { "deg" } else { unit })
    };
    let mut header = vec![axis_column(&map.definition.horizontal), axis_column(&map.definition.vertical)];
    header.extend(robot.joints.iter().enumerate().map(|(i, joint)| {
        let joint_unit = match joint.kind {
            JointKind::Revolute => "rad",
            JointKind::Prismatic => unit,
        };
        format!("q{}_{joint_unit}", i + 1)
    }));
    header.extend(["manipulability", "sigma_min", "reachable", "degenerate", "status"].map(String::from));
    header
}

/// Writes `map` as CSV, row by row of the grid (the horizontal coordinate varying fastest).
/// An unreachable point has empty joint, manipulability and σ_min fields. A non-finite value
/// is an [`Error::NonFinite`] naming the point (its row index) and the column.
pub fn write_map_csv(map: &ManipulabilityMap, robot: &Robot, out: &mut dyn Write) -> Result<()> {
    let header = csv_header(map, robot);
    let write_error = csv_write_error("map CSV");
    let mut writer = csv::Writer::from_writer(out);
    writer.write_record(&header).map_err(write_error)?;
    let (horizontal, vertical) = (&map.definition.horizontal, &map.definition.vertical);
    let n = robot.dof();
    let mut row: Vec<String> = Vec::with_capacity(header.len());
    for (index, outcome) in map.points.iter().enumerate() {
        row.clear();
        let (i, j) = (index % horizontal.points, index / horizontal.points);
        row.push(horizontal.value(i).to_string());
        row.push(vertical.value(j).to_string());
        match outcome {
            PointOutcome::Reachable(point) => {
                let numbers = point.q.iter().take(n).copied().chain([point.manipulability, point.sigma_min]);
                for (column, value) in numbers.enumerate() {
                    if !value.is_finite() {
                        return Err(Error::NonFinite { step: index, what: header[column + 2].clone() });
                    }
                    row.push(value.to_string());
                }
                row.extend([String::from("true"), point.degenerate.to_string(), String::from("reachable")]);
            }
            PointOutcome::Unreachable(why) => {
                row.extend(std::iter::repeat_n(String::new(), n + 2));
                row.extend([String::from("false"), String::from("false"), why.label().to_string()]);
            }
        }
        writer.write_record(&row).map_err(write_error)?;
    }
    writer.flush().map_err(|source| Error::Write { what: "map CSV", source })?;
    Ok(())
}
