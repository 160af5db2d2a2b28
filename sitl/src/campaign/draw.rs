//! The draw of run `i`: every dispersed key's value from its own stream keyed by (seed, i,
//! column), applied to the nominal plant, firmware parameters and start. A pure function of
//! (campaign, i).

use firmware_core::params::ParamStore;

use super::file::{Campaign, Dispersion, Target};
use super::rng::Stream;
use crate::plant::VehicleParams;

/// What a run flies with.
#[derive(Debug, Clone)]
pub struct RunSetup {
    /// The plant's parameters.
    pub vehicle: VehicleParams,
    /// The firmware's parameters.
    pub firmware: ParamStore,
    /// Start position [m], ENU, if dispersed (z ignored for a floating start).
    pub start_position_enu_m: Option<[f64; 3]>,
    /// Start attitude [rad], if dispersed.
    pub start_euler_rad: Option<[f64; 3]>,
}

/// Run `i`'s drawn numbers (one per column of [`Campaign::columns`]) and what they make, or why
/// the draw cannot be flown (a value the plant or the firmware refuses).
#[derive(Debug, Clone)]
pub struct Draw {
    /// The drawn numbers, in column order.
    pub values: Vec<f64>,
    /// The run's setup, or the reason it is invalid.
    pub setup: Result<RunSetup, String>,
}

impl Campaign {
    /// The draw of run `run`.
    pub fn draw(&self, run: u64) -> Draw {
        let seed = self.inputs.seed;
        let mut values = Vec::new();
        let mut made: Vec<(&Dispersion, Vec<f64>)> = Vec::new();
        for d in &self.dispersions {
            let parts = d.spec.parts();
            let drawn: Vec<f64> = parts
                .iter()
                .zip(d.spec.suffixes())
                .enumerate()
                .map(|(i, (p, suffix))| {
                    let mut s = Stream::new(seed, run, &format!("{}{suffix}", d.column));
                    p.draw(&mut s, d.nominal.get(i).copied().unwrap_or(0.0))
                })
                .collect();
            values.extend(&drawn);
            made.push((d, d.spec.combine(&drawn)));
        }
        Draw {
            values,
            setup: self.setup(run, &made),
        }
    }

    fn setup(&self, run: u64, made: &[(&Dispersion, Vec<f64>)]) -> Result<RunSetup, String> {
        let mut vehicle = self.plant_with(made)?;
        if vehicle.surface.kind() == crate::plant::SurfaceModel::Spectrum {
            // Each run its own sea, from (seed, run) (issue 17): the spectrum draws from
            // environment.seed, so that is the run's.
            vehicle.environment.seed =
                Stream::new(self.inputs.seed, run, "surface.seed").next_u64();
        }
        let mut firmware = self.firmware_for(&vehicle).map_err(|e| format!("{e:#}"))?;
        let mut setup = RunSetup {
            vehicle,
            firmware: ParamStore::new(),
            start_position_enu_m: None,
            start_euler_rad: None,
        };
        for (d, v) in made {
            match &d.target {
                Target::Plant { .. } => {}
                Target::Param(p) => firmware
                    .set(*p, v[0] as f32)
                    .map_err(|e| format!("{p} = {} {e:?}", v[0]))?,
                Target::StartPosition => setup.start_position_enu_m = Some([v[0], v[1], v[2]]),
                Target::StartEuler => setup.start_euler_rad = Some([v[0], v[1], v[2]]),
            }
        }
        setup.firmware = firmware;
        Ok(setup)
    }
}

#[cfg(test)]
mod tests {
    use super::super::file::{Campaign, Inputs, MANIFEST_FORMAT};
    use crate::plant::VehicleParams;
    use crate::scenario::BUNDLED;
    use firmware_core::params::Param;

    fn campaign(body: &str) -> Campaign {
        let sc = BUNDLED.iter().find(|(n, _)| *n == "water-step").unwrap().1;
        Campaign::build(Inputs {
            format: MANIFEST_FORMAT,
            campaign_origin: "t.toml".into(),
            campaign_text: format!("scenario = \"water-step\"\nruns = 10\nseed = 5\n{body}"),
            base_origin: "bundled water-step".into(),
            base_text: sc.into(),
            vehicle_origin: "bundled".into(),
            vehicle_toml: VehicleParams::chen2019().to_toml_string(),
            runs: 10,
            seed: 5,
        })
        .unwrap()
    }

    #[test]
    fn a_draw_is_a_function_of_seed_and_run_and_reaches_plant_and_firmware() {
        let c = campaign(
            "[plant]\n\"vehicle.mass_kg\" = { uniform = [1.1, 1.3] }\n\
             \"environment.current_enu_m_s\" = { speed = 0.2, toward_deg = 90.0 }\n\
             [params]\n\"SMC_WZ_LAM\" = { uniform = [3.0, 5.0] }\n",
        );
        let a = c.draw(3);
        assert_eq!(a.values, c.draw(3).values);
        assert_ne!(a.values, c.draw(4).values);
        let s = a.setup.unwrap();
        assert_eq!(s.vehicle.vehicle.mass_kg, a.values[2]);
        let cur = s.vehicle.environment.current_enu_m_s;
        assert!(
            (cur[0] - 0.2).abs() < 1e-12 && cur[1].abs() < 1e-12,
            "{cur:?}"
        );
        assert_eq!(s.firmware.get(Param::SMC_WZ_LAM), a.values[3] as f32);
        // The firmware keeps the nominal model.
        assert_eq!(s.firmware.get(Param::VEH_MASS), 1.2);
        // Adding a key changes no other key's draws.
        let more = campaign(
            "[plant]\n\"vehicle.mass_kg\" = { uniform = [1.1, 1.3] }\n\
             \"vehicle.volume_m3\" = { uniform = [1.9e-3, 2.1e-3] }\n",
        );
        assert_eq!(more.draw(3).values[0], a.values[2]);
    }

    #[test]
    fn an_unbounded_draw_that_breaks_a_rule_is_an_invalid_run() {
        let c = campaign("[plant]\n\"vehicle.mass_kg\" = { normal = [0.0, 1.0] }\n");
        let bad = (0..10)
            .map(|i| c.draw(i))
            .find(|d| d.values[0] <= 0.0)
            .unwrap();
        let why = bad.setup.unwrap_err();
        assert!(
            why.contains("vehicle.mass_kg") && why.contains("> 0"),
            "{why}"
        );
    }
}
