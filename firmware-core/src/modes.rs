//! The medium state machine of the paper's Figure 5: air mode, the critical adjustment inside the
//! transition layer |h| <= eps in both directions, and underwater mode.
//!
//! ```text
//!   AIR --target below, h<=eps--> ENTRY_DECEL --rotors slowed, level, h<=0--> ENTRY_FLIP
//!    ^                                                                        | arms at pi
//!    | h>eps                                                                  v
//!   EXIT_ACCEL <--arms at 0-- EXIT_FLIP <--target above, h>=-eps,--  WATER <--h<-eps-- ENTRY_DIVE
//!                                          rotors slowed, level
//!   any timeout --> SURFACE (motors idle, arms back to the configuration it came from)
//!   SURFACE --after MOD_RETRY_S, arms at 0 / pi--> AIR / WATER
//! ```
//!
//! Air to water: decelerate the rotors onto the water, turn the arms 180 degrees with the motors
//! idle, push down through the layer. Water to air: rise on buoyancy with the rotors slowed, turn
//! the arms back, accelerate and climb out. Every transition goes through one funnel
//! ([`ModeMachine::set_state`]) that queues a [`ModeEvent`] (for STATUSTEXT). See `docs/modes.md`.

use crate::control::all_finite;
use core::f32::consts::PI;
use core::fmt;

/// Medium mode of the vehicle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MediumMode {
    /// Air mode: arms at 0, air gains.
    Air,
    /// Air to water, "decelerated adjustment": vertical descent onto the water, rotors slowing.
    EntryDecel,
    /// Air to water: arms turning 0 -> pi, motors idle.
    EntryFlip,
    /// Air to water: reversed thrust pushes the vehicle down through the layer.
    EntryDive,
    /// Underwater mode: arms at pi, water gains.
    Water,
    /// Water to air: arms turning pi -> 0, motors idle, floating in the layer.
    ExitFlip,
    /// Water to air, "accelerated adjustment": rotors accelerate, vertical climb out of the layer.
    ExitAccel,
    /// Fallback after a timeout: motors idle, floating, arms commanded to a safe configuration.
    Surface,
}

impl MediumMode {
    /// Every mode, in numbering order.
    pub const ALL: [MediumMode; 8] = [
        MediumMode::Air,
        MediumMode::EntryDecel,
        MediumMode::EntryFlip,
        MediumMode::EntryDive,
        MediumMode::Water,
        MediumMode::ExitFlip,
        MediumMode::ExitAccel,
        MediumMode::Surface,
    ];

    /// Stable number of the mode (logs, telemetry): its index in [`MediumMode::ALL`].
    pub fn number(self) -> u8 {
        match self {
            MediumMode::Air => 0,
            MediumMode::EntryDecel => 1,
            MediumMode::EntryFlip => 2,
            MediumMode::EntryDive => 3,
            MediumMode::Water => 4,
            MediumMode::ExitFlip => 5,
            MediumMode::ExitAccel => 6,
            MediumMode::Surface => 7,
        }
    }

    /// Name as printed by `Display`.
    pub fn name(self) -> &'static str {
        match self {
            MediumMode::Air => "AIR",
            MediumMode::EntryDecel => "ENTRY_DECEL",
            MediumMode::EntryFlip => "ENTRY_FLIP",
            MediumMode::EntryDive => "ENTRY_DIVE",
            MediumMode::Water => "WATER",
            MediumMode::ExitFlip => "EXIT_FLIP",
            MediumMode::ExitAccel => "EXIT_ACCEL",
            MediumMode::Surface => "SURFACE",
        }
    }

    /// One of the critical (transition-layer) phases of Figure 5.
    pub fn is_critical(self) -> bool {
        matches!(
            self,
            MediumMode::EntryDecel
                | MediumMode::EntryFlip
                | MediumMode::EntryDive
                | MediumMode::ExitFlip
                | MediumMode::ExitAccel
        )
    }

    /// Whether the mode flies with the water model and gains (arms at pi).
    pub fn is_water_side(self) -> bool {
        matches!(self, MediumMode::EntryDive | MediumMode::Water)
    }

    /// Whether the mode ever drives the rotors.
    pub fn drives_rotors(self) -> bool {
        !matches!(
            self,
            MediumMode::EntryFlip | MediumMode::ExitFlip | MediumMode::Surface
        )
    }

    /// What the control laws' integral states (one set per medium) may do in this mode; the laws
    /// obey, the machine never reads them (`docs/control.md`, "Crossings").
    pub fn integral_action(self) -> IntegralAction {
        match self {
            // out of the layer with a pure medium model: learn what the model misses
            MediumMode::Air | MediumMode::Water => IntegralAction::Run,
            // the layer and the flips: the blended model and the idle rotors teach nothing
            MediumMode::EntryDecel
            | MediumMode::EntryFlip
            | MediumMode::EntryDive
            | MediumMode::ExitFlip
            | MediumMode::ExitAccel => IntegralAction::Hold,
            // a crossing that timed out may have failed on a wrong estimate: start afresh
            MediumMode::Surface => IntegralAction::Reset,
        }
    }
}

