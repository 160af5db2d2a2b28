//! One control step: setpoint + feedback -> Figure 5 modes -> sliding-mode laws -> mixer -> actuators.
//!
//! The glue of the control layer (PX4's "module"): it reads the parameters once per
//! [`FlightController::apply_params`], converts them into typed gains and the vehicle model, and
//! calls the laws' setters; the laws in [`crate::control`] never see a parameter.
//!
//! Per step:
//! 1. the mode machine ([`crate::modes`]) decides the medium phase from altitude, attitude, rotor
//!    speeds, arm angle and the target's side of the surface;
//! 2. the setpoint is shaped for the phase: inside the layer |h| <= eps the motion is vertical
//!    (x, y held where the layer was entered); a target across the surface is approached
//!    horizontally on its own side first (within `MOD_XY_RAD`); errors are limited so speeds stay
//!    within `LIM_V*`;
//! 3. the compound multi-model: the air or water gain set by arm configuration, the model terms
//!    (kT, kQ, buoyancy, added mass, drag) blended by ks(h) of eq. (20);
//! 4. altitude SMC (eqs. 23-26) -> U1; x/y law -> desired roll/pitch; attitude SMC (eq. 28) ->
//!    moments; mixer (inverse of eq. 4, arm-flip sign) -> rotor speeds.
//!
//! Deterministic and pure apart from its own state; time comes in as `now_us`.

use libm::{cosf, sinf, sqrtf, tanf};

use crate::control::altitude::{AltitudeControl, AltitudeGains, AltitudeModel};
use crate::control::attitude::{AttitudeControl, AttitudeGains};
use crate::control::position::{PositionControl, PositionGains, ThrustContext, Tracking};
use crate::feedback::{Actuators, Feedback};
use crate::geometry::SPIN;
use crate::mixer::{effort_from_wrench, Mixer, RotorCoefficients};
pub use crate::modes::{MediumMode, ModeEvent};
use crate::modes::{ModeConfig, ModeInputs, ModeMachine};
use crate::params::{Param, ParamStore};

/// What the mission layer asks for: a position target in ENU with optional feed-forward velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    /// Target position, inertial ENU [m]; z < 0 is underwater (triggers the crossing on its own).
    pub position_enu_m: [f32; 3],
    /// Feed-forward velocity, inertial ENU [m/s] (0 for a fixed target).
    pub velocity_enu_m_s: [f32; 3],
    /// Target yaw, paper convention (from east, counter-clockwise) [rad].
    pub yaw_rad: f32,
}

impl Setpoint {
    /// Hold `position_enu_m` with yaw 0 and no feed-forward.
    pub const fn hold(position_enu_m: [f32; 3]) -> Self {
        Self {
            position_enu_m,
            velocity_enu_m_s: [0.0; 3],
            yaw_rad: 0.0,
        }
    }

    fn is_finite(&self) -> bool {
        self.position_enu_m
            .iter()
            .chain(self.velocity_enu_m_s.iter())
            .all(|v| v.is_finite())
            && self.yaw_rad.is_finite()
    }
}

/// The vehicle model the controller uses (the `VEH_*` parameters).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleModel {
    /// m [kg].
    pub mass_kg: f32,
    /// V [m^3].
    pub volume_m3: f32,
    /// g [m/s^2].
    pub gravity_m_s2: f32,
    /// rho_w [kg/m^3].
    pub rho_water_kg_m3: f32,
    /// Rotor coefficients in air.
    pub air: RotorCoefficients,
    /// Rotor coefficients in water.
    pub water: RotorCoefficients,
    /// Jx, Jy, Jz [kg m^2].
    pub inertia_kg_m2: [f32; 3],
    /// Jr [kg m^2].
    pub rotor_inertia_kg_m2: f32,
    /// Buoyancy centre in the body frame [m].
    pub buoyancy_centre_m: [f32; 3],
    /// Added mass m_u, m_v, m_w (full) [kg].
    pub added_mass_kg: [f32; 3],
    /// Added inertia m_p, m_q, m_r (full) [kg m^2].
    pub added_inertia_kg_m2: [f32; 3],
    /// Cdw [-].
    pub cd_water: f32,
    /// Sx, Sy, Sz [m^2].
    pub area_m2: [f32; 3],
}

/// One medium's gains and limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GainSet {
    /// Altitude law.
    pub altitude: AltitudeGains,
    /// Horizontal position law.
    pub position: PositionGains,
    /// Roll and pitch.
    pub roll_pitch: AttitudeGains,
    /// Yaw.
    pub yaw: AttitudeGains,
    /// Max tilt [rad].
    pub max_tilt_rad: f32,
    /// Max horizontal speed [m/s].
    pub max_speed_xy_m_s: f32,
    /// Max climb speed [m/s].
    pub max_speed_up_m_s: f32,
    /// Max descent speed [m/s].
    pub max_speed_down_m_s: f32,
}

/// Everything the controller reads from the parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlightConfig {
    /// Vehicle model.
    pub vehicle: VehicleModel,
    /// Rotor speed limit [rad/s].
    pub omega_max_rad_s: f32,
    /// Arm length [m].
    pub arm_length_m: f32,
    /// Gains in air (arms at 0).
    pub air: GainSet,
    /// Gains in water (arms at pi).
    pub water: GainSet,
    /// Mode machine guards and timeouts (includes eps).
    pub modes: ModeConfig,
    /// Vertical speed in the critical phases [m/s].
    pub layer_speed_m_s: f32,
    /// How far past the layer a crossing aims [m].
    pub layer_margin_m: f32,
    /// Horizontal distance within which a crossing starts [m].
    pub cross_radius_m: f32,
    /// Horizontal speed below which the vertical crossing starts [m/s].
    pub cross_speed_ok_m_s: f32,
    /// Distance from the crossing point within which the vertical crossing starts [m].
    pub cross_offset_ok_m: f32,
}

