// One configuration's gains cannot be used in another.
use hinged_quad::allocation::{AllocationSettings, QpSettings};
use hinged_quad::states::{ConfigAllocator, ConfigGains, FlightContext, FourArms, Sustained, Unfolded};
use hinged_quad::{Configuration, VehicleModel};

fn main() {
    let model = VehicleModel::<f64>::experimental();
    let allocator = ConfigAllocator::<f64, Unfolded>::new(
        &model,
        &AllocationSettings::default(),
        QpSettings::recommended(Configuration::Unfolded),
    )
    .unwrap();
    let four_arms_gains = ConfigGains::<f64, FourArms>::experimental();
    let _ = Sustained::<f64, Unfolded>::new(FlightContext::experimental(), allocator, four_arms_gains);
}