/// What the control laws' integral states may do ([`MediumMode::integral_action`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntegralAction {
    /// Integrate (where nothing the integral feeds is saturated).
    Run,
    /// Keep the value, use it, do not integrate.
    Hold,
    /// Forget both media's states.
    Reset,
}

impl fmt::Display for MediumMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a transition happened.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cause {
    /// The target is below the surface.
    TargetBelow,
    /// The target is above the surface.
    TargetAbove,
    /// Guards passed: rotors slowed and attitude level.
    RotorsSlowed,
    /// The arms reached the commanded configuration.
    FlipComplete,
    /// The vehicle left the layer downwards (h < -eps).
    BelowLayer,
    /// The vehicle left the layer upwards (h > eps).
    AboveLayer,
    /// The phase took longer than its timeout.
    Timeout,
    /// The motors are off (disarmed, or armed with the motors stopped, e.g. floating in HOLD
    /// after an abandoned crossing): mode follows the measured arm configuration.
    Disarmed,
    /// Retry after a fallback.
    Retry,
    /// The first update found the arms in this configuration.
    Boot,
}

impl Cause {
    fn text(self) -> &'static str {
        match self {
            Cause::TargetBelow => "target below",
            Cause::TargetAbove => "target above",
            Cause::RotorsSlowed => "rotors slowed",
            Cause::FlipComplete => "flip done",
            Cause::BelowLayer => "below layer",
            Cause::AboveLayer => "above layer",
            Cause::Timeout => "timeout",
            Cause::Disarmed => "motors off",
            Cause::Retry => "retry",
            Cause::Boot => "boot",
        }
    }
}

/// Why a requested crossing is not started (yet).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// Target on the other side of the surface while disarmed.
    Disarmed,
    /// Flip wanted but the attitude is not level (or still rotating).
    Tilted,
}

/// A mode event, for STATUSTEXT and logs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModeEvent {
    /// A transition.
    Changed {
        /// Mode before.
        from: MediumMode,
        /// Mode after.
        to: MediumMode,
        /// Why.
        cause: Cause,
    },
    /// A crossing that was asked for but refused (reported once per request).
    Refused {
        /// Mode that stays.
        mode: MediumMode,
        /// Why.
        why: Refusal,
    },
}

impl fmt::Display for ModeEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModeEvent::Changed { from, to, cause } => {
                write!(f, "Mode {from} -> {to}: {}", cause.text())
            }
            // Not level is a wait, normal before most crossings (the flip goes ahead once the
            // vehicle levels); only disarmed is a refusal.
            ModeEvent::Refused {
                mode,
                why: Refusal::Tilted,
            } => write!(f, "Crossing in {mode}: waiting for level"),
            ModeEvent::Refused {
                mode,
                why: Refusal::Disarmed,
            } => write!(f, "Crossing refused in {mode}: disarmed"),
        }
    }
}

/// Guards, timeouts and the layer of the machine (from the MOD_* / MED_EPS parameters).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeConfig {
    /// Transition layer half-thickness eps of eq. (20) [m].
    pub eps_m: f32,
    /// Attitude level guard: |roll|, |pitch| at most this [rad].
    pub tilt_ok_rad: f32,
    /// Attitude level guard: |p|, |q| at most this [rad/s].
    pub rate_ok_rad_s: f32,
    /// Rotors-slowed guard: every measured rotor speed at most this [rad/s].
    pub rotor_slow_rad_s: f32,
    /// Flip-complete guard: measured arm angle within this of the target [rad].
    pub arm_tol_rad: f32,
    /// Timeout of ENTRY_DECEL [s].
    pub decel_timeout_s: f32,
    /// Timeout of ENTRY_FLIP and EXIT_FLIP [s].
    pub flip_timeout_s: f32,
    /// Timeout of ENTRY_DIVE [s].
    pub dive_timeout_s: f32,
    /// Timeout of EXIT_ACCEL [s].
    pub exit_timeout_s: f32,
    /// Time in SURFACE before a retry [s].
    pub retry_s: f32,
}

/// What the machine looks at each step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeInputs {
    /// Time since the last update [s].
    pub dt_s: f32,
    /// Motors armed.
    pub armed: bool,
    /// Clearance of the CG above the local surface [m] (the altitude on flat water).
    pub altitude_m: f32,
    /// The local surface's measured height above the mean level [m] (altitude less clearance;
    /// 0 on flat water): how much the sea moves, for the hysteresis of the layer exits.
    pub surface_m: f32,
    /// max(|roll|, |pitch|) [rad].
    pub tilt_rad: f32,
    /// max(|p|, |q|) [rad/s].
    pub rate_rad_s: f32,
    /// Largest measured rotor speed [rad/s].
    pub rotor_max_rad_s: f32,
    /// Measured arm angle [rad].
    pub arm_angle_rad: f32,
    /// Altitude of the position target [m]; below 0 means "go underwater".
    pub target_altitude_m: f32,
}

const EVENT_CAPACITY: usize = 8;

/// How long the machine remembers a wave's height [s] (a few periods of a coastal sea).
const SEA_MEMORY_S: f32 = 20.0;