impl FlightConfig {
    /// Read every control and vehicle-model parameter.
    pub fn from_params(p: &ParamStore) -> Self {
        use Param as P;
        let v = |id: P| p.get(id);
        let alt = |[k1, k2, lam, dlt]: [P; 4]| AltitudeGains {
            k1: v(k1),
            k2: v(k2),
            lambda_n: v(lam),
            delta_m_s: v(dlt),
        };
        let pos = |[k1, k2, lam, dlt]: [P; 4]| PositionGains {
            k1: v(k1),
            k2: v(k2),
            lambda_m_s2: v(lam),
            delta_m_s: v(dlt),
        };
        let att = |[k1, k2, lam, dlt]: [P; 4]| AttitudeGains {
            k1: v(k1),
            k2: v(k2),
            lambda_n_m: v(lam),
            delta_rad_s: v(dlt),
        };
        let vehicle = VehicleModel {
            mass_kg: v(P::VEH_MASS),
            volume_m3: v(P::VEH_VOLUME),
            gravity_m_s2: v(P::VEH_G),
            rho_water_kg_m3: v(P::VEH_RHO_W),
            air: RotorCoefficients {
                kt: v(P::VEH_KT_AIR),
                kq: v(P::VEH_KQ_AIR),
            },
            water: RotorCoefficients {
                kt: v(P::VEH_KT_WAT),
                kq: v(P::VEH_KQ_WAT),
            },
            inertia_kg_m2: [v(P::VEH_JX), v(P::VEH_JY), v(P::VEH_JZ)],
            rotor_inertia_kg_m2: v(P::VEH_JR),
            buoyancy_centre_m: [v(P::VEH_CB_X), v(P::VEH_CB_Y), v(P::VEH_CB_Z)],
            added_mass_kg: [v(P::VEH_ADDM_X), v(P::VEH_ADDM_Y), v(P::VEH_ADDM_Z)],
            added_inertia_kg_m2: [v(P::VEH_ADDJ_X), v(P::VEH_ADDJ_Y), v(P::VEH_ADDJ_Z)],
            cd_water: v(P::VEH_CD_W),
            area_m2: [v(P::VEH_AREA_X), v(P::VEH_AREA_Y), v(P::VEH_AREA_Z)],
        };
        let air = GainSet {
            altitude: alt([P::SMC_AZ_K1, P::SMC_AZ_K2, P::SMC_AZ_LAM, P::SMC_AZ_DLT]),
            position: pos([P::SMC_AXY_K1, P::SMC_AXY_K2, P::SMC_AXY_LAM, P::SMC_AXY_DLT]),
            roll_pitch: att([P::SMC_ARP_K1, P::SMC_ARP_K2, P::SMC_ARP_LAM, P::SMC_ARP_DLT]),
            yaw: att([P::SMC_AYW_K1, P::SMC_AYW_K2, P::SMC_AYW_LAM, P::SMC_AYW_DLT]),
            max_tilt_rad: v(P::LIM_TILT_A),
            max_speed_xy_m_s: v(P::LIM_VXY_A),
            max_speed_up_m_s: v(P::LIM_VUP_A),
            max_speed_down_m_s: v(P::LIM_VDN_A),
        };
        let water = GainSet {
            altitude: alt([P::SMC_WZ_K1, P::SMC_WZ_K2, P::SMC_WZ_LAM, P::SMC_WZ_DLT]),
            position: pos([P::SMC_WXY_K1, P::SMC_WXY_K2, P::SMC_WXY_LAM, P::SMC_WXY_DLT]),
            roll_pitch: att([P::SMC_WRP_K1, P::SMC_WRP_K2, P::SMC_WRP_LAM, P::SMC_WRP_DLT]),
            yaw: att([P::SMC_WYW_K1, P::SMC_WYW_K2, P::SMC_WYW_LAM, P::SMC_WYW_DLT]),
            max_tilt_rad: v(P::LIM_TILT_W),
            max_speed_xy_m_s: v(P::LIM_VXY_W),
            max_speed_up_m_s: v(P::LIM_VUP_W),
            max_speed_down_m_s: v(P::LIM_VDN_W),
        };
        let modes = ModeConfig {
            eps_m: v(P::MED_EPS),
            tilt_ok_rad: v(P::MOD_TILT_OK),
            rate_ok_rad_s: v(P::MOD_RATE_OK),
            rotor_slow_rad_s: v(P::MOD_W_SLOW),
            arm_tol_rad: v(P::MOD_ARM_TOL),
            decel_timeout_s: v(P::MOD_DEC_TMO),
            flip_timeout_s: v(P::MOD_FLIP_TMO),
            dive_timeout_s: v(P::MOD_DIVE_TMO),
            exit_timeout_s: v(P::MOD_EXIT_TMO),
            retry_s: v(P::MOD_RETRY_S),
        };
        Self {
            vehicle,
            omega_max_rad_s: v(P::MOT_OMEGA_MAX),
            arm_length_m: v(P::VEH_ARM_L),
            air,
            water,
            modes,
            layer_speed_m_s: v(P::MOD_LYR_VZ),
            layer_margin_m: v(P::MOD_MARGIN),
            cross_radius_m: v(P::MOD_XY_RAD),
            cross_speed_ok_m_s: v(P::MOD_VXY_OK),
            cross_offset_ok_m: v(P::MOD_XY_OK),
        }
    }
}

/// Per-gain-set constants derived from the parameters once per [`FlightController::apply_params`]
/// (not per step).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Derived {
    /// Horizontal surface slope k1/k2 of the x/y law [1/s].
    slope_xy_1_s: f32,
    /// 1 / (k1/k2) of the altitude surface [s].
    z_surface_time_s: f32,
    /// delta / (lambda k2) of the altitude law [s/kg]: times m_k, 1 / eta_z.
    z_switch_time_s_kg: f32,
    /// Horizontal force the thrust gives at the tilt limit in steady motion [N]:
    /// tan(max tilt) times m g in air, times rho_w g V - m g with the arms flipped.
    force_xy_max_n: f32,
}

impl Derived {
    fn new(g: &GainSet, vertical_force_n: f32) -> Self {
        let (a, p) = (&g.altitude, &g.position);
        Self {
            slope_xy_1_s: p.k1 / p.k2,
            z_surface_time_s: a.k2 / a.k1,
            z_switch_time_s_kg: a.delta_m_s / (a.lambda_n * a.k2),
            force_xy_max_n: tanf(g.max_tilt_rad.min(1.4)) * vertical_force_n,
        }
    }
}

/// ks of eq. (20): 0 above the layer, 1 below it, linear inside.
pub fn medium_ks(altitude_m: f32, eps_m: f32) -> f32 {
    if !(altitude_m.is_finite() && eps_m > 0.0) {
        return 0.0;
    }
    (0.5 * (1.0 - altitude_m / eps_m)).clamp(0.0, 1.0) // eq. (20)
}

/// What the last step did, for logs, plots and telemetry.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlightStatus {
    /// ks of eq. (20) at the measured altitude.
    pub ks: f32,
    /// The position target after shaping for the mode (layer hold, crossing approach) [m].
    pub target_enu_m: [f32; 3],
    /// Desired roll, pitch, yaw [rad].
    pub attitude_sp_rad: [f32; 3],
    /// Force along the body z axis asked of the rotors [N] (negative with the arms flipped).
    pub thrust_body_z_n: f32,
    /// Body moments asked of the rotors [N m].
    pub moment_n_m: [f32; 3],
    /// The mixer hit a limit.
    pub saturated: bool,
    /// The rotors were allowed to run (armed, mode drives rotors, arms in place).
    pub motors_on: bool,
    /// The feedback was usable (all finite).
    pub feedback_valid: bool,
}

/// The flight controller: modes, sliding-mode laws and mixer.
#[derive(Clone, Debug)]
pub struct FlightController {
    cfg: FlightConfig,
    modes: ModeMachine,
    altitude: [AltitudeControl; 2],
    position: [PositionControl; 2],
    attitude: [AttitudeControl; 2],
    mixer: Mixer,
    derived: [Derived; 2],
    last_us: Option<u64>,
    last_setpoint: Option<Setpoint>,
    hold_xy_m: Option<[f32; 2]>,
    approach_ready: bool,
    effort: [f32; 4],
    status: FlightStatus,
}

/// Index of the air and water gain sets.
const AIR: usize = 0;
const WATER: usize = 1;

