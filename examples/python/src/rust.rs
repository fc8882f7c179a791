//! Every item of the `hinged-quad` library the bindings use, imported in this one place: a
//! move of the library's modules (e.g. the host tools under their own path) changes only
//! these lines.

pub use hinged_quad::allocation::{
    method, Allocation, AllocationError, AllocationProblem, AllocationSettings, Allocator,
    AnyAllocator, ArmSet, AxisSet, ConstraintSet, FoldingOffsets, Method, QpSettings, Status,
    Termination,
};
pub use hinged_quad::analysis::analyze as analysis_report;
pub use hinged_quad::arm_swing::HingeState;
pub use hinged_quad::certificate::checker::check_certificate_text;
pub use hinged_quad::certificate::design::certify_design;
pub use hinged_quad::certificate::document::CheckError;
pub use hinged_quad::certificate::exact_model::ExactParams;
pub use hinged_quad::comparison::campaign::report::{
    campaign_json, read_shard, write_campaign_report,
};
pub use hinged_quad::comparison::campaign::{
    merge as merge_shards, run_campaign, Campaign, CampaignOutput, Shard, ShardFile, TimingRecord,
};
pub use hinged_quad::comparison::{
    plan as comparison_plan, run_all as run_comparison, ComparisonVehicle, Flyer, RunResult,
    RunSettings, Sample,
};
pub use hinged_quad::control::{yaw_of, PositionSetpoint, VehicleState};
pub use hinged_quad::folding_bounds::ForceModel;
pub use hinged_quad::scenario::{Action, Scenario};
pub use hinged_quad::simulation::{
    stop_angles, MultibodyModel, SimState, Simulator, SimulatorSettings,
};
pub use hinged_quad::states::{
    ContextError, ControlFault, ControlOutput, FlightContext, FlightState, IllegalTransition,
};
pub use hinged_quad::testing::{
    benchmark_requests, check_finite, check_folding_bounds_with, check_thrust_bounds, request_for,
    RequestKind,
};
pub use hinged_quad::vehicle::Shape;
pub use hinged_quad::vehicle_file::{
    load_vehicle, parse_vehicle, to_toml, Vehicle, VehicleFileError,
};
pub use hinged_quad::{
    Configuration, FoldingBoundSettings, InertiaFinding, ModelError, ParameterError, VehicleModel,
    VehicleParams,
};