/// The Figure 5 state machine. Pure: no clock, time comes in as `dt_s`.
#[derive(Clone, Debug, PartialEq)]
pub struct ModeMachine {
    cfg: ModeConfig,
    state: MediumMode,
    time_in_state_s: f32,
    surface_arm_cmd_rad: f32,
    refused: Option<Refusal>,
    booted: bool,
    /// The sea's recent excursion [m]: the peak |surface_m| seen, decaying over SEA_MEMORY_S.
    sea_m: f32,
    events: [Option<ModeEvent>; EVENT_CAPACITY],
    head: usize,
    len: usize,
}

impl ModeMachine {
    /// A machine in AIR; the first update moves it to the mode of the measured arm configuration.
    pub fn new(cfg: ModeConfig) -> Self {
        Self {
            cfg,
            state: MediumMode::Air,
            time_in_state_s: 0.0,
            surface_arm_cmd_rad: 0.0,
            refused: None,
            booted: false,
            sea_m: 0.0,
            events: [None; EVENT_CAPACITY],
            head: 0,
            len: 0,
        }
    }

    /// A machine already in `state` (tests, restarts); no event is queued.
    pub fn in_state(cfg: ModeConfig, state: MediumMode) -> Self {
        let mut m = Self::new(cfg);
        m.state = state;
        m.booted = true;
        m.surface_arm_cmd_rad = 0.0;
        m
    }

    /// Replace guards and timeouts (parameter change); the state is kept.
    pub fn set_config(&mut self, cfg: ModeConfig) {
        self.cfg = cfg;
    }

    /// Guards and timeouts in use.
    pub fn config(&self) -> &ModeConfig {
        &self.cfg
    }

    /// Current mode.
    pub fn state(&self) -> MediumMode {
        self.state
    }

    /// Time spent in the current mode [s].
    pub fn time_in_state_s(&self) -> f32 {
        self.time_in_state_s
    }

    /// Arm angle the current mode commands [rad].
    pub fn arm_command_rad(&self) -> f32 {
        match self.state {
            MediumMode::Air
            | MediumMode::EntryDecel
            | MediumMode::ExitFlip
            | MediumMode::ExitAccel => 0.0,
            MediumMode::EntryFlip | MediumMode::EntryDive | MediumMode::Water => PI,
            MediumMode::Surface => self.surface_arm_cmd_rad,
        }
    }

    /// Whether the rotors may turn now: the mode drives rotors and the measured arm angle is at
    /// the configuration the mode flies with (a stuck or moving arm idles the motors).
    pub fn motors_allowed(&self, arm_angle_rad: f32) -> bool {
        self.state.drives_rotors()
            && arm_angle_rad.is_finite()
            && (arm_angle_rad - self.arm_command_rad()).abs() <= self.cfg.arm_tol_rad
    }

    /// Next queued event, oldest first.
    pub fn take_event(&mut self) -> Option<ModeEvent> {
        if self.len == 0 {
            return None;
        }
        let e = self.events[self.head].take();
        self.head = (self.head + 1) % EVENT_CAPACITY;
        self.len -= 1;
        e
    }

    fn push_event(&mut self, e: ModeEvent) {
        if self.len == EVENT_CAPACITY {
            // Full: drop the oldest, keep the newest (the current situation matters most).
            self.head = (self.head + 1) % EVENT_CAPACITY;
            self.len -= 1;
        }
        let tail = (self.head + self.len) % EVENT_CAPACITY;
        self.events[tail] = Some(e);
        self.len += 1;
    }

    /// The one transition funnel: changes the state, restarts its clock, queues the event.
    fn set_state(&mut self, to: MediumMode, cause: Cause) {
        if to == MediumMode::Surface {
            // Fall back to the configuration the crossing started from (arms back home).
            self.surface_arm_cmd_rad = match self.state {
                MediumMode::EntryDecel | MediumMode::EntryFlip | MediumMode::ExitAccel => 0.0,
                MediumMode::ExitFlip | MediumMode::EntryDive | MediumMode::Water => PI,
                _ => self.arm_command_rad(),
            };
        }
        let from = self.state;
        self.state = to;
        self.time_in_state_s = 0.0;
        self.refused = None;
        self.push_event(ModeEvent::Changed { from, to, cause });
    }

    /// Report a refusal once until the state changes or the request goes away.
    fn refuse(&mut self, why: Refusal) {
        if self.refused != Some(why) {
            self.refused = Some(why);
            self.push_event(ModeEvent::Refused {
                mode: self.state,
                why,
            });
        }
    }

    /// The mode matching the measured arm configuration.
    fn mode_of_arms(&self, arm_angle_rad: f32) -> MediumMode {
        if (arm_angle_rad).abs() <= self.cfg.arm_tol_rad {
            MediumMode::Air
        } else if (arm_angle_rad - PI).abs() <= self.cfg.arm_tol_rad {
            MediumMode::Water
        } else {
            MediumMode::Surface
        }
    }

