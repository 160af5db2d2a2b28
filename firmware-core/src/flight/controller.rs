//! The flight controller and its step: feedback and setpoint in, rotor and arm commands out,
//! through the Figure 5 modes, the setpoint shaped for the mode, the medium's gain set and model
//! terms, the sliding-mode laws and the mixer.

use libm::{cosf, sqrtf, tanf};

use super::catch_up::{CatchUp, CatchUpLimits};
use super::kinematics::{euler_rates_sc, rotation_body_to_enu, AttitudeTrig};
use super::model::{
    drag_enu, drag_enu_z, known_moments, medium_ks, speed_limit_xy_m_s, MediumTerms,
};
use super::shape::Shaper;
use super::{FlightConfig, GainSet, Setpoint};
use crate::control::altitude::{AltitudeControl, AltitudeModel};
use crate::control::attitude::AttitudeControl;
use crate::control::integral::IntegralGains;
use crate::control::position::{PositionControl, ThrustContext, Tracking};
use crate::feedback::{Actuators, Feedback};
use crate::mixer::{effort_from_wrench, Mixer};
use crate::modes::{IntegralAction, MediumMode, ModeEvent, ModeInputs, ModeMachine};
use crate::params::ParamStore;

/// Largest reference acceleration the robust laws take from the setpoint's velocity, per axis
/// [m/s^2]: a smooth path (the Section 5.3 sine: at most 0.25 m/s^2) passes whole, a velocity that
/// jumps (a moving target stopping dead) is left to the feedback as before.
const REF_ACCEL_MAX_M_S2: f32 = 2.0;

/// Index of the air and water gain sets, and of the laws kept per set.
const AIR: usize = 0;
const WATER: usize = 1;

/// The gain set (and model side) `mode` flies with: water with the arms flipped and pushing
/// (ENTRY_DIVE, WATER), air otherwise.
fn gain_set_index(mode: MediumMode) -> usize {
    if mode.is_water_side() {
        WATER
    } else {
        AIR
    }
}

/// Per-gain-set constants derived from the parameters once per [`FlightController::apply_params`]
/// (not per step).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Derived {
    /// Horizontal surface slope k1/k2 of the x/y law [1/s].
    slope_xy_1_s: f32,
    /// Vertical surface slope k1/k2 of the altitude law [1/s].
    slope_z_1_s: f32,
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
            slope_z_1_s: a.k1 / a.k2,
            z_surface_time_s: a.k2 / a.k1,
            z_switch_time_s_kg: a.delta_m_s / (a.lambda_n * a.k2),
            force_xy_max_n: tanf(g.max_tilt_rad.min(1.4)) * vertical_force_n,
        }
    }
}

/// The channels the mixer could not give as asked (saturation priority), for the anti-windup.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct MixerCut {
    /// U1.
    thrust: bool,
    /// U2 or U3.
    roll_pitch: bool,
    /// U4.
    yaw: bool,
}

/// The tracking errors the laws get, limited so the closed loop stays within the speed limits.
#[derive(Clone, Copy, Debug, PartialEq)]
struct LimitedErrors {
    /// Position error x, y, z [m] (z scaled to arrive with x/y).
    err_m: [f32; 3],
    /// Its rate against the feed-forward [m/s].
    err_rate_m_s: [f32; 3],
    /// Horizontal speed limit in the direction of travel [m/s].
    max_speed_xy_m_s: f32,
    /// Limit of the x/y law's position-error speed [m/s] (x/y arrive when z does).
    max_err_speed_xy_m_s: f32,
    /// z's error was scaled down: the vertical speed limit holds the altitude law back.
    z_speed_limited: bool,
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
    /// The robust laws' integrals in use (the gain set's): altitude [N] (the vertical force the
    /// model misses), x/y [m/s^2], roll/pitch/yaw [N m]; 0 with the robust laws off.
    pub integral: Integrals,
}

/// The integrals of one medium's robust laws ([`FlightStatus::integral`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Integrals {
    /// Altitude law: the vertical force the model misses [N].
    pub altitude_n: f32,
    /// x/y law: the horizontal acceleration the model misses, ENU [m/s^2].
    pub position_m_s2: [f32; 2],
    /// Attitude law: the body moments the model misses [N m].
    pub attitude_n_m: [f32; 3],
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
    /// The compound model's terms in air (ks = 0) and submerged (ks = 1), from the vehicle
    /// model at configure: where the vehicle flies nearly all the time, nothing to blend.
    pure_terms: [MediumTerms; 2],
    last_us: Option<u64>,
    last_setpoint: Option<Setpoint>,
    shaper: Shaper,
    /// The shaped feed-forward velocity of the last step [m/s] (for the reference acceleration).
    last_vff_m_s: [f32; 3],
    /// The mode of the last step (a crossing ending starts the catch-up).
    last_mode: Option<MediumMode>,
    /// The robust laws' reference after a crossing (`catch_up`).
    catch_up: CatchUp,
    /// What the mixer could not give at the last step.
    mixer_cut: MixerCut,
    /// The last arm angle [rad] and its cosine.
    arm_cos: (f32, f32),
    effort: [f32; 4],
    status: FlightStatus,
    /// Offboard attitude + thrust, flown in AIR instead of the position laws' (None: never).
    attitude_target: Option<AttitudeTarget>,
}