impl FlightController {
    /// A controller configured from `params`; the mode follows the arms at the first step.
    pub fn new(params: &ParamStore) -> Self {
        let cfg = FlightConfig::from_params(params);
        let mut fc = Self {
            cfg,
            modes: ModeMachine::new(cfg.modes),
            altitude: [AltitudeControl::default(); 2],
            position: [PositionControl::default(); 2],
            attitude: [AttitudeControl::default(); 2],
            mixer: Mixer::default(),
            derived: [Derived::default(); 2],
            last_us: None,
            last_setpoint: None,
            hold_xy_m: None,
            approach_ready: false,
            effort: [0.0; 4],
            status: FlightStatus::default(),
        };
        fc.configure(cfg);
        fc
    }

    /// Re-read the parameters (gains changed in flight take effect at the next step). Values the
    /// laws refuse leave the previous gains in place; the mode is kept.
    pub fn apply_params(&mut self, params: &ParamStore) {
        self.configure(FlightConfig::from_params(params));
    }

    fn configure(&mut self, cfg: FlightConfig) {
        for (i, g) in [cfg.air, cfg.water].iter().enumerate() {
            // The table's ranges keep every gain positive, so these succeed; if not, old gains stay.
            let _ = self.altitude[i].set_gains(&g.altitude);
            let _ = self.position[i].set_gains(&g.position);
            let _ = self.position[i].set_max_tilt(g.max_tilt_rad);
            let _ = self.attitude[i].set_gains(&g.roll_pitch, &g.yaw);
        }
        if let Some(m) = Mixer::new(cfg.arm_length_m, cfg.omega_max_rad_s) {
            self.mixer = m;
        }
        self.modes.set_config(cfg.modes);
        self.cfg = cfg;
        self.derived = [
            Derived::new(&cfg.air, self.nominal_vertical_force_n(AIR)),
            Derived::new(&cfg.water, self.nominal_vertical_force_n(WATER)),
        ];
    }

    /// The configuration in use.
    pub fn config(&self) -> &FlightConfig {
        &self.cfg
    }

    /// Current medium mode (Figure 5).
    pub fn medium(&self) -> MediumMode {
        self.modes.state()
    }

    /// Next mode event (transitions, refusals), oldest first, for STATUSTEXT.
    pub fn take_event(&mut self) -> Option<ModeEvent> {
        self.modes.take_event()
    }

    /// U1..U4 the last rotor commands produce (eq. 4 forward, current medium) [N, N m x3].
    /// U1 is the thrust magnitude along the rotor axis; zero while the motors idle.
    pub fn last_effort(&self) -> [f32; 4] {
        self.effort
    }

    /// Details of the last step.
    pub fn status(&self) -> &FlightStatus {
        &self.status
    }

    /// Vertical force the thrust gives in steady motion with gain set `gi` [N]: m g in air, the
    /// net buoyancy rho_w g V - m g fully submerged (pushed down by the reversed thrust).
    fn nominal_vertical_force_n(&self, gi: usize) -> f32 {
        let veh = &self.cfg.vehicle;
        let weight = veh.mass_kg * veh.gravity_m_s2;
        if gi == WATER {
            (veh.rho_water_kg_m3 * veh.gravity_m_s2 * veh.volume_m3 - weight).abs()
        } else {
            weight
        }
    }

    /// Forget the control laws' state and the layer hold (the mode is kept).
    pub fn reset(&mut self) {
        for i in 0..2 {
            self.altitude[i].reset();
            self.position[i].reset();
            self.attitude[i].reset();
        }
        self.hold_xy_m = None;
        self.approach_ready = false;
        self.effort = [0.0; 4];
    }

    /// The position target and feed-forward velocity for this mode (Figure 5 and Section 5.3):
    /// inside the layer the motion is vertical (x, y held where the layer was entered); a target
    /// that leads into or across the layer is first approached on the vehicle's own side, just
    /// outside the layer: flown to horizontally if farther than `MOD_XY_RAD`, then stopped over
    /// (speed below `MOD_VXY_OK`, within `MOD_XY_OK`) before the vertical crossing starts.
    fn shape(&mut self, mode: MediumMode, fb: &Feedback, sp: &Setpoint) -> ([f32; 3], [f32; 3]) {
        let cfg = &self.cfg;
        let eps = cfg.modes.eps_m;
        let [x, y, h] = fb.position_enu_m;
        let [vx, vy, _] = fb.velocity_enu_m_s;
        let z_sp = sp.position_enu_m[2];
        let edge = eps + cfg.layer_margin_m;
        let wants_water = z_sp < 0.0;
        let dx = sp.position_enu_m[0] - x;
        let dy = sp.position_enu_m[1] - y;
        let dist = sqrtf(dx * dx + dy * dy);
        // Hysteresis: an approach in progress is only dropped when the target moves twice as far.
        let far = if self.hold_xy_m.is_some() {
            dist > 2.0 * cfg.cross_radius_m
        } else {
            dist > cfg.cross_radius_m
        };
        let in_layer = h.abs() <= eps;
        // Outside the layer: does the target lead into it from our side?
        let approaching = match mode {
            MediumMode::Air => h > eps && z_sp < edge,
            MediumMode::Water => h < -eps && z_sp > -edge,
            _ => false,
        };
        let mut z_target = match mode {
            MediumMode::EntryDecel => -edge,
            MediumMode::EntryDive => z_sp.min(-edge),
            MediumMode::ExitAccel => z_sp.max(edge),
            MediumMode::Water if !wants_water => edge,
            MediumMode::Air | MediumMode::Water => z_sp,
            _ => h,
        };
        if mode.is_critical() || in_layer {
            if self.hold_xy_m.is_none() {
                self.hold_xy_m = Some([x, y]);
            }
        } else if approaching && !far {
            let hold = *self
                .hold_xy_m
                .get_or_insert([sp.position_enu_m[0], sp.position_enu_m[1]]);
            let off = sqrtf((x - hold[0]) * (x - hold[0]) + (y - hold[1]) * (y - hold[1]));
            let slow = sqrtf(vx * vx + vy * vy) <= cfg.cross_speed_ok_m_s;
            self.approach_ready |= slow && off <= cfg.cross_offset_ok_m;
            if !self.approach_ready {
                z_target = if mode == MediumMode::Air { edge } else { -edge };
            }
        } else {
            self.hold_xy_m = None;
            self.approach_ready = false;
            if approaching {
                // Far: fly over on our side of the layer first.
                z_target = if mode == MediumMode::Air {
                    z_sp.max(edge)
                } else {
                    z_sp.min(-edge)
                };
            }
        }
        if !(mode.is_critical() || in_layer || approaching) {
            self.approach_ready = false;
        }
        let mut target = sp.position_enu_m;
        let mut vff = sp.velocity_enu_m_s;
        if let Some([hx, hy]) = self.hold_xy_m {
            target[0] = hx;
            target[1] = hy;
            vff[0] = 0.0;
            vff[1] = 0.0;
        }
        if z_target != z_sp || mode.is_critical() {
            vff[2] = 0.0;
        }
        target[2] = z_target;
        (target, vff)
    }