    /// One step of the machine; returns the mode after it.
    pub fn update(&mut self, inp: &ModeInputs) -> MediumMode {
        let finite = all_finite(&[
            inp.altitude_m,
            inp.tilt_rad,
            inp.rate_rad_s,
            inp.rotor_max_rad_s,
            inp.arm_angle_rad,
            inp.target_altitude_m,
        ]);
        if inp.dt_s > 0.0 && inp.dt_s < f32::INFINITY {
            self.time_in_state_s += inp.dt_s;
        }
        if !finite || !inp.surface_m.is_finite() {
            // No decision on garbage; timeouts keep running.
            return self.state;
        }
        // The sea seen lately: the exit's climb ends only eps above the highest crest seen, so
        // a trough passing under a climbing vehicle does not end the crossing with a crest
        // still to come. On flat water it stays 0 and the guards are Figure 5's.
        if inp.surface_m != 0.0 || self.sea_m != 0.0 {
            let dt = if inp.dt_s > 0.0 && inp.dt_s < f32::INFINITY {
                inp.dt_s
            } else {
                0.0
            };
            self.sea_m = (self.sea_m * (1.0 - dt / SEA_MEMORY_S).max(0.0)).max(inp.surface_m.abs());
        }
        if !self.booted {
            self.booted = true;
            let m = self.mode_of_arms(inp.arm_angle_rad);
            if m != self.state {
                self.set_state(m, Cause::Boot);
                self.surface_arm_cmd_rad = inp.arm_angle_rad;
            }
        }
        let c = self.cfg;
        let h = inp.altitude_m;
        let t = self.time_in_state_s;
        let wants_water = inp.target_altitude_m < 0.0;
        let level = inp.tilt_rad <= c.tilt_ok_rad && inp.rate_rad_s <= c.rate_ok_rad_s;
        let slowed = inp.rotor_max_rad_s <= c.rotor_slow_rad_s;
        let at_water_arms = (inp.arm_angle_rad - PI).abs() <= c.arm_tol_rad;
        let at_air_arms = inp.arm_angle_rad.abs() <= c.arm_tol_rad;

        if !inp.armed {
            // Disarmed: no crossing; the mode follows the arms so arming resumes sensibly.
            let m = self.mode_of_arms(inp.arm_angle_rad);
            if self.state != m && (self.state.is_critical() || m != MediumMode::Surface) {
                self.set_state(m, Cause::Disarmed);
                if m == MediumMode::Surface {
                    // Disarmed mid-flip: hold the arms where they are.
                    self.surface_arm_cmd_rad = inp.arm_angle_rad;
                }
            }
            let crossing = (self.state == MediumMode::Air && wants_water)
                || (self.state == MediumMode::Water && !wants_water && h >= -c.eps_m);
            if crossing {
                self.refuse(Refusal::Disarmed);
            } else if self.refused == Some(Refusal::Disarmed) {
                self.refused = None;
            }
            return self.state;
        }
        if self.refused == Some(Refusal::Disarmed) {
            self.refused = None;
        }

        match self.state {
            // Air: a target below the surface, once inside the layer, starts the descent.
            MediumMode::Air => {
                if wants_water && h <= c.eps_m {
                    self.set_state(MediumMode::EntryDecel, Cause::TargetBelow);
                }
            }
            // Decelerate onto the water; flip only when slowed, level and down on the water.
            MediumMode::EntryDecel => {
                if !wants_water {
                    self.set_state(MediumMode::Air, Cause::TargetAbove);
                } else if slowed && level && h <= 0.0 {
                    self.set_state(MediumMode::EntryFlip, Cause::RotorsSlowed);
                } else if t > c.decel_timeout_s {
                    self.set_state(MediumMode::Surface, Cause::Timeout);
                } else if slowed && h <= 0.0 && !level {
                    self.refuse(Refusal::Tilted);
                }
            }
            // Arms turning to pi with the motors idle.
            MediumMode::EntryFlip => {
                if at_water_arms {
                    self.set_state(MediumMode::EntryDive, Cause::FlipComplete);
                } else if t > c.flip_timeout_s {
                    self.set_state(MediumMode::Surface, Cause::Timeout);
                }
            }
            // Reversed thrust pushes down through the layer.
            MediumMode::EntryDive => {
                if h < -c.eps_m {
                    self.set_state(MediumMode::Water, Cause::BelowLayer);
                } else if !wants_water {
                    self.set_state(MediumMode::Water, Cause::TargetAbove);
                } else if t > c.dive_timeout_s {
                    self.set_state(MediumMode::Surface, Cause::Timeout);
                }
            }
            // Water: a target above the surface, once risen into the layer, starts the exit.
            MediumMode::Water => {
                if !wants_water && h >= -c.eps_m {
                    if slowed && level {
                        self.set_state(MediumMode::ExitFlip, Cause::TargetAbove);
                    } else if !level {
                        self.refuse(Refusal::Tilted);
                    }
                } else if self.refused == Some(Refusal::Tilted) {
                    self.refused = None;
                }
            }
            // Arms turning back to 0 with the motors idle, floating.
            MediumMode::ExitFlip => {
                if at_air_arms {
                    self.set_state(MediumMode::ExitAccel, Cause::FlipComplete);
                } else if t > c.flip_timeout_s {
                    self.set_state(MediumMode::Surface, Cause::Timeout);
                }
            }
            // Accelerate and climb vertically out of the layer.
            MediumMode::ExitAccel => {
                if h > c.eps_m + self.sea_m {
                    self.set_state(MediumMode::Air, Cause::AboveLayer);
                } else if wants_water {
                    self.set_state(MediumMode::Air, Cause::TargetBelow);
                } else if t > c.exit_timeout_s {
                    self.set_state(MediumMode::Surface, Cause::Timeout);
                }
            }
            // Fallback: wait, then resume in the mode the arms are in (stay if they are stuck midway).
            MediumMode::Surface => {
                if t >= c.retry_s {
                    if at_air_arms {
                        self.set_state(MediumMode::Air, Cause::Retry);
                    } else if at_water_arms {
                        self.set_state(MediumMode::Water, Cause::Retry);
                    }
                }
            }
        }
        self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::ToString;

    const DT: f32 = 0.01;

    /// Level, still, rotors stopped, arms at 0, floating in the layer, target above.
    fn inputs() -> ModeInputs {
        ModeInputs {
            dt_s: DT,
            armed: true,
            altitude_m: -0.05,
            surface_m: 0.0,
            tilt_rad: 0.0,
            rate_rad_s: 0.0,
            rotor_max_rad_s: 0.0,
            arm_angle_rad: 0.0,
            target_altitude_m: 5.0,
        }
    }

    /// The configuration the default parameter table gives.
    fn table_config() -> ModeConfig {
        crate::flight::FlightConfig::from_params(&crate::params::ParamStore::new()).modes
    }

    fn machine_in(state: MediumMode) -> ModeMachine {
        ModeMachine::in_state(table_config(), state)
    }

    fn drain(m: &mut ModeMachine) -> std::vec::Vec<ModeEvent> {
        core::iter::from_fn(|| m.take_event()).collect()
    }

    fn run_for(m: &mut ModeMachine, inp: &ModeInputs, seconds: f32) -> MediumMode {
        let n = (seconds / inp.dt_s) as usize;
        for _ in 0..n {
            m.update(inp);
        }
        m.state()
    }

    #[test]
    fn test_integral_action_of_every_mode() {
        // the pure media learn, the layer and the flips hold, the fallback starts afresh
        use IntegralAction::*;
        for m in MediumMode::ALL {
            let want = match m {
                MediumMode::Air | MediumMode::Water => Run,
                MediumMode::Surface => Reset,
                _ => Hold,
            };
            assert_eq!(m.integral_action(), want, "{m}");
            assert_eq!(m.is_critical(), want == Hold, "{m}");
        }
    }

    #[test]
    fn test_a_passing_wave_is_no_crossing() {
        // GIVEN a sea that has lifted the local surface 0.3 m (the clearance the sensors give)
        let crest = ModeInputs {
            surface_m: 0.3,
            ..inputs()
        };
        // a crest washing over a vehicle in AIR (clearance -0.1, target above): stays AIR
        let mut m = machine_in(MediumMode::Air);
        let over = ModeInputs {
            altitude_m: -0.1,
            ..crest
        };
        assert_eq!(run_for(&mut m, &over, 1.0), MediumMode::Air);
        // a trough under a vehicle in WATER (clearance 0.1, target below): stays WATER
        let mut m = machine_in(MediumMode::Water);
        let under = ModeInputs {
            altitude_m: 0.1,
            surface_m: -0.3,
            arm_angle_rad: PI,
            target_altitude_m: -2.0,
            ..inputs()
        };
        assert_eq!(run_for(&mut m, &under, 1.0), MediumMode::Water);
        // an exit's climb that a trough puts eps above the surface is not done until it is eps
        // above the highest crest seen
        let mut m = machine_in(MediumMode::ExitAccel);
        m.update(&crest);
        let trough = ModeInputs {
            altitude_m: 0.3,
            surface_m: -0.2,
            ..inputs()
        };
        assert_eq!(m.update(&trough), MediumMode::ExitAccel);
        let clear = ModeInputs {
            altitude_m: 0.56,
            ..trough
        };
        assert_eq!(m.update(&clear), MediumMode::Air);
        // on flat water the guard is Figure 5's: eps
        let mut m = machine_in(MediumMode::ExitAccel);
        let flat = ModeInputs {
            altitude_m: 0.26,
            ..inputs()
        };
        assert_eq!(m.update(&flat), MediumMode::Air);
    }

    #[test]
    fn test_boot_arms_flipped_starts_in_water() {
        let mut m = ModeMachine::new(table_config());
        let inp = ModeInputs {
            arm_angle_rad: PI,
            altitude_m: -2.0,
            target_altitude_m: -2.0,
            ..inputs()
        };
        assert_eq!(m.update(&inp), MediumMode::Water);
        assert_eq!(
            m.take_event(),
            Some(ModeEvent::Changed {
                from: MediumMode::Air,
                to: MediumMode::Water,
                cause: Cause::Boot
            })
        );
        // boot with arms at 0 stays in AIR silently
        let mut m = ModeMachine::new(table_config());
        assert_eq!(m.update(&inputs()), MediumMode::Air);
        assert_eq!(m.take_event(), None);
    }

    #[test]
    fn test_air_target_below_in_layer_starts_entry() {
        let mut m = machine_in(MediumMode::Air);
        let inp = ModeInputs {
            target_altitude_m: -1.0,
            altitude_m: 0.2,
            rotor_max_rad_s: 200.0,
            ..inputs()
        };
        assert_eq!(m.update(&inp), MediumMode::EntryDecel);
        assert_eq!(m.arm_command_rad(), 0.0);
        assert_eq!(
            m.take_event().unwrap().to_string(),
            "Mode AIR -> ENTRY_DECEL: target below"
        );
    }

    #[test]
    fn test_air_target_below_above_layer_stays() {
        let mut m = machine_in(MediumMode::Air);
        let inp = ModeInputs {
            target_altitude_m: -1.0,
            altitude_m: 2.0,
            ..inputs()
        };
        assert_eq!(run_for(&mut m, &inp, 1.0), MediumMode::Air);
        assert_eq!(m.take_event(), None);
    }

    #[test]
    fn test_air_water_target_while_disarmed_refused() {
        // bad sequence: a water target while disarmed: no flip, one refusal, rotors not allowed
        let mut m = machine_in(MediumMode::Air);
        let inp = ModeInputs {
            armed: false,
            target_altitude_m: -1.0,
            ..inputs()
        };
        assert_eq!(run_for(&mut m, &inp, 2.0), MediumMode::Air);
        assert_eq!(m.arm_command_rad(), 0.0);
        let ev = drain(&mut m);
        assert_eq!(
            ev,
            [ModeEvent::Refused {
                mode: MediumMode::Air,
                why: Refusal::Disarmed
            }]
        );
        assert_eq!(ev[0].to_string(), "Crossing refused in AIR: disarmed");
        // arming then starts the crossing
        let armed = ModeInputs { armed: true, ..inp };
        assert_eq!(m.update(&armed), MediumMode::EntryDecel);
    }

    #[test]
    fn test_entry_decel_guards_pass_starts_flip() {
        let mut m = machine_in(MediumMode::EntryDecel);
        let inp = ModeInputs {
            target_altitude_m: -1.0,
            ..inputs()
        };
        assert_eq!(m.update(&inp), MediumMode::EntryFlip);
        assert_eq!(m.arm_command_rad(), PI);
        assert!(!m.motors_allowed(0.0) && !m.motors_allowed(PI));
    }

    #[test]
    fn test_entry_decel_rotors_fast_waits() {
        let mut m = machine_in(MediumMode::EntryDecel);
        let inp = ModeInputs {
            target_altitude_m: -1.0,
            rotor_max_rad_s: 150.0,
            ..inputs()
        };
        assert_eq!(run_for(&mut m, &inp, 1.0), MediumMode::EntryDecel);
        // still above the water: no flip even when slowed
        let high = ModeInputs {
            target_altitude_m: -1.0,
            altitude_m: 0.1,
            ..inputs()
        };
        assert_eq!(m.update(&high), MediumMode::EntryDecel);
    }

    #[test]
    fn test_entry_decel_tilted_refuses_flip_then_times_out() {
        // bad sequence: a flip requested while tilted is refused (once); the timeout falls back
        let mut m = machine_in(MediumMode::EntryDecel);
        let inp = ModeInputs {
            target_altitude_m: -1.0,
            tilt_rad: 0.2,
            ..inputs()
        };
        assert_eq!(run_for(&mut m, &inp, 2.0), MediumMode::EntryDecel);
        let ev = drain(&mut m);
        assert_eq!(
            ev,
            [ModeEvent::Refused {
                mode: MediumMode::EntryDecel,
                why: Refusal::Tilted
            }]
        );
        assert_eq!(
            ev[0].to_string(),
            "Crossing in ENTRY_DECEL: waiting for level"
        );
        assert_eq!(run_for(&mut m, &inp, 6.5), MediumMode::Surface);
        assert_eq!(m.arm_command_rad(), 0.0);
        assert!(!m.motors_allowed(0.0));
        // spinning still counts as tilted
        let mut m = machine_in(MediumMode::EntryDecel);
        let spinning = ModeInputs {
            target_altitude_m: -1.0,
            rate_rad_s: 1.0,
            ..inputs()
        };
        assert_eq!(m.update(&spinning), MediumMode::EntryDecel);
    }

    #[test]
    fn test_entry_decel_target_above_returns_to_air() {
        let mut m = machine_in(MediumMode::EntryDecel);
        assert_eq!(m.update(&inputs()), MediumMode::Air);
    }

    #[test]
    fn test_entry_flip_complete_starts_dive() {
        let mut m = machine_in(MediumMode::EntryFlip);
        let mut inp = ModeInputs {
            target_altitude_m: -1.0,
            arm_angle_rad: 1.5,
            ..inputs()
        };
        assert_eq!(m.update(&inp), MediumMode::EntryFlip);
        inp.arm_angle_rad = PI - 0.01;
        assert_eq!(m.update(&inp), MediumMode::EntryDive);
        assert!(m.motors_allowed(PI - 0.01) && !m.motors_allowed(0.0));
    }

    #[test]
    fn test_entry_flip_timeout_falls_back_to_surface_then_air() {
        // bad sequence: the servo never gets there (stuck at 0.8 rad)
        let mut m = machine_in(MediumMode::EntryFlip);
        let stuck = ModeInputs {
            target_altitude_m: -1.0,
            arm_angle_rad: 0.8,
            ..inputs()
        };
        assert_eq!(run_for(&mut m, &stuck, 3.05), MediumMode::Surface);
        assert_eq!(
            m.arm_command_rad(),
            0.0,
            "arms sent back to the air configuration"
        );
        let ev = drain(&mut m);
        assert_eq!(
            ev.last().unwrap().to_string(),
            "Mode ENTRY_FLIP -> SURFACE: timeout"
        );
        // stuck midway: stays in SURFACE with motors idle
        assert_eq!(run_for(&mut m, &stuck, 10.0), MediumMode::Surface);
        // arms back at 0 after the retry delay: AIR again
        let home = ModeInputs {
            arm_angle_rad: 0.0,
            ..stuck
        };
        assert_eq!(m.update(&home), MediumMode::Air);
    }

    #[test]
    fn test_entry_dive_below_layer_is_water() {
        let mut m = machine_in(MediumMode::EntryDive);
        let mut inp = ModeInputs {
            target_altitude_m: -1.0,
            arm_angle_rad: PI,
            altitude_m: -0.2,
            rotor_max_rad_s: 400.0,
            ..inputs()
        };
        assert_eq!(m.update(&inp), MediumMode::EntryDive);
        inp.altitude_m = -0.26;
        assert_eq!(m.update(&inp), MediumMode::Water);
    }

    #[test]
    fn test_entry_dive_timeout_falls_back_to_surface() {
        let mut m = machine_in(MediumMode::EntryDive);
        let inp = ModeInputs {
            target_altitude_m: -1.0,
            arm_angle_rad: PI,
            ..inputs()
        };
        assert_eq!(run_for(&mut m, &inp, 6.05), MediumMode::Surface);
        assert_eq!(m.arm_command_rad(), PI);
        // after the retry delay it resumes in WATER (arms at pi)
        assert_eq!(run_for(&mut m, &inp, 5.05), MediumMode::Water);
    }

    #[test]
    fn test_water_target_above_in_layer_starts_exit_flip() {
        let mut m = machine_in(MediumMode::Water);
        let inp = ModeInputs {
            arm_angle_rad: PI,
            ..inputs()
        };
        assert_eq!(m.update(&inp), MediumMode::ExitFlip);
        assert_eq!(m.arm_command_rad(), 0.0);
    }

    #[test]
    fn test_water_target_above_deep_stays() {
        let mut m = machine_in(MediumMode::Water);
        let inp = ModeInputs {
            arm_angle_rad: PI,
            altitude_m: -1.0,
            ..inputs()
        };
        assert_eq!(run_for(&mut m, &inp, 1.0), MediumMode::Water);
        // rotors still fast in the layer: waits
        let fast = ModeInputs {
            altitude_m: -0.1,
            rotor_max_rad_s: 300.0,
            ..inp
        };
        assert_eq!(run_for(&mut m, &fast, 1.0), MediumMode::Water);
        assert_eq!(m.take_event(), None);
    }

    #[test]
    fn test_water_tilted_refuses_exit() {
        let mut m = machine_in(MediumMode::Water);
        let inp = ModeInputs {
            arm_angle_rad: PI,
            tilt_rad: 0.3,
            ..inputs()
        };
        assert_eq!(run_for(&mut m, &inp, 1.0), MediumMode::Water);
        assert_eq!(drain(&mut m).len(), 1);
        let level = ModeInputs {
            tilt_rad: 0.0,
            ..inp
        };
        assert_eq!(m.update(&level), MediumMode::ExitFlip);
    }

    #[test]
    fn test_water_disarmed_exit_refused() {
        let mut m = machine_in(MediumMode::Water);
        let inp = ModeInputs {
            arm_angle_rad: PI,
            armed: false,
            ..inputs()
        };
        assert_eq!(run_for(&mut m, &inp, 1.0), MediumMode::Water);
        assert_eq!(m.arm_command_rad(), PI);
        assert_eq!(drain(&mut m).len(), 1);
    }

    #[test]
    fn test_exit_flip_complete_starts_accel() {
        let mut m = machine_in(MediumMode::ExitFlip);
        let inp = ModeInputs {
            arm_angle_rad: 0.02,
            ..inputs()
        };
        assert_eq!(m.update(&inp), MediumMode::ExitAccel);
        assert!(m.motors_allowed(0.02));
    }

    #[test]
    fn test_exit_flip_timeout_returns_to_water() {
        let mut m = machine_in(MediumMode::ExitFlip);
        let stuck = ModeInputs {
            arm_angle_rad: PI,
            ..inputs()
        };
        assert_eq!(run_for(&mut m, &stuck, 3.05), MediumMode::Surface);
        assert_eq!(m.arm_command_rad(), PI);
        // after the retry delay: back to WATER, and since the target is still above, a new attempt
        run_for(&mut m, &stuck, 5.05);
        let to: std::vec::Vec<MediumMode> = drain(&mut m)
            .into_iter()
            .filter_map(|e| match e {
                ModeEvent::Changed { to, .. } => Some(to),
                _ => None,
            })
            .collect();
        assert_eq!(
            to,
            [MediumMode::Surface, MediumMode::Water, MediumMode::ExitFlip]
        );
    }

    #[test]
    fn test_exit_accel_above_layer_is_air() {
        let mut m = machine_in(MediumMode::ExitAccel);
        let mut inp = ModeInputs {
            altitude_m: 0.2,
            rotor_max_rad_s: 250.0,
            ..inputs()
        };
        assert_eq!(m.update(&inp), MediumMode::ExitAccel);
        inp.altitude_m = 0.26;
        assert_eq!(m.update(&inp), MediumMode::Air);
    }

    #[test]
    fn test_exit_accel_timeout_falls_back() {
        let mut m = machine_in(MediumMode::ExitAccel);
        assert_eq!(run_for(&mut m, &inputs(), 6.05), MediumMode::Surface);
        assert_eq!(m.arm_command_rad(), 0.0);
    }

    #[test]
    fn test_disarm_mid_flip_follows_the_arms() {
        let mut m = machine_in(MediumMode::EntryFlip);
        let inp = ModeInputs {
            armed: false,
            arm_angle_rad: 1.2,
            target_altitude_m: -1.0,
            ..inputs()
        };
        assert_eq!(m.update(&inp), MediumMode::Surface);
        assert!(
            (m.arm_command_rad() - 1.2).abs() < 1e-6,
            "arms hold where they are"
        );
        let mut m = machine_in(MediumMode::EntryDive);
        let inp = ModeInputs {
            armed: false,
            arm_angle_rad: PI,
            target_altitude_m: -1.0,
            ..inputs()
        };
        assert_eq!(m.update(&inp), MediumMode::Water);
    }

    #[test]
    fn test_non_finite_inputs_change_nothing() {
        let mut m = machine_in(MediumMode::Air);
        let inp = ModeInputs {
            altitude_m: f32::NAN,
            target_altitude_m: -1.0,
            ..inputs()
        };
        assert_eq!(run_for(&mut m, &inp, 1.0), MediumMode::Air);
        let inp = ModeInputs {
            target_altitude_m: f32::NEG_INFINITY,
            ..inputs()
        };
        assert_eq!(m.update(&inp), MediumMode::Air);
        assert_eq!(m.take_event(), None);
    }

    #[test]
    fn test_full_round_trip_sequence() {
        let mut m = machine_in(MediumMode::Air);
        let mut inp = ModeInputs {
            target_altitude_m: -1.0,
            altitude_m: 0.2,
            rotor_max_rad_s: 200.0,
            ..inputs()
        };
        m.update(&inp);
        inp.altitude_m = -0.05;
        inp.rotor_max_rad_s = 0.0;
        m.update(&inp);
        inp.arm_angle_rad = PI;
        m.update(&inp);
        inp.altitude_m = -0.3;
        m.update(&inp);
        inp.target_altitude_m = 1.0;
        inp.altitude_m = -0.05;
        m.update(&inp);
        inp.arm_angle_rad = 0.0;
        m.update(&inp);
        inp.altitude_m = 0.3;
        m.update(&inp);
        let path: std::vec::Vec<MediumMode> = drain(&mut m)
            .into_iter()
            .map(|e| match e {
                ModeEvent::Changed { to, .. } => to,
                ModeEvent::Refused { mode, .. } => mode,
            })
            .collect();
        use MediumMode::*;
        assert_eq!(
            path,
            [EntryDecel, EntryFlip, EntryDive, Water, ExitFlip, ExitAccel, Air]
        );
    }

    #[test]
    fn test_event_queue_keeps_the_newest_and_texts_fit_statustext() {
        let mut m = machine_in(MediumMode::Air);
        for i in 0..20 {
            let below = i % 2 == 0;
            let inp = ModeInputs {
                target_altitude_m: if below { -1.0 } else { 1.0 },
                altitude_m: 0.1,
                rotor_max_rad_s: 200.0,
                ..inputs()
            };
            m.update(&inp);
        }
        let ev = drain(&mut m);
        assert_eq!(ev.len(), EVENT_CAPACITY);
        for e in &ev {
            assert!(e.to_string().len() <= 50, "{e}");
        }
        for a in MediumMode::ALL {
            for b in MediumMode::ALL {
                let e = ModeEvent::Changed {
                    from: a,
                    to: b,
                    cause: Cause::RotorsSlowed,
                };
                assert!(e.to_string().len() <= 50, "{e}");
            }
            assert_eq!(MediumMode::ALL[a.number() as usize], a);
        }
    }
}
