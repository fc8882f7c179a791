// The configuration markers are sealed: no new configuration (and so no new transition)
// can be invented outside the library.
use hinged_quad::states::SustainedConfiguration;
use hinged_quad::Configuration;

#[derive(Clone, Copy, Debug)]
struct ThreeArms;

impl SustainedConfiguration for ThreeArms {
    const CONFIGURATION: Configuration = Configuration::Unfolded;
}

fn main() {}