    fn idle(&mut self, feedback_valid: bool) -> Actuators {
        self.effort = [0.0; 4];
        self.status.motors_on = false;
        self.status.saturated = false;
        self.status.feedback_valid = feedback_valid;
        self.status.thrust_body_z_n = 0.0;
        self.status.moment_n_m = [0.0; 3];
        Actuators::idle(self.modes.arm_command_rad())
    }

    /// One control step at `now_us` [us]: feedback and setpoint in, rotor and arm commands out.
    /// Non-finite feedback idles the motors (arms held); a non-finite setpoint is ignored in
    /// favour of the last good one (or holding the current position).
    pub fn step(&mut self, now_us: u64, fb: &Feedback, sp: &Setpoint, armed: bool) -> Actuators {
        let dt_s = match self.last_us {
            Some(t) if now_us > t => ((now_us - t) as f32 * 1e-6).min(0.5),
            _ => 0.0,
        };
        if self.last_us.is_none_or(|t| now_us >= t) {
            self.last_us = Some(now_us);
        }
        if !feedback_is_finite(fb) {
            return self.idle(false);
        }
        let sp = if sp.is_finite() {
            self.last_setpoint = Some(*sp);
            *sp
        } else {
            match self.last_setpoint {
                Some(s) => s,
                None => {
                    let s = Setpoint::hold(fb.position_enu_m);
                    self.last_setpoint = Some(s);
                    s
                }
            }
        };

        let eps = self.cfg.modes.eps_m;
        let [x, y, h] = fb.position_enu_m;
        let [roll, pitch, yaw] = fb.euler_rad;
        let [p, q, _] = fb.rates_body_rad_s;
        let rotor_max = fb
            .rotor_omega_rad_s
            .iter()
            .fold(0.0f32, |a, w| a.max(w.abs()));
        self.modes.update(&ModeInputs {
            dt_s,
            armed,
            altitude_m: h,
            tilt_rad: roll.abs().max(pitch.abs()),
            rate_rad_s: p.abs().max(q.abs()),
            rotor_max_rad_s: rotor_max,
            arm_angle_rad: fb.arm_angle_rad,
            target_altitude_m: sp.position_enu_m[2],
        });
        let mode = self.modes.state();
        let ks = medium_ks(h, eps);
        self.status.ks = ks;
        self.status.feedback_valid = true;

        // --- setpoint shaping for the mode ---
        let (target, vff) = self.shape(mode, fb, &sp);
        let yaw_sp = sp.yaw_rad;
        self.status.target_enu_m = target;

        if !armed || !self.modes.motors_allowed(fb.arm_angle_rad) {
            self.status.attitude_sp_rad = [0.0, 0.0, yaw_sp];
            return self.idle(true);
        }

        // --- compound multi-model: gain set by arm configuration, model terms blended by ks ---
        let cfg = &self.cfg;
        let gi = if mode.is_water_side() { WATER } else { AIR };
        let gains = if gi == WATER { &cfg.water } else { &cfg.air };
        let der = self.derived[gi];
        let thrust_sign = if gi == WATER { -1.0 } else { 1.0 };
        let veh = &cfg.vehicle;
        let mass_k = [
            veh.mass_kg + ks * veh.added_mass_kg[0],
            veh.mass_kg + ks * veh.added_mass_kg[1],
            veh.mass_kg + ks * veh.added_mass_kg[2],
        ];
        let buoyancy_n = ks * veh.rho_water_kg_m3 * veh.gravity_m_s2 * veh.volume_m3;
        let v = fb.velocity_enu_m_s;
        // The trigonometry of the attitude, once, from the quaternion (no libm calls).
        let rot = rotation_body_to_enu(fb.attitude_q);
        let trig = AttitudeTrig::new(&rot, fb.euler_rad);
        // Water drag as the plant has it (spec: body frame, per axis), turned into ENU.
        let drag_coeff = ks * 0.5 * veh.rho_water_kg_m3 * veh.cd_water;
        let area = veh.area_m2;
        let drag_z_n = drag_enu_z(&rot, v, drag_coeff, area);

        // --- errors, limited so the closed loop stays within the speed limits ---
        let critical = mode.is_critical();
        let (v_up, v_dn) = if critical {
            (cfg.layer_speed_m_s, cfg.layer_speed_m_s)
        } else {
            (gains.max_speed_up_m_s, gains.max_speed_down_m_s)
        };
        // z: on the limited error the altitude law settles at speed |e_z| / ez_reach (surface
        // slope k1/k2 in series with the switching term's eta_z = lambda k2 / (m delta)).
        let ez_reach = der.z_surface_time_s + der.z_switch_time_s_kg * mass_k[2];
        // x/y: the velocity command is slope e, limited to the horizontal speed limit.
        let slope_xy = der.slope_xy_1_s;
        let e_full = [x - target[0], y - target[1], h - target[2]];
        let dir = [vff[0] - slope_xy * e_full[0], vff[1] - slope_xy * e_full[1]];
        let v_xy = speed_limit_xy_m_s(
            dir,
            trig.sin_yaw,
            trig.cos_yaw,
            der.force_xy_max_n,
            drag_coeff,
            area,
            gains.max_speed_xy_m_s,
        );
        let v_z = if e_full[2] > 0.0 { v_dn } else { v_up };
        // Time to go at the limits. z's error is scaled so that z arrives when x/y do, and the
        // x/y law's position-error speed is limited so that x/y arrive when z does: the commanded
        // velocity keeps pointing at the target (errors are never enlarged).
        let exy = sqrtf(e_full[0] * e_full[0] + e_full[1] * e_full[1]);
        let t_go = (exy / v_xy).max(e_full[2].abs() / v_z);
        let k_z = if t_go > ez_reach {
            ez_reach / t_go
        } else {
            1.0
        };
        let v_err_xy = if t_go > 0.0 { exy / t_go } else { v_xy };
        let e = [e_full[0], e_full[1], e_full[2] * k_z];
        let e_dot = [v[0] - vff[0], v[1] - vff[1], v[2] - vff[2]];

        // --- altitude SMC, eqs. (23)-(26) ---
        let accel_z = (buoyancy_n - veh.mass_kg * veh.gravity_m_s2 + drag_z_n) / mass_k[2];
        let alt = self.altitude[gi].update(
            e[2],
            e_dot[2],
            0.0,
            &AltitudeModel {
                tilt_cos: trig.tilt_cos,
                mass_kg: mass_k[2],
                accel_m_s2: accel_z,
            },
        );
        // --- x/y -> desired roll/pitch ---
        // Drag is fed forward at the commanded horizontal velocity (see PositionControl::update_with)
        let vz = v[2];
        let pos = self.position[gi].update_with(
            &Tracking {
                err_m: [e[0], e[1]],
                err_rate_m_s: [e_dot[0], e_dot[1]],
                ff_velocity_m_s: [vff[0], vff[1]],
                ff_accel_m_s2: [0.0, 0.0],
                max_speed_m_s: v_xy,
                max_err_speed_m_s: v_err_xy,
            },
            &ThrustContext {
                vertical_force_n: alt.vertical_force_n,
                mass_kg: [mass_k[0], mass_k[1]],
                known_force_n: [0.0, 0.0], // the drag comes from the closure below
                sin_yaw: trig.sin_yaw,
                cos_yaw: trig.cos_yaw,
                thrust_sign,
            },
            |vc| {
                let d = drag_enu(&rot, [vc[0], vc[1], vz], drag_coeff, area);
                [d[0], d[1]]
            },
        );
        let att_sp = [pos.roll_rad, pos.pitch_rad, yaw_sp];
        self.status.attitude_sp_rad = att_sp;

        // --- attitude SMC, eq. (28) ---
        let j_k = [
            veh.inertia_kg_m2[0] + ks * veh.added_inertia_kg_m2[0],
            veh.inertia_kg_m2[1] + ks * veh.added_inertia_kg_m2[1],
            veh.inertia_kg_m2[2] + ks * veh.added_inertia_kg_m2[2],
        ];
        let _ = self.attitude[gi].set_inertia(j_k);
        let euler_rates = euler_rates_sc(&trig, fb.rates_body_rad_s);
        let err = [roll - att_sp[0], pitch - att_sp[1], yaw - att_sp[2]];
        let cos_arm = cosf(fb.arm_angle_rad);
        let known = known_moments(fb, &rot, cos_arm, veh, buoyancy_n, j_k);
        let att = self.attitude[gi].update(err, euler_rates, known);

        // --- mixer: arm-flip sign, medium coefficients, saturation priority ---
        let coeffs = RotorCoefficients::blend(&veh.air, &veh.water, ks);
        let Some(effort) = effort_from_wrench(alt.thrust_n, att.moment_n_m, cos_arm) else {
            return self.idle(true);
        };
        let mix = self.mixer.mix(effort, &coeffs);
        if !(alt.valid && pos.valid && att.valid && mix.valid) {
            return self.idle(true);
        }
        self.effort = mix.effort;
        self.status.thrust_body_z_n = alt.thrust_n;
        self.status.moment_n_m = att.moment_n_m;
        self.status.saturated = mix.saturated;
        self.status.motors_on = true;
        Actuators {
            rotor_omega_cmd_rad_s: mix.omega_rad_s,
            arm_angle_cmd_rad: self.modes.arm_command_rad(),
        }
    }
}

