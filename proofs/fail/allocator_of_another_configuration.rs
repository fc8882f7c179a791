// One configuration's allocator cannot be used in another.
use hinged_quad::allocation::{AllocationSettings, QpSettings};
use hinged_quad::states::{ConfigAllocator, ConfigGains, FlightContext, Sustained, TwoArms13, TwoArms24};
use hinged_quad::{Configuration, VehicleModel};

fn main() {
    let model = VehicleModel::<f64>::experimental();
    let mirror = ConfigAllocator::<f64, TwoArms13>::new(
        &model,
        &AllocationSettings::default(),
        QpSettings::recommended(Configuration::TwoArmsFolded13),
    )
    .unwrap();
    let gains = ConfigGains::<f64, TwoArms24>::experimental();
    let _ = Sustained::<f64, TwoArms24>::new(FlightContext::experimental(), mirror, gains);
}
