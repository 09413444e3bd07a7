//! Manipulability maps: the distribution of `w` over a section of the work space (the paper's
//! §3-3 and Figs. 5–8) or over the tool angle β and the tilt at one tool point (Fig. 9).
//!
//! ```text
//! MapDefinition ─► compute_map: fixed-tilt IK at every grid point (closed form, or numerical
//!                  for chains without it), one solution
//!                  chosen by the branch rule, w and σ_min there ─► ManipulabilityMap
//!                                                          ├─► write_map_csv  (map.csv)
//!                                                          └─► render_map_svg (map.svg)
//! ```
//!
//! Units: positions in the robot's length unit, angles in the map file in degrees and inside
//! in rad, `w` in length³.

mod compute;
pub mod contour;
mod csv_output;
mod definition;
mod downhand;
mod plot;

pub use compute::{ManipulabilityMap, PointOutcome, ReachedPoint, Unreachable, compute_map};
pub use csv_output::{csv_header, write_map_csv};
pub use definition::{BranchRule, Coordinate, DEFAULT_SINGULAR_FRACTION, GridAxis, MapDefinition, MapKind, Quantity};
pub use downhand::{DownhandMap, DownhandPoint, DownhandReach, compute_downhand_map, render_downhand_svg, write_downhand_csv};
pub use plot::render_map_svg;