/// Share of the tilt-limited horizontal force that the drag at the horizontal speed limit may take
/// in steady motion; the rest is kept for accelerating and braking and for the drag on the tilted
/// body's other axes.
pub const CRUISE_FORCE_SHARE: f32 = 0.8;

/// The horizontal speed limit never goes below this [m/s], so a target is always approached.
pub const MIN_SPEED_XY_M_S: f32 = 0.05;

/// The horizontal speed limit [m/s] in direction `dir` (ENU x, y; any length): `max_speed_m_s`,
/// or less where the water drag does not allow it in steady motion: quadratic drag
/// 0.5 rho Cd S |v| v per body axis (yaw `sin_yaw`, `cos_yaw`, level) against
/// [`CRUISE_FORCE_SHARE`] of `force_max_n`, the horizontal force the thrust gives at the tilt
/// limit (U1 tan(tilt), U1 the vertical thrust: with reversed thrust underwater the 7.85 N of net
/// buoyancy). `drag_coeff` = ks 0.5 rho Cd [kg/m^3]. Never below [`MIN_SPEED_XY_M_S`].
pub fn speed_limit_xy_m_s(
    dir: [f32; 2],
    sin_yaw: f32,
    cos_yaw: f32,
    force_max_n: f32,
    drag_coeff: f32,
    area_m2: [f32; 3],
    max_speed_m_s: f32,
) -> f32 {
    // body-frame components of dir (unnormalised): |drag| per unit v^2 along dir / |dir| is
    // c sqrt(Q) / n^4 with Q = (Sx b1^2)^2 + (Sy b2^2)^2, n = |dir|
    let b1 = cos_yaw * dir[0] + sin_yaw * dir[1];
    let b2 = -sin_yaw * dir[0] + cos_yaw * dir[1];
    let (f1, f2) = (area_m2[0] * b1 * b1, area_m2[1] * b2 * b2);
    let q = f1 * f1 + f2 * f2;
    let n2 = dir[0] * dir[0] + dir[1] * dir[1];
    let force = (CRUISE_FORCE_SHARE * force_max_n).max(0.0);
    // v_drag^2 = force n^2 / (c sqrt(Q)); the limit binds if v_drag < v_max, i.e.
    // (force n^2)^2 < (c v_max^2)^2 Q: decided without a root in the common case.
    let lhs = force * n2;
    let rhs = drag_coeff * max_speed_m_s * max_speed_m_s;
    if !(q > 0.0 && drag_coeff > 0.0 && lhs * lhs < rhs * rhs * q) {
        return max_speed_m_s;
    }
    sqrtf(lhs / (drag_coeff * sqrtf(q))).max(MIN_SPEED_XY_M_S)
}

/// Rotation matrix body -> ENU of the unit quaternion (w, x, y, z).
pub fn rotation_body_to_enu(q: [f32; 4]) -> [[f32; 3]; 3] {
    let [w, x, y, z] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// Water drag in ENU [N] for ENU velocity `v`: the spec's body-frame drag
/// F_d = -ks 0.5 rho Cd S |v_b| v_b per axis (v_b = R^T v), turned back with R.
/// `drag_coeff` = ks 0.5 rho Cd.
pub fn drag_enu(rot: &[[f32; 3]; 3], v: [f32; 3], drag_coeff: f32, area_m2: [f32; 3]) -> [f32; 3] {
    if drag_coeff == 0.0 {
        return [0.0; 3];
    }
    let mut f_b = [0.0f32; 3];
    for j in 0..3 {
        let vb = rot[0][j] * v[0] + rot[1][j] * v[1] + rot[2][j] * v[2];
        f_b[j] = -drag_coeff * area_m2[j] * vb.abs() * vb;
    }
    let mut f = [0.0f32; 3];
    for i in 0..3 {
        f[i] = rot[i][0] * f_b[0] + rot[i][1] * f_b[1] + rot[i][2] * f_b[2];
    }
    f
}

/// The vertical (ENU z) part of [`drag_enu`] [N].
pub fn drag_enu_z(rot: &[[f32; 3]; 3], v: [f32; 3], drag_coeff: f32, area_m2: [f32; 3]) -> f32 {
    if drag_coeff == 0.0 {
        return 0.0;
    }
    let mut f = 0.0;
    for j in 0..3 {
        let vb = rot[0][j] * v[0] + rot[1][j] * v[1] + rot[2][j] * v[2];
        f += rot[2][j] * (-drag_coeff * area_m2[j] * vb.abs() * vb);
    }
    f
}

fn feedback_is_finite(fb: &Feedback) -> bool {
    // 0 x is 0 for every finite x and NaN for NaN and +-inf: one sum checks them all.
    let mut z = fb.arm_angle_rad * 0.0;
    for a in [
        fb.position_enu_m,
        fb.velocity_enu_m_s,
        fb.euler_rad,
        fb.rates_body_rad_s,
    ] {
        z += a[0] * 0.0 + a[1] * 0.0 + a[2] * 0.0;
    }
    for a in [fb.attitude_q, fb.rotor_omega_rad_s] {
        z += a[0] * 0.0 + a[1] * 0.0 + a[2] * 0.0 + a[3] * 0.0;
    }
    z == 0.0
}

/// Sines and cosines of the attitude, from the rotation matrix instead of libm: for ZYX Euler
/// angles R = Rz(psi) Ry(theta) Rx(phi), so R31 = -sin(theta), R32 = cos(theta) sin(phi),
/// R33 = cos(theta) cos(phi), (R11, R21) = cos(theta) (cos(psi), sin(psi)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeTrig {
    /// sin(phi), cos(phi).
    pub sin_roll: f32,
    /// cos(phi).
    pub cos_roll: f32,
    /// sin(theta).
    pub sin_pitch: f32,
    /// cos(theta) (>= 0: ZYX pitch is within +-90 degrees).
    pub cos_pitch: f32,
    /// sin(psi).
    pub sin_yaw: f32,
    /// cos(psi).
    pub cos_yaw: f32,
    /// cos(phi) cos(theta) = R33.
    pub tilt_cos: f32,
}

