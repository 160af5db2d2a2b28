//! Which vehicle the firmware's model (VEH_*, MOT_OMEGA_MAX, MED_EPS) describes: the nominal one
//! (the autopilot does not know the dispersed vehicle: the point of a campaign) or the plant it
//! flies (a perfectly identified vehicle). Kept apart so `run` and `scenario` can share it.

use firmware_core::params::ParamStore;
use serde::{Deserialize, Serialize};

use crate::bridge::{self, ModelParamError};
use crate::plant::VehicleParams;

/// The campaign file's `firmware_model`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FirmwareModel {
    /// The undispersed vehicle's values (the bundled vehicle's are the table's defaults).
    #[default]
    Nominal,
    /// The values of the plant each run flies.
    Plant,
}

/// The vehicle whose values the firmware's model gets.
pub fn model_vehicle<'a>(
    model: FirmwareModel,
    nominal: &'a VehicleParams,
    plant: &'a VehicleParams,
) -> &'a VehicleParams {
    match model {
        FirmwareModel::Nominal => nominal,
        FirmwareModel::Plant => plant,
    }
}

/// Set the firmware's vehicle-model parameters in `store` as `model` says (all-or-nothing).
pub fn apply(
    store: &mut ParamStore,
    model: FirmwareModel,
    nominal: &VehicleParams,
    plant: &VehicleParams,
) -> Result<(), ModelParamError> {
    bridge::apply_vehicle_params(store, model_vehicle(model, nominal, plant))
}

#[cfg(test)]
mod tests {
    use super::*;
    use firmware_core::params::Param;

    #[test]
    fn nominal_keeps_the_model_and_plant_follows_it() {
        let nominal = VehicleParams::chen2019();
        let mut heavy = nominal.clone();
        heavy.vehicle.mass_kg = 1.3;
        let mut s = ParamStore::new();
        apply(&mut s, FirmwareModel::Nominal, &nominal, &heavy).unwrap();
        assert_eq!(s, ParamStore::new());
        apply(&mut s, FirmwareModel::Plant, &nominal, &heavy).unwrap();
        assert_eq!(s.get(Param::VEH_MASS), 1.3);
    }
}