/// An attitude and collective thrust to fly instead of the position laws' (offboard attitude
/// setpoints, SET_ATTITUDE_TARGET): in AIR only; in every other mode the position laws fly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeTarget {
    /// Roll and pitch (paper Euler angles, ENU/FLU) [rad], held within the air tilt limit; the
    /// yaw is the setpoint's (the navigator's rate-limited heading).
    pub roll_pitch_rad: [f32; 2],
    /// Collective thrust 0..1, PX4's normalised thrust: 0.5 the weight (PX4's default hover
    /// thrust), 1 twice the weight.
    pub thrust_share: f32,
}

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
            pure_terms: [
                MediumTerms::at(&cfg.vehicle, 0.0),
                MediumTerms::at(&cfg.vehicle, 1.0),
            ],
            last_us: None,
            last_setpoint: None,
            shaper: Shaper::default(),
            last_vff_m_s: [0.0; 3],
            last_mode: None,
            catch_up: CatchUp::default(),
            mixer_cut: MixerCut::default(),
            arm_cos: (0.0, 1.0),
            effort: [0.0; 4],
            status: FlightStatus::default(),
            attitude_target: None,
        };
        fc.configure(cfg);
        fc
    }

    /// Fly `target` (attitude and thrust) instead of the position laws while in AIR, from the
    /// next step on; None: the position laws again (their integrals start afresh).
    pub fn set_attitude_target(&mut self, target: Option<AttitudeTarget>) {
        if self.attitude_target.is_some() && target.is_none() {
            for i in 0..2 {
                self.altitude[i].reset();
                self.position[i].reset();
            }
        }
        self.attitude_target = target;
    }

    /// Whether an attitude target is being flown (set, and in AIR).
    pub fn flies_attitude(&self) -> bool {
        self.attitude_target.is_some() && self.modes.state() == MediumMode::Air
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
            // Robust off: every integral's bound is 0, which also clears what it held.
            let off = IntegralGains::OFF;
            let r = g.robust;
            let _ = self.altitude[i].set_integral(r.as_ref().map_or(&off, |r| &r.altitude));
            let _ = self.position[i].set_integral(r.as_ref().map_or(&off, |r| &r.position));
            let _ = self.position[i].set_drag_adaptation(
                r.as_ref().map_or(&off, |r| &r.current),
                r.as_ref().map_or(&off, |r| &r.drag_scale),
            );
            let _ = self.attitude[i].set_integral(
                r.as_ref().map_or(&off, |r| &r.roll_pitch),
                r.as_ref().map_or(&off, |r| &r.yaw),
            );
        }
        if let Some(m) = Mixer::new(cfg.arm_length_m, cfg.omega_max_rad_s) {
            self.mixer = m;
        }
        self.modes.set_config(cfg.modes);
        self.status.integral = Integrals::default(); // the next step reports what is left
        self.cfg = cfg;
        self.derived = [
            Derived::new(&cfg.air, cfg.vehicle.steady_vertical_force_n(false)),
            Derived::new(&cfg.water, cfg.vehicle.steady_vertical_force_n(true)),
        ];
        self.pure_terms = [
            MediumTerms::at(&cfg.vehicle, 0.0),
            MediumTerms::at(&cfg.vehicle, 1.0),
        ];
    }

    /// The compound model's terms at `ks`: the ones of configure at exactly 0 or 1 (the same
    /// values [`MediumTerms::at`] gives there), blended only in the layer.
    #[inline]
    fn medium_terms(&self, ks: f32) -> MediumTerms {
        if ks.to_bits() == 0.0f32.to_bits() {
            self.pure_terms[AIR]
        } else if ks.to_bits() == 1.0f32.to_bits() {
            self.pure_terms[WATER]
        } else {
            MediumTerms::at(&self.cfg.vehicle, ks)
        }
    }

    /// cos(arm angle), computed again only when the angle changed (it rests at 0 or pi but while
    /// the arms turn).
    #[inline]
    fn cos_arm(&mut self, arm_angle_rad: f32) -> f32 {
        let (a, c) = self.arm_cos;
        if a.to_bits() == arm_angle_rad.to_bits() {
            return c;
        }
        let c = cosf(arm_angle_rad);
        self.arm_cos = (arm_angle_rad, c);
        c
    }

    /// Gain set `gi` (AIR or WATER).
    fn gains(&self, gi: usize) -> &GainSet {
        if gi == WATER {
            &self.cfg.water
        } else {
            &self.cfg.air
        }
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

    /// Forget the control laws' state (the robust laws' integrals of both media among it) and the
    /// layer hold (the mode is kept). The autopilot calls it at arming: a new flight may carry
    /// another load.
    pub fn reset(&mut self) {
        self.reset_laws();
        self.shaper.reset();
        self.catch_up.stop();
        self.effort = [0.0; 4];
    }

    /// How long the robust laws' integrals of gain set `gi` may integrate this step: `dt_s`
    /// where the mode lets them (`action`) and the medium model is pure (out of the layer: ks = 0
    /// in air, 1 in water), else 0 (hold). What they feed being saturated holds them too (the
    /// caller, the laws).
    #[inline]
    fn integration_time(gi: usize, action: IntegralAction, ks: f32, dt_s: f32) -> f32 {
        // ks is in [0, 1]: 0 out of the layer above it (air), 1 below it (water)
        let pure_medium = ks == gi as f32;
        if action == IntegralAction::Run && pure_medium {
            dt_s
        } else {
            0.0
        }
    }

    fn reset_laws(&mut self) {
        for i in 0..2 {
            self.altitude[i].reset();
            self.position[i].reset();
            self.attitude[i].reset();
        }
        self.status.integral = Integrals::default();
        self.mixer_cut = MixerCut::default();
    }

    fn idle(&mut self, feedback_valid: bool) -> Actuators {
        self.effort = [0.0; 4];
        self.mixer_cut = MixerCut::default();
        self.status.motors_on = false;
        self.status.saturated = false;
        self.status.feedback_valid = feedback_valid;
        self.status.thrust_body_z_n = 0.0;
        self.status.moment_n_m = [0.0; 3];
        Actuators::idle(self.modes.arm_command_rad())
    }

    /// The time since the last step [s] (0 at the first, at most 0.5); time never runs back.
    fn advance_clock(&mut self, now_us: u64) -> f32 {
        let dt_s = match self.last_us {
            Some(t) if now_us > t => ((now_us - t) as f32 * 1e-6).min(0.5),
            _ => 0.0,
        };
        if self.last_us.is_none_or(|t| now_us >= t) {
            self.last_us = Some(now_us);
        }
        dt_s
    }

    /// `sp` if finite, else the last good one (or holding the current position).
    fn usable_setpoint(&mut self, sp: &Setpoint, fb: &Feedback) -> Setpoint {
        if sp.is_finite() {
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
        }
    }

    /// Step the Figure 5 mode machine on the measured state and the target's altitude.
    fn update_mode(&mut self, dt_s: f32, fb: &Feedback, sp: &Setpoint, armed: bool) -> MediumMode {
        let [roll, pitch, _] = fb.euler_rad;
        let [p, q, _] = fb.rates_body_rad_s;
        let rotor_max = fb
            .rotor_omega_rad_s
            .iter()
            .fold(0.0f32, |a, w| a.max(w.abs()));
        self.modes.update(&ModeInputs {
            dt_s,
            armed,
            altitude_m: fb.clearance_m(),
            surface_m: fb.surface_height_m,
            tilt_rad: roll.abs().max(pitch.abs()),
            rate_rad_s: p.abs().max(q.abs()),
            rotor_max_rad_s: rotor_max,
            arm_angle_rad: fb.arm_angle_rad,
            target_altitude_m: sp.position_enu_m[2],
        });
        self.modes.state()
    }

    /// Gain set `gi`'s horizontal speed limit in direction `dir` (`LIM_VXY_*`, or less where the
    /// water drag does not allow it at the tilt limit: [`speed_limit_xy_m_s`]) [m/s].
    #[inline]
    fn speed_limit_xy(
        &self,
        gi: usize,
        dir: [f32; 2],
        terms: &MediumTerms,
        trig: &AttitudeTrig,
    ) -> f32 {
        speed_limit_xy_m_s(
            dir,
            trig.sin_yaw,
            trig.cos_yaw,
            self.derived[gi].force_xy_max_n,
            terms.drag_coeff,
            self.cfg.vehicle.area_m2,
            self.gains(gi).max_speed_xy_m_s,
        )
    }

    /// The catch-up reference's limits for gain set `gi`: the horizontal speed limit toward
    /// `target` (drag and tilt, `LIM_VXY_*`), the vertical ones, and its acceleration.
    fn catch_up_limits(
        &self,
        gi: usize,
        fb: &Feedback,
        target: [f32; 3],
        terms: &MediumTerms,
        trig: &AttitudeTrig,
        accel_m_s2: f32,
    ) -> CatchUpLimits {
        let gains = self.gains(gi);
        let der = &self.derived[gi];
        let dir = [
            target[0] - fb.position_enu_m[0],
            target[1] - fb.position_enu_m[1],
        ];
        let v_xy = self.speed_limit_xy(gi, dir, terms, trig);
        CatchUpLimits::within(
            [v_xy, gains.max_speed_up_m_s, gains.max_speed_down_m_s],
            [der.slope_xy_1_s, der.slope_z_1_s],
            accel_m_s2,
        )
    }

    /// The errors toward `target` (with feed-forward `vff`) for gain set `gi`, limited so the
    /// closed loop stays within the speed limits (`LIM_V*`; `MOD_LYR_VZ` vertically in the
    /// critical modes) and x/y and z arrive together.
    #[allow(clippy::too_many_arguments)]
    fn limited_errors(
        &self,
        gi: usize,
        critical: bool,
        fb: &Feedback,
        target: [f32; 3],
        vff: [f32; 3],
        terms: &MediumTerms,
        trig: &AttitudeTrig,
    ) -> LimitedErrors {
        let cfg = &self.cfg;
        let gains = self.gains(gi);
        let der = self.derived[gi];
        let [x, y, h] = fb.position_enu_m;
        let v = fb.velocity_enu_m_s;
        let (v_up, v_dn) = if critical {
            (cfg.layer_speed_m_s, cfg.layer_speed_m_s)
        } else {
            (gains.max_speed_up_m_s, gains.max_speed_down_m_s)
        };
        // z: on the limited error the altitude law settles at speed |e_z| / ez_reach (surface
        // slope k1/k2 in series with the switching term's eta_z = lambda k2 / (m delta)).
        let ez_reach = der.z_surface_time_s + der.z_switch_time_s_kg * terms.mass_kg[2];
        // x/y: the velocity command is slope e, limited to the horizontal speed limit.
        let slope_xy = der.slope_xy_1_s;
        let e_full = [x - target[0], y - target[1], h - target[2]];
        let dir = [vff[0] - slope_xy * e_full[0], vff[1] - slope_xy * e_full[1]];
        let v_xy = self.speed_limit_xy(gi, dir, terms, trig);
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
        LimitedErrors {
            err_m: [e_full[0], e_full[1], e_full[2] * k_z],
            err_rate_m_s: [v[0] - vff[0], v[1] - vff[1], v[2] - vff[2]],
            max_speed_xy_m_s: v_xy,
            max_err_speed_xy_m_s: if t_go > 0.0 { exy / t_go } else { v_xy },
            z_speed_limited: k_z < 1.0,
        }
    }

    /// One control step at `now_us` [us]: feedback and setpoint in, rotor and arm commands out.
    /// Non-finite feedback idles the motors (arms held); a non-finite setpoint is ignored in
    /// favour of the last good one (or holding the current position).
    pub fn step(&mut self, now_us: u64, fb: &Feedback, sp: &Setpoint, armed: bool) -> Actuators {
        let dt_s = self.advance_clock(now_us);
        if !feedback_is_finite(fb) {
            return self.idle(false);
        }
        let sp = self.usable_setpoint(sp, fb);
        let mode = self.update_mode(dt_s, fb, &sp, armed);
        let integral_action = mode.integral_action();
        if integral_action == IntegralAction::Reset {
            self.reset_laws();
        }
        // The medium the vehicle is in: from its clearance above the local surface.
        let ks = medium_ks(fb.clearance_m(), self.cfg.modes.eps_m);
        self.status.ks = ks;
        self.status.feedback_valid = true;

        // --- setpoint shaping for the mode: layer hold, crossing approach ---
        let (target, vff) = self.shaper.shape(&self.cfg.crossing, mode, fb, &sp);
        let mut last_vff = self.last_vff_m_s;
        self.last_vff_m_s = vff;
        let yaw_sp = sp.yaw_rad;
        self.status.target_enu_m = target;
        let pure = matches!(mode, MediumMode::Air | MediumMode::Water);
        let crossing_ended = pure && self.last_mode.is_some_and(|m| m.is_critical());
        self.last_mode = Some(mode);

        if !armed || !self.modes.motors_allowed(fb.arm_angle_rad) {
            self.catch_up.stop();
            self.status.attitude_sp_rad = [0.0, 0.0, yaw_sp];
            return self.idle(true);
        }

        // --- compound multi-model: gain set by arm configuration, model terms blended by ks ---
        let gi = gain_set_index(mode);
        let thrust_sign = if gi == WATER { -1.0 } else { 1.0 };
        let robust = self.gains(gi).robust.is_some();
        let cos_arm = self.cos_arm(fb.arm_angle_rad);
        let veh = &self.cfg.vehicle;
        let terms = self.medium_terms(ks);
        let v = fb.velocity_enu_m_s;
        // The trigonometry of the attitude, once, from the quaternion (no libm calls).
        let rot = rotation_body_to_enu(fb.attitude_q);
        let trig = AttitudeTrig::new(&rot, fb.euler_rad);

        // --- robust: after a crossing, fly a reference that catches up with the target ---
        let cu_accel = self.gains(gi).robust.map_or(0.0, |r| r.catch_up_accel_m_s2);
        let (target, vff) = if pure && cu_accel > 0.0 {
            if crossing_ended {
                self.catch_up.start(fb.position_enu_m, v);
                last_vff = v;
            }
            if self.catch_up.active() {
                let l = self.catch_up_limits(gi, fb, target, &terms, &trig, cu_accel);
                let (r, rv) = self.catch_up.step(fb.position_enu_m, target, vff, dt_s, &l);
                self.last_vff_m_s = rv;
                (r, rv)
            } else {
                (target, vff)
            }
        } else {
            self.catch_up.stop();
            (target, vff)
        };

        // --- errors, limited so the closed loop stays within the speed limits ---
        let lim = self.limited_errors(gi, mode.is_critical(), fb, target, vff, &terms, &trig);
        let (e, e_dot) = (lim.err_m, lim.err_rate_m_s);

        // Water drag as the plant has it (spec: body frame, per axis), turned into ENU. The
        // paper's law cancels it at the measured velocity (eq. 24's B); cancelling all of it is
        // positive feedback wherever the model's drag exceeds the real one (issue 8's runaway).
        // The robust law cancels it only up to the commanded vertical velocity v_cz = v_ff -
        // (k1/k2) e_z (on the surface), as the x/y law feeds it forward: at the smaller of the
        // two where they agree in sign, else not at all. Faster than asked, the drag is not
        // cancelled any further; at rest nothing is cancelled that is not there.
        let (drag_coeff, area) = (terms.drag_coeff, veh.area_m2);
        let v_drag = if robust {
            let v_cz = vff[2] - self.derived[gi].slope_z_1_s * e[2];
            [v[0], v[1], drag_velocity(v[2], v_cz)]
        } else {
            v
        };
        let drag_z_n = drag_enu_z(&rot, v_drag, drag_coeff, area);

        // The reference acceleration of eq. (24) (z_d_ddot) and of the x/y law: the robust laws
        // take it from the setpoint's velocity; the paper's laws as ported had none (0).
        let a_ref = if robust {
            reference_accel(vff, last_vff, dt_s)
        } else {
            [0.0; 3]
        };

        if robust {
            // --- anti-windup: what each integral feeds, cut at the last mix or by a limit now,
            // holds it (the x/y law checks its own speed and tilt limits) ---
            let dt = Self::integration_time(gi, integral_action, ks, dt_s);
            let c = self.mixer_cut;
            let hold = |cut: bool| if cut { 0.0 } else { dt };
            self.altitude[gi].set_integration(hold(c.thrust || lim.z_speed_limited));
            // the catch-up is a transient flown near the speed limit: the x/y integral learns
            // nothing from it, the drag model (velocity dependent) does
            let cu = self.catch_up.active();
            self.position[gi].set_integration(if cu { 0.0 } else { dt });
            self.position[gi].set_adaptation(dt);
            let rp = hold(c.roll_pitch);
            self.attitude[gi].set_integration([rp, rp, hold(c.yaw)]);
        }
        // --- altitude SMC, eqs. (23)-(26) ---
        let accel_z =
            (terms.buoyancy_n - veh.mass_kg * veh.gravity_m_s2 + drag_z_n) / terms.mass_kg[2];
        let alt = self.altitude[gi].update(
            e[2],
            e_dot[2],
            a_ref[2],
            &AltitudeModel {
                tilt_cos: trig.tilt_cos,
                mass_kg: terms.mass_kg[2],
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
                ff_accel_m_s2: [a_ref[0], a_ref[1]],
                max_speed_m_s: lim.max_speed_xy_m_s,
                max_err_speed_m_s: lim.max_err_speed_xy_m_s,
            },
            &ThrustContext {
                vertical_force_n: alt.vertical_force_n,
                mass_kg: [terms.mass_kg[0], terms.mass_kg[1]],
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
        let mut att_sp = [pos.roll_rad, pos.pitch_rad, yaw_sp];
        let mut thrust_n = alt.thrust_n;
        if let Some(t) = self.attitude_target.filter(|_| mode == MediumMode::Air) {
            // Offboard attitude: the laws above ran for their state only; their integrals
            // start afresh when it ends (set_attitude_target).
            let tilt = self.gains(gi).max_tilt_rad;
            att_sp = [
                t.roll_pitch_rad[0].clamp(-tilt, tilt),
                t.roll_pitch_rad[1].clamp(-tilt, tilt),
                yaw_sp,
            ];
            // PX4's normalised thrust with its default hover thrust 0.5 (MPC_THR_HOVER): 0.5
            // carries the weight, 1 twice it (as far as the rotors give: the mixer cuts).
            thrust_n = t.thrust_share.clamp(0.0, 1.0) * 2.0 * veh.mass_kg * veh.gravity_m_s2;
        }
        self.status.attitude_sp_rad = att_sp;

        // --- attitude SMC, eq. (28) ---
        let j_k = terms.inertia_kg_m2;
        if self.attitude[gi].inertia_kg_m2() != j_k {
            // changes only with ks (in the layer); out of it the check is not repeated
            let _ = self.attitude[gi].set_inertia(j_k);
        }
        let euler_rates = euler_rates_sc(&trig, fb.rates_body_rad_s);
        let [roll, pitch, yaw] = fb.euler_rad;
        let err = [roll - att_sp[0], pitch - att_sp[1], yaw - att_sp[2]];
        let known = known_moments(fb, &rot, cos_arm, veh, terms.buoyancy_n, j_k);
        let att = self.attitude[gi].update(err, euler_rates, known);

        // --- mixer: inverse of eq. (4), arm-flip sign, medium coefficients, saturation priority ---
        let Some(effort) = effort_from_wrench(thrust_n, att.moment_n_m, cos_arm) else {
            return self.idle(true);
        };
        let mix = self.mixer.mix(effort, &terms.rotors);
        if !(alt.valid && pos.valid && att.valid && mix.valid) {
            return self.idle(true);
        }
        if robust {
            // what the mixer cut this step holds the integrals it feeds at the next
            self.mixer_cut = if mix.saturated {
                let cut = |j: usize| saturated_channel(effort[j], mix.effort[j]);
                MixerCut {
                    thrust: cut(0),
                    roll_pitch: cut(1) || cut(2),
                    yaw: cut(3),
                }
            } else {
                MixerCut::default()
            };
            self.status.integral = Integrals {
                altitude_n: alt.integral_n,
                position_m_s2: pos.integral_m_s2,
                attitude_n_m: att.integral_n_m,
            };
        }
        self.effort = mix.effort;
        self.status.thrust_body_z_n = thrust_n;
        self.status.moment_n_m = att.moment_n_m;
        self.status.saturated = mix.saturated;
        self.status.motors_on = true;
        Actuators {
            rotor_omega_cmd_rad_s: mix.omega_rad_s,
            arm_angle_cmd_rad: self.modes.arm_command_rad(),
        }
    }
}

/// The reference acceleration [m/s^2]: the feed-forward velocity's change since the last step,
/// each axis limited to [`REF_ACCEL_MAX_M_S2`]; 0 at the first step.
#[inline(always)]
fn reference_accel(vff: [f32; 3], last_vff: [f32; 3], dt_s: f32) -> [f32; 3] {
    if dt_s <= 0.0 {
        return [0.0; 3];
    }
    let k = 1.0 / dt_s;
    let a = |i: usize| ((vff[i] - last_vff[i]) * k).clamp(-REF_ACCEL_MAX_M_S2, REF_ACCEL_MAX_M_S2);
    [a(0), a(1), a(2)]
}

/// The vertical velocity the robust altitude law cancels drag at [m/s]: the measured `v`, but no
/// faster than the commanded `v_c`, and 0 where they differ in sign.
#[inline]
fn drag_velocity(v: f32, v_c: f32) -> f32 {
    if v * v_c <= 0.0 {
        0.0
    } else if v > 0.0 {
        v.min(v_c)
    } else {
        v.max(v_c)
    }
}

/// Whether the mixer gave less (or other) than asked on one channel of U1..U4: beyond f32
/// round-off of the square-and-root trip.
fn saturated_channel(asked: f32, got: f32) -> bool {
    (asked - got).abs() > 1e-3 * (1.0 + asked.abs())
}

/// Whether every feedback value is finite. One sum checks them all: a NaN or an infinity makes
/// it NaN or infinite, finite values keep it finite unless it overflows (values beyond ~1e37,
/// no physical state: refused as well). Cheaper than a test per value.
fn feedback_is_finite(fb: &Feedback) -> bool {
    let mut z = fb.arm_angle_rad;
    for a in [
        fb.position_enu_m,
        fb.velocity_enu_m_s,
        fb.euler_rad,
        fb.rates_body_rad_s,
    ] {
        z += a[0] + a[1] + a[2];
    }
    for a in [fb.attitude_q, fb.rotor_omega_rad_s] {
        z += a[0] + a[1] + a[2] + a[3];
    }
    z.is_finite()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flight::fb_at;
    use crate::params::Param;
    use core::f32::consts::PI;

    fn params() -> ParamStore {
        ParamStore::new()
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
    fn test_pure_medium_terms_follow_the_vehicle_model() {
        // GIVEN a controller whose vehicle model changes in flight (heavier, bigger)
        let mut p = params();
        let mut fc = FlightController::new(&p);
        p.set(Param::VEH_MASS, 1.5).unwrap();
        p.set(Param::VEH_VOLUME, 2.4e-3).unwrap();
        fc.apply_params(&p);
        // THEN the terms in air, submerged and in the layer are the blend of the new model
        for ks in [0.0, 1.0, 0.25] {
            assert_eq!(
                fc.medium_terms(ks),
                MediumTerms::at(&fc.cfg.vehicle, ks),
                "{ks}"
            );
        }
        assert_eq!(fc.medium_terms(0.0).mass_kg, [1.5; 3]);
        assert!(fc.medium_terms(1.0).buoyancy_n > 23.0, "rho g V of 2.4 l");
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

    /// A controller on `p` and a clock: each call is one 1 ms step.
    struct Flight {
        fc: FlightController,
        now_us: u64,
    }

    impl Flight {
        fn new(p: &ParamStore) -> Self {
            Self {
                fc: FlightController::new(p),
                now_us: 0,
            }
        }

        fn steps(&mut self, n: usize, fb: &Feedback, target: [f32; 3]) -> Actuators {
            let mut out = Actuators::idle(0.0);
            for _ in 0..n {
                self.now_us += 1000;
                out = self.fc.step(self.now_us, fb, &Setpoint::hold(target), true);
            }
            out
        }
    }

    fn robust_off() -> ParamStore {
        let mut p = params();
        p.set(Param::SMC_A_ROBUST, 0.0).unwrap();
        p.set(Param::SMC_W_ROBUST, 0.0).unwrap();
        p
    }

    #[test]
    fn test_robust_laws_are_on_by_default_and_off_is_the_paper_law() {
        // GIVEN a hover 5 cm below the target WHEN flown 0.5 s THEN with the defaults the air
        // altitude integral has learnt a missing lift; with the switch off nothing integrates and
        // the step is the paper law's
        let fb = fb_at([0.0, 0.0, 1.95], 0.0);
        let mut on = Flight::new(&params());
        let mut off = Flight::new(&robust_off());
        assert!(on.fc.config().air.robust.is_some() && off.fc.config().water.robust.is_none());
        let first = (
            on.steps(1, &fb, [0.0, 0.0, 2.0]),
            off.steps(1, &fb, [0.0, 0.0, 2.0]),
        );
        assert_eq!(
            first.0, first.1,
            "no integral yet, no feed-forward: the same step"
        );
        on.steps(500, &fb, [0.0, 0.0, 2.0]);
        let b = off.steps(500, &fb, [0.0, 0.0, 2.0]);
        assert!(
            on.fc.status().integral.altitude_n < -0.1,
            "{:?}",
            on.fc.status()
        );
        assert_eq!(off.fc.status().integral, Integrals::default());
        assert_eq!(
            b, first.1,
            "the paper law has no state: the same output every step"
        );
    }

    #[test]
    fn test_each_medium_keeps_its_own_integrals_across_a_crossing() {
        use MediumMode as M;
        let mut f = Flight::new(&params());
        // GIVEN the air altitude integral learnt in a hover below the target
        f.steps(500, &fb_at([0.0, 0.0, 1.95], 0.0), [0.0, 0.0, 2.0]);
        let d_air = f.fc.altitude[AIR].integral_n();
        assert!(d_air < 0.0);
        // WHEN the vehicle crosses (target below: ENTRY_DECEL, ENTRY_FLIP, arms at pi: ENTRY_DIVE)
        let below = [0.0, 0.0, -1.0];
        f.steps(2, &fb_at([0.0, 0.0, -0.05], 0.0), below);
        assert_eq!(f.fc.medium(), M::EntryFlip);
        f.steps(1, &fb_at([0.0, 0.0, -0.05], PI), below);
        assert_eq!(f.fc.medium(), M::EntryDive);
        // THEN the dive through the layer uses the water set, holding it (nothing learnt yet)
        f.steps(200, &fb_at([0.0, 0.0, -0.2], PI), below);
        assert_eq!(f.fc.status().integral.altitude_n, 0.0);
        // and in WATER the water set learns on its own; the air estimate is kept, not used
        f.steps(500, &fb_at([0.0, 0.0, -1.05], PI), below);
        assert_eq!(f.fc.medium(), M::Water);
        let d_water = f.fc.altitude[WATER].integral_n();
        let used = f.fc.status().integral.altitude_n; // what the last output used: a step older
        assert!(
            d_water < 0.0 && (used - d_water).abs() < 2e-3,
            "{d_water} {used}"
        );
        assert_eq!(f.fc.altitude[AIR].integral_n(), d_air);
    }

    #[test]
    fn test_after_the_entry_a_catch_up_is_flown_and_the_drag_model_learns() {
        use MediumMode as M;
        // GIVEN a crossing down (as above) with the target 1 m east of where x, y were held
        let below = [1.0, 0.0, -1.0];
        for (p, robust) in [(params(), true), (robust_off(), false)] {
            let mut f = Flight::new(&p);
            f.steps(2, &fb_at([0.0, 0.0, -0.05], 0.0), below);
            f.steps(1, &fb_at([0.0, 0.0, -0.05], PI), below);
            f.steps(200, &fb_at([0.0, 0.0, -0.2], PI), below);
            assert_eq!(f.fc.medium(), M::EntryDive);
            assert!(!f.fc.catch_up.active());
            // WHEN WATER begins (a vehicle that does not follow: at rest, 5 cm below the target)
            let fb = fb_at([0.0, 0.0, -1.05], PI);
            f.steps(1, &fb, below);
            assert_eq!(f.fc.medium(), M::Water);
            // THEN robust: the laws fly the catch-up reference, not the 1 m step
            assert_eq!(f.fc.catch_up.active(), robust);
            f.steps(300, &fb, below);
            let d = f.fc.position[WATER].integral_m_s2();
            let c = f.fc.position[WATER].drag_adaptation().current_m_s();
            if robust {
                // the x/y integral holds through the catch-up; the drag model learns (the
                // vehicle lags the reference's eastward velocity: a current against it)
                assert_eq!(d, [0.0; 2]);
                assert!(c[0] < 0.0 && c[1] == 0.0, "{c:?}");
                assert!(f.fc.catch_up.active());
            } else {
                assert_eq!((d, c), ([0.0; 2], [0.0; 2]));
            }
            // air has no drag model: nothing to adapt there
            assert!(!f.fc.position[AIR].drag_adaptation().enabled());
        }
    }

    #[test]
    fn test_drag_is_cancelled_no_faster_than_commanded() {
        // measured and commanded agree in sign: the smaller; faster than asked (the runaway of
        // a model whose drag exceeds the real one): the commanded; at rest or opposite: none
        assert_eq!(drag_velocity(0.3, 0.5), 0.3);
        assert_eq!(drag_velocity(2.0, 0.5), 0.5);
        assert_eq!(drag_velocity(-2.0, -0.6), -0.6);
        assert_eq!(drag_velocity(-0.2, -0.6), -0.2);
        assert_eq!(drag_velocity(0.0, 0.5), 0.0);
        assert_eq!(drag_velocity(0.4, -0.5), 0.0);
    }

    #[test]
    fn test_layer_surface_mode_and_arming_hold_or_reset() {
        // GIVEN AIR inside the layer (taking off from the surface: ks > 0) THEN no integration
        let mut f = Flight::new(&params());
        f.steps(500, &fb_at([0.0, 0.0, 0.1], 0.0), [0.0, 0.0, 0.15]);
        assert_eq!(f.fc.medium(), MediumMode::Air);
        assert_eq!(f.fc.status().integral, Integrals::default());
        // out of it, it learns; a reset (the autopilot's, at arming) forgets both media's
        f.steps(500, &fb_at([0.0, 0.0, 1.95], 0.0), [0.0, 0.0, 2.0]);
        assert!(f.fc.altitude[AIR].integral_n() < 0.0);
        f.fc.reset();
        assert_eq!(f.fc.altitude[AIR].integral_n(), 0.0);
        assert_eq!(f.fc.status().integral, Integrals::default());
        // GIVEN learnt integrals WHEN the machine falls back to SURFACE THEN both sets are reset
        f.steps(500, &fb_at([0.0, 0.0, 1.95], 0.0), [0.0, 0.0, 2.0]);
        f.fc.modes = ModeMachine::in_state(f.fc.cfg.modes, MediumMode::Surface);
        f.steps(1, &fb_at([0.0, 0.0, 1.95], 0.0), [0.0, 0.0, 2.0]);
        assert_eq!(f.fc.altitude[AIR].integral_n(), 0.0);
        assert_eq!(f.fc.position[AIR].integral_m_s2(), [0.0; 2]);
        assert_eq!(f.fc.attitude[WATER].integral_n_m(), [0.0; 3]);
    }

    #[test]
    fn test_a_saturated_thrust_holds_the_altitude_integral() {
        // GIVEN rotors that cannot lift the vehicle (MOT_OMEGA_MAX 150 rad/s, hover needs 202)
        // WHEN hovering 5 cm below the target THEN the mixer cuts U1 every step: no integration
        let mut p = params();
        p.set(Param::MOT_OMEGA_MAX, 150.0).unwrap();
        let mut f = Flight::new(&p);
        f.steps(500, &fb_at([0.0, 0.0, 1.95], 0.0), [0.0, 0.0, 2.0]);
        assert!(f.fc.status().saturated);
        assert_eq!(f.fc.altitude[AIR].integral_n(), 0.0);
        // the same with the rotors able to: it integrates
        let mut f = Flight::new(&params());
        f.steps(500, &fb_at([0.0, 0.0, 1.95], 0.0), [0.0, 0.0, 2.0]);
        assert!(!f.fc.status().saturated && f.fc.altitude[AIR].integral_n() < 0.0);
    }

    #[test]
    fn test_switching_the_robust_laws_off_in_flight_clears_them() {
        let mut p = params();
        let mut f = Flight::new(&p);
        let fb = fb_at([0.0, 0.0, 1.95], 0.0);
        f.steps(500, &fb, [0.0, 0.0, 2.0]);
        assert!(f.fc.altitude[AIR].integral_n() < 0.0);
        p.set(Param::SMC_A_ROBUST, 0.0).unwrap();
        f.fc.apply_params(&p);
        let a = f.steps(1, &fb, [0.0, 0.0, 2.0]);
        assert_eq!(f.fc.altitude[AIR].integral_n(), 0.0);
        assert_eq!(a, Flight::new(&robust_off()).steps(1, &fb, [0.0, 0.0, 2.0]));
    }

    #[test]
    fn test_reference_acceleration_from_the_setpoint_velocity() {
        // GIVEN on target, moving up with the setpoint, whose velocity grows 1 m/s^2
        // THEN the robust law asks U1 = m (g + 1) = 12.972 N; the paper's law m g = 11.772 N
        let mut fb = fb_at([0.0, 0.0, 2.0], 0.0);
        for (p, want) in [(params(), 12.972), (robust_off(), 11.772)] {
            let mut fc = FlightController::new(&p);
            for k in 0..3u64 {
                let v = 0.5 + 1e-3 * k as f32;
                fb.velocity_enu_m_s = [0.0, 0.0, v];
                let sp = Setpoint {
                    velocity_enu_m_s: [0.0, 0.0, v],
                    ..Setpoint::hold([0.0, 0.0, 2.0])
                };
                fc.step(k * 1000, &fb, &sp, true);
            }
            let u1 = fc.status().thrust_body_z_n;
            assert!((u1 - want).abs() < 0.01, "U1 {u1}, want {want}");
        }
    }

    #[test]
    fn test_vertical_drag_is_fed_forward_at_the_commanded_velocity() {
        // GIVEN deep, level, on the target but sinking at 0.5 m/s (arms at pi, thrust along -z_b)
        // THEN the paper's law counts the drag of the measured 0.5 m/s (up, 0.5 rho Cd Sz v^2 =
        // 450 * 4.2e-2 * 0.25 = 4.725 N) as help and pushes down harder by that; the robust law
        // takes the drag at the commanded velocity (0 on target) and does not
        let mut fb = fb_at([0.0, 0.0, -2.0], PI);
        fb.velocity_enu_m_s = [0.0, 0.0, -0.5];
        let sp = Setpoint::hold([0.0, 0.0, -2.0]);
        let u1 = |p: &ParamStore| {
            let mut fc = FlightController::new(p);
            fc.step(0, &fb, &sp, true);
            fc.status().thrust_body_z_n
        };
        let (robust, paper) = (u1(&params()), u1(&robust_off()));
        assert!((paper - robust + 4.725).abs() < 1e-3, "{paper} {robust}");
    }
}