impl AttitudeTrig {
    /// From the rotation matrix body -> ENU; within 0.1 degree of pitch +-90 degrees (where roll
    /// and yaw are not defined by R alone) from the Euler angles `euler_rad` with libm.
    #[inline]
    pub fn new(rot: &[[f32; 3]; 3], euler_rad: [f32; 3]) -> Self {
        let ct = sqrtf(rot[2][1] * rot[2][1] + rot[2][2] * rot[2][2]);
        if ct < 2e-3 {
            return Self::from_euler(euler_rad);
        }
        let inv = 1.0 / ct;
        Self {
            sin_roll: rot[2][1] * inv,
            cos_roll: rot[2][2] * inv,
            sin_pitch: -rot[2][0],
            cos_pitch: ct,
            sin_yaw: rot[1][0] * inv,
            cos_yaw: rot[0][0] * inv,
            tilt_cos: rot[2][2],
        }
    }

    /// With libm, from the Euler angles.
    #[cold]
    pub fn from_euler(euler_rad: [f32; 3]) -> Self {
        let [phi, theta, psi] = euler_rad;
        Self {
            sin_roll: sinf(phi),
            cos_roll: cosf(phi),
            sin_pitch: sinf(theta),
            cos_pitch: cosf(theta),
            sin_yaw: sinf(psi),
            cos_yaw: cosf(psi),
            tilt_cos: cosf(phi) * cosf(theta),
        }
    }
}

/// Euler angle rates from body rates, eq. (6): eta_dot = W(eta) w_b.
pub fn euler_rates(euler_rad: [f32; 3], rates_body_rad_s: [f32; 3]) -> [f32; 3] {
    euler_rates_sc(&AttitudeTrig::from_euler(euler_rad), rates_body_rad_s)
}

/// [`euler_rates`] with the attitude's sines and cosines given.
pub fn euler_rates_sc(trig: &AttitudeTrig, rates_body_rad_s: [f32; 3]) -> [f32; 3] {
    let [p, q, r] = rates_body_rad_s;
    let (sp, cp) = (trig.sin_roll, trig.cos_roll);
    // Keep W finite near theta = +-90 degrees (the attitude loop never asks for that).
    let c = trig.cos_pitch;
    let ct = c.abs().max(0.05) * if c < 0.0 { -1.0 } else { 1.0 };
    let tt = trig.sin_pitch / ct;
    [
        p + (q * sp + r * cp) * tt,
        q * cp - r * sp,
        (q * sp + r * cp) / ct,
    ]
}

