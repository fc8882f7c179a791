//! Host-side analysis of a vehicle (`sec:vehicleAgility`, `sec:design` arm-angle section):
//! hover authority, the feasible command sets of `fig:feasInputs`, the arm-angle conditions,
//! and the report that `hinged-quad analyze` prints.

pub mod agility;
pub mod arm_angle;
pub mod feasible_set;
pub mod plot;
pub mod report;

pub use agility::{hover_agility, AxisRange, HoverAgility, HoverAuthority};
pub use arm_angle::{arm_angle_analysis, ArmAngleAnalysis, HoverConditions};
pub use feasible_set::{feasible_sets, FeasibleSets, Polygon};
pub use report::{analyze, AnalysisReport};
