//! The smoothed trajectory as CSV rows:
//! `t_s, q1_rad … qn_rad, qd1_rad_s … qdn_rad_s, qdd1_rad_s2 … qddn_rad_s2, seam_deviation_<unit>,
//! path_t_s`.

use std::io::Write;

use super::SmoothedTrajectory;
use crate::error::{Error, Result};
use crate::output::csv_write_error;
use crate::units::LengthUnit;

/// The header of the smoothed CSV for `dof` joints, seam deviation in `unit`.
pub fn smoothed_csv_header(dof: usize, unit: LengthUnit) -> Vec<String> {
    let mut header = vec!["t_s".to_string()];
    header.extend((1..=dof).map(|j| format!("q{j}_rad")));
    header.extend((1..=dof).map(|j| format!("qd{j}_rad_s")));
    header.extend((1..=dof).map(|j| format!("qdd{j}_rad_s2")));
    header.push(format!("seam_deviation_{}", unit.symbol()));
    header.push("path_t_s".to_string());
    header
}

/// Writes `trajectory` as CSV to `writer`, one row per sample, with `seam_deviation` (one per
/// sample, in `unit`, see [`super::SmoothingMetrics::seam_deviation`]) and the raw time of the
/// sample's path point ([`super::SmoothedSample::path_time`], s) as the last columns.
/// Numbers are written in Rust's shortest round-trip form, so reading them back gives the same
/// `f64`.
///
/// Fails when `seam_deviation` does not have one value per sample, or on a write error.
pub fn write_smoothed_csv<W: Write>(
    writer: W,
    trajectory: &SmoothedTrajectory,
    seam_deviation: &[f64],
    unit: LengthUnit,
) -> Result<()> {
    if seam_deviation.len() != trajectory.samples.len() {
        return Err(Error::SizeMismatch {
            what: "seam deviation column",
            input: seam_deviation.len(),
            required: trajectory.samples.len(),
        });
    }
    let dof = trajectory.dof;
    let mut csv = csv::Writer::from_writer(writer);
    let write_error = csv_write_error("smoothed CSV");
    csv.write_record(smoothed_csv_header(dof, unit)).map_err(write_error)?;
    let mut row: Vec<String> = Vec::with_capacity(3 * dof + 3);
    for (sample, deviation) in trajectory.samples.iter().zip(seam_deviation) {
        row.clear();
        row.push(sample.t.to_string());
        for values in [&sample.q, &sample.qd, &sample.qdd] {
            row.extend(values.iter().take(dof).map(f64::to_string));
        }
        row.push(deviation.to_string());
        row.push(sample.path_time.to_string());
        csv.write_record(&row).map_err(write_error)?;
    }
    csv.flush().map_err(|source| Error::Write { what: "smoothed CSV", source })?;
    Ok(())
}