/// Body moments the model knows, other than the rotors' U2-U4: buoyancy M_b = r_b x F_b, the
/// rotors' gyroscopic moment w x (0, 0, cos(alpha) Jr Omega_r), and -w x (J w).
fn known_moments(
    fb: &Feedback,
    rot: &[[f32; 3]; 3],
    cos_arm: f32,
    veh: &VehicleModel,
    buoyancy_n: f32,
    j_k: [f32; 3],
) -> [f32; 3] {
    // Inertial "up" in body axes: third row of R(q) (body -> ENU).
    let up_b = rot[2];
    let f_b = [
        buoyancy_n * up_b[0],
        buoyancy_n * up_b[1],
        buoyancy_n * up_b[2],
    ];
    let m_b = cross(veh.buoyancy_centre_m, f_b);
    let omega_r: f32 = (0..4).map(|i| SPIN[i] * fb.rotor_omega_rad_s[i]).sum();
    let h_r = [0.0, 0.0, cos_arm * veh.rotor_inertia_kg_m2 * omega_r];
    let wb = fb.rates_body_rad_s;
    let m_gyro = cross(wb, h_r);
    let jw = [j_k[0] * wb[0], j_k[1] * wb[1], j_k[2] * wb[2]];
    let coriolis = cross(wb, jw);
    [
        m_b[0] + m_gyro[0] - coriolis[0],
        m_b[1] + m_gyro[1] - coriolis[1],
        m_b[2] + m_gyro[2] - coriolis[2],
    ]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::PI;

    fn params() -> ParamStore {
        ParamStore::new()
    }

    fn fb_at(pos: [f32; 3], arm: f32) -> Feedback {
        Feedback {
            position_enu_m: pos,
            arm_angle_rad: arm,
            ..Feedback::at_rest()
        }
    }

    #[test]
    fn test_defaults_read_every_parameter() {
        // GIVEN the default table WHEN the controller reads it THEN the gains match the rows.
        let fc = FlightController::new(&params());
        assert_eq!(fc.config().vehicle.mass_kg, 1.2);
        assert_eq!(
            fc.config().air.altitude.k1,
            Param::SMC_AZ_K1.default_value()
        );
        assert_eq!(
            fc.config().water.yaw.lambda_n_m,
            Param::SMC_WYW_LAM.default_value()
        );
        assert_eq!(fc.medium(), MediumMode::Air);
    }

    #[test]
    fn test_air_hover_on_target_gives_weight() {
        // At the target, level, still, in air: U1 = m g = 11.772 N, all rotors at 202.4 rad/s.
        let mut fc = FlightController::new(&params());
        let fb = fb_at([5.0, 5.0, 5.0], 0.0);
        let out = fc.step(0, &fb, &Setpoint::hold([5.0, 5.0, 5.0]), true);
        for w in out.rotor_omega_cmd_rad_s {
            assert!((w - 202.44).abs() < 0.1, "{out:?}");
        }
        assert!((fc.last_effort()[0] - 11.772).abs() < 0.01);
        assert_eq!(out.arm_angle_cmd_rad, 0.0);
    }

    #[test]
    fn test_water_hover_pushes_down_with_reversed_thrust() {
        // Deep, arms at pi: buoyancy excess 1000*9.81*2e-3 - 11.772 = 7.848 N must be pushed down:
        // U1 = 7.848 N along -z_b -> Omega = sqrt(7.848 / (4 * 7.9044e-6)) = 498.2 rad/s.
        let mut fc = FlightController::new(&params());
        let fb = fb_at([-1.0, -1.0, -1.0], PI);
        let out = fc.step(0, &fb, &Setpoint::hold([-1.0, -1.0, -1.0]), true);
        assert_eq!(fc.medium(), MediumMode::Water);
        for w in out.rotor_omega_cmd_rad_s {
            assert!((w - 498.2).abs() < 0.5, "{out:?}");
        }
        assert!((fc.last_effort()[0] - 7.848).abs() < 0.01);
        assert_eq!(out.arm_angle_cmd_rad, PI);
    }

    #[test]
    fn test_disarmed_and_nan_feedback_idle_the_motors() {
        let mut fc = FlightController::new(&params());
        let fb = fb_at([0.0, 0.0, 2.0], 0.0);
        let out = fc.step(0, &fb, &Setpoint::hold([0.0, 0.0, 2.0]), false);
        assert_eq!(out.rotor_omega_cmd_rad_s, [0.0; 4]);
        let mut bad = fb;
        bad.velocity_enu_m_s[1] = f32::NAN;
        let out = fc.step(1000, &bad, &Setpoint::hold([0.0, 0.0, 2.0]), true);
        assert_eq!(out, Actuators::idle(0.0));
        assert!(!fc.status().feedback_valid);
        assert_eq!(fc.last_effort(), [0.0; 4]);
    }

    #[test]
    fn test_nan_setpoint_keeps_the_last_good_one() {
        let mut fc = FlightController::new(&params());
        let fb = fb_at([0.0, 0.0, 2.0], 0.0);
        let good = fc.step(0, &fb, &Setpoint::hold([0.0, 0.0, 2.0]), true);
        let nan = Setpoint::hold([f32::NAN, 0.0, 2.0]);
        let out = fc.step(1000, &fb, &nan, true);
        assert_eq!(out, good);
        assert!(out.rotor_omega_cmd_rad_s.iter().all(|w| w.is_finite()));
    }

    #[test]
    fn test_far_target_limits_tilt_and_speed() {
        // A target 1 km away: desired tilt within LIM_TILT_A, no rotor over the limit.
        let mut fc = FlightController::new(&params());
        let fb = fb_at([0.0, 0.0, 5.0], 0.0);
        let out = fc.step(0, &fb, &Setpoint::hold([1000.0, -800.0, 5.0]), true);
        let [r, p, _] = fc.status().attitude_sp_rad;
        let lim = Param::LIM_TILT_A.default_value();
        assert!(r.abs() <= lim + 1e-4 && p.abs() <= lim + 1e-4, "{r} {p}");
        assert!(r != 0.0 && p != 0.0);
        for w in out.rotor_omega_cmd_rad_s {
            assert!(w.is_finite() && w <= 890.2);
        }
    }

    #[test]
    fn test_target_across_the_surface_is_approached_above_it() {
        // Far from an underwater target, in air: hold just above the layer until within MOD_XY_RAD.
        let mut fc = FlightController::new(&params());
        let fb = fb_at([0.0, 0.0, 3.0], 0.0);
        fc.step(0, &fb, &Setpoint::hold([10.0, 0.0, -2.0]), true);
        assert!((fc.status().target_enu_m[2] - 0.35).abs() < 1e-6);
        assert_eq!(fc.medium(), MediumMode::Air);
        // close to it horizontally: stop over the crossing point first (still held above the layer)
        let fb = fb_at([9.5, 0.0, 3.0], 0.0);
        fc.step(1000, &fb, &Setpoint::hold([10.0, 0.0, -2.0]), true);
        let t = fc.status().target_enu_m;
        assert_eq!(t, [10.0, 0.0, 0.35]);
        // over it and slow: descend vertically to the target depth
        let fb = fb_at([10.02, 0.0, 3.0], 0.0);
        fc.step(2000, &fb, &Setpoint::hold([10.0, 0.0, -2.0]), true);
        assert_eq!(fc.status().target_enu_m, [10.0, 0.0, -2.0]);
        // moving fast over it after that does not re-raise the target (no jitter)
        let mut fast = fb_at([10.05, 0.0, 2.0], 0.0);
        fast.velocity_enu_m_s = [0.5, 0.0, -1.0];
        fc.step(3000, &fast, &Setpoint::hold([10.0, 0.0, -2.0]), true);
        assert_eq!(fc.status().target_enu_m[2], -2.0);
        // inside the layer: ENTRY_DECEL, x/y still held at the crossing point
        let fb = fb_at([10.03, 0.01, 0.2], 0.0);
        fc.step(4000, &fb, &Setpoint::hold([10.0, 0.0, -2.0]), true);
        assert_eq!(fc.medium(), MediumMode::EntryDecel);
        let t = fc.status().target_enu_m;
        assert_eq!([t[0], t[1]], [10.0, 0.0]);
    }

    #[test]
    fn test_water_target_above_is_approached_below_the_layer() {
        // Underwater, moving, target above the surface nearby: stop below the layer first.
        let mut fc = FlightController::new(&params());
        let mut fb = fb_at([0.0, 0.0, -1.0], PI);
        fb.velocity_enu_m_s = [0.4, 0.0, 0.0];
        fc.step(0, &fb, &Setpoint::hold([0.2, 0.0, 1.0]), true);
        assert_eq!(fc.medium(), MediumMode::Water);
        assert_eq!(fc.status().target_enu_m, [0.2, 0.0, -0.35]);
        let fb = fb_at([0.2, 0.0, -0.4], PI);
        fc.step(1000, &fb, &Setpoint::hold([0.2, 0.0, 1.0]), true);
        // ready: aim above the layer (rise on buoyancy with the rotors slowing)
        assert_eq!(fc.status().target_enu_m, [0.2, 0.0, 0.35]);
    }

    #[test]
    fn test_apply_params_changes_gains_in_flight() {
        let mut p = params();
        let mut fc = FlightController::new(&p);
        let fb = fb_at([0.0, 0.0, 4.0], 0.0);
        let sp = Setpoint::hold([0.0, 0.0, 5.0]);
        let before = fc.step(0, &fb, &sp, true);
        p.set(Param::SMC_AZ_LAM, 12.0).unwrap();
        fc.apply_params(&p);
        let after = fc.step(1000, &fb, &sp, true);
        assert!(after.rotor_omega_cmd_rad_s[0] > before.rotor_omega_cmd_rad_s[0]);
    }

    #[test]
    fn test_rotation_and_body_frame_drag() {
        // level, yaw 90 deg (body x north): R maps body x to ENU y
        let h = core::f32::consts::FRAC_PI_4;
        let q = [libm::cosf(h), 0.0, 0.0, libm::sinf(h)];
        let r = rotation_body_to_enu(q);
        assert!(
            (r[1][0] - 1.0).abs() < 1e-6 && (r[0][1] + 1.0).abs() < 1e-6,
            "{r:?}"
        );
        // moving north at 0.5 m/s: drag on body x (Sx), 450 * 1.05e-2 * 0.25 = 1.18125 N south
        let d = drag_enu(&r, [0.0, 0.5, 0.0], 450.0, [1.05e-2, 1.96e-2, 4.2e-2]);
        assert!(
            d[0].abs() < 1e-6 && (d[1] + 1.181_25).abs() < 1e-5 && d[2].abs() < 1e-6,
            "{d:?}"
        );
        // yaw 0: the same motion is along body y (Sy): 450 * 1.96e-2 * 0.25 = 2.205 N
        let r0 = rotation_body_to_enu([1.0, 0.0, 0.0, 0.0]);
        let d = drag_enu(&r0, [0.0, 0.5, 0.0], 450.0, [1.05e-2, 1.96e-2, 4.2e-2]);
        assert!((d[1] + 2.205).abs() < 1e-5, "{d:?}");
        // pitched 0.3 rad, moving along x: part of the speed is along body z (Sz) and the drag
        // gets a vertical part; its x part: 450 (Sx c^2 + Sz s^2) * |..| terms, by hand
        let (c, s) = (libm::cosf(0.15), libm::sinf(0.15));
        let r = rotation_body_to_enu([c, 0.0, s, 0.0]);
        let d = drag_enu(&r, [1.0, 0.0, 0.0], 450.0, [1.05e-2, 1.96e-2, 4.2e-2]);
        let (ct, st) = (libm::cosf(0.3), libm::sinf(0.3));
        let (vbx, vbz) = (ct, st); // v_b = R^T (1, 0, 0) = (cos, 0, sin) for pitch +0.3
        let fbx = -450.0 * 1.05e-2 * vbx * vbx;
        let fbz = -450.0 * 4.2e-2 * vbz * vbz;
        assert!((d[0] - (ct * fbx + st * fbz)).abs() < 1e-4, "{d:?}");
        assert!((d[2] - (-st * fbx + ct * fbz)).abs() < 1e-4, "{d:?}");
        assert_eq!(drag_enu(&r, [1.0, 2.0, 3.0], 0.0, [1.0; 3]), [0.0; 3]);
        let z = drag_enu_z(&r, [0.3, -0.2, 0.1], 450.0, [1.05e-2, 1.96e-2, 4.2e-2]);
        let full = drag_enu(&r, [0.3, -0.2, 0.1], 450.0, [1.05e-2, 1.96e-2, 4.2e-2]);
        assert!((z - full[2]).abs() < 1e-7);
    }

    #[test]
    fn test_speed_limit_from_drag_and_reversed_thrust() {
        // water: 0.8 * tan(0.45) * 7.848 N = 3.0331 N against 450 * S v^2
        let f = libm::tanf(0.45) * 7.848;
        let area = [1.05e-2, 1.96e-2, 4.2e-2];
        let lim = |dir: [f32; 2], sy: f32, cy: f32, c: f32, vmax: f32| {
            speed_limit_xy_m_s(dir, sy, cy, f, c, area, vmax)
        };
        // along body y (yaw 0, moving north): sqrt(3.0331 / (450 * 1.96e-2)) = 0.5864 m/s
        let v = lim([0.0, 3.0], 0.0, 1.0, 450.0, 0.6);
        assert!((v - 0.586_4).abs() < 1e-3, "{v}");
        // along body x (yaw 90 deg, moving north): sqrt(3.0331 / (450 * 1.05e-2)) = 0.8012 m/s,
        // so the 0.6 m/s limit stands; with a 2 m/s limit the drag sets it
        assert_eq!(lim([0.0, 3.0], 1.0, 0.0, 450.0, 0.6), 0.6);
        let v = lim([0.0, 0.2], 1.0, 0.0, 450.0, 2.0);
        assert!((v - 0.801_2).abs() < 1e-3, "{v}");
        // 45 deg between the body axes, yaw 0: |drag| / v^2 = 450 sqrt(Sx^2 + Sy^2) / 4
        let want =
            libm::sqrtf(0.8 * f / (450.0 * libm::sqrtf(1.05e-4 * 1.05 + 1.96e-4 * 1.96) / 2.0));
        let v = lim([1.0, 1.0], 0.0, 1.0, 450.0, 5.0);
        assert!((v - want).abs() < 1e-3, "{v} vs {want}");
        // no drag (air) or no direction: the limit; no thrust: the floor
        assert_eq!(lim([1.0, 0.0], 0.0, 1.0, 0.0, 3.5), 3.5);
        assert_eq!(lim([0.0, 0.0], 0.0, 1.0, 450.0, 0.6), 0.6);
        assert_eq!(
            speed_limit_xy_m_s([1.0, 0.0], 0.0, 1.0, 0.0, 450.0, area, 0.6),
            MIN_SPEED_XY_M_S
        );
    }

    #[test]
    fn test_far_water_target_asks_for_the_speed_limit_not_the_tilt_limit() {
        // GIVEN deep, level, yaw 90 deg (north), moving north at LIM_VXY_W, target 20 m north
        // THEN the controller asks for the drag at 0.6 m/s, not more: pitch ~ -atan(1.70 / 7.85)
        // (far from LIM_TILT_W), and the velocity command is at the limit.
        let p = params();
        let mut fc = FlightController::new(&p);
        let h = core::f32::consts::FRAC_PI_4;
        let mut fb = fb_at([0.0, 0.0, -3.0], PI);
        fb.attitude_q = [libm::cosf(h), 0.0, 0.0, libm::sinf(h)];
        fb.euler_rad = [0.0, 0.0, 2.0 * h];
        fb.velocity_enu_m_s = [0.0, p.get(Param::LIM_VXY_W), 0.0];
        let sp = Setpoint {
            yaw_rad: 2.0 * h,
            ..Setpoint::hold([0.0, 20.0, -3.0])
        };
        fc.step(0, &fb, &sp, true);
        let [r, pitch, _] = fc.status().attitude_sp_rad;
        let drag = 450.0 * 1.05e-2 * 0.36;
        let want = -libm::atanf(drag / 7.848);
        assert!(
            (pitch - want).abs() < 0.01 && r.abs() < 1e-3,
            "{pitch} vs {want}"
        );
        // and twice the limit (e.g. a fast moving target ran ahead): it brakes
        fb.velocity_enu_m_s[1] = 1.2;
        fc.step(1000, &fb, &sp, true);
        assert!(fc.status().attitude_sp_rad[1] > 0.0, "{:?}", fc.status());
    }

    #[test]
    fn test_ks_of_eq_20() {
        assert_eq!(medium_ks(1.0, 0.25), 0.0);
        assert_eq!(medium_ks(-1.0, 0.25), 1.0);
        assert!((medium_ks(-0.05, 0.25) - 0.6).abs() < 1e-6);
        assert_eq!(medium_ks(0.0, 0.25), 0.5);
        assert_eq!(medium_ks(f32::NAN, 0.25), 0.0);
    }

    #[test]
    fn test_euler_rates_level_equal_body_rates() {
        let r = euler_rates([0.0; 3], [0.1, -0.2, 0.3]);
        assert!(
            (r[0] - 0.1).abs() < 1e-7 && (r[1] + 0.2).abs() < 1e-7 && (r[2] - 0.3).abs() < 1e-7
        );
    }
}
