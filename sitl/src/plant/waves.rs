//! The plant in a sea (`shared/spec/waves.md`): the sea sampled once per step at the CG (and, in
//! the elements model, at each pod, the hub and each rotor disc), held over the RK4 stages; the
//! loads of the vehicle model in waves and of the elements model. Only runs when the surface is
//! not flat or the immersion is `elements` (`Plant::step` keeps today's path otherwise).

use firmware_core::geometry::SIGNS;
use nalgebra::{Matrix3, Vector3};

use super::coefficients::Coefficients;
use super::dynamics::{accelerate, attitude_matrix, Actuation, Loads, RigidBody, Surroundings};
use super::forces::{quadratic_drag, relative_velocity, Forces};
use super::medium::{acting, blend, ks};
use super::moments::{body_moments, waterplane_moment, Moments};
use super::params::{ImmersionModel, VehicleParams};
use super::rotors::{control_effort, gyro_moment, rotor_wrench};
use super::surface::{PointSample, Sea};

/// A point needs the water's motion only if it may be in the water during the step: at most
/// this far above its layer at the step's start (no vehicle moves 1 m in one step).
const MOTION_MARGIN_M: f64 = 1.0;

/// The constants of the sea and of the immersion model.
#[derive(Debug, Clone, PartialEq)]
pub struct WaveModel {
    /// The surface; `None` = flat and still (elements on calm water).
    pub sea: Option<Sea>,
    /// Elements rather than one body.
    pub elements: bool,
    /// rho_w V + (m_u, m_v, m_w) [kg]: Froude-Krylov and added mass per axis (vehicle model).
    fk_am_kg: Vector3<f64>,
    /// (m_u, m_v, m_w) [kg].
    added_mass_kg: Vector3<f64>,
    /// Pods' body positions r_i [m].
    pub pod_body_m: [Vector3<f64>; 4],
    /// Rotor discs' body positions c_i [m].
    pub rotor_body_m: [Vector3<f64>; 4],
    /// The hub's body position [m] (the buoyancy centre).
    hub_body_m: Vector3<f64>,
    /// rho_w V_p [kg], rho_w f_h V [kg].
    pod_mass_kg: f64,
    hub_mass_kg: f64,
    /// V_p / V, f_h.
    pod_share: f64,
    hub_share: f64,
    /// e_p, e_r, eps [m].
    e_pod_m: f64,
    e_rotor_m: f64,
    eps_m: f64,
    g_m_s2: f64,
}

impl WaveModel {
    /// From validated parameters, with the components `p.surface` resolves to under `seed`.
    pub fn new(p: &VehicleParams, seed: u64) -> WaveModel {
        let comps = p.surface.resolve(seed);
        let g = p.medium.gravity_m_s2;
        let im = &p.immersion;
        let b = &p.vehicle;
        let a = b.arm_length_m * std::f64::consts::FRAC_1_SQRT_2;
        // Rotor positions from K (U2 = y F_z, U3 = -x F_z): sy = K[1][i], sx = -K[2][i].
        let at = |i: usize, x0: f64, y0: f64, z0: f64| {
            Vector3::new(
                x0 - f64::from(SIGNS[2][i]) * a,
                y0 + f64::from(SIGNS[1][i]) * a,
                z0,
            )
        };
        let (xf, yf, zf) = (b.buoyancy_x_m, b.buoyancy_y_m, b.buoyancy_z_m);
        let f_h = im.hub_volume_fraction;
        let rho = p.medium.rho_water_kg_m3;
        let added = Vector3::new(
            p.added_mass.m_u_kg,
            p.added_mass.m_v_kg,
            p.added_mass.m_w_kg,
        );
        WaveModel {
            sea: (!comps.is_empty()).then(|| Sea::new(&comps, g)),
            elements: im.kind() == ImmersionModel::Elements,
            fk_am_kg: Vector3::repeat(rho * b.volume_m3) + added,
            added_mass_kg: added,
            pod_body_m: [0, 1, 2, 3].map(|i| at(i, xf, yf, zf)),
            rotor_body_m: [0, 1, 2, 3].map(|i| at(i, 0.0, 0.0, 0.0)),
            hub_body_m: Vector3::new(xf, yf, zf),
            pod_mass_kg: rho * (1.0 - f_h) * b.volume_m3 / 4.0,
            hub_mass_kg: rho * f_h * b.volume_m3,
            pod_share: (1.0 - f_h) / 4.0,
            hub_share: f_h,
            e_pod_m: im.pod_half_thickness_m,
            e_rotor_m: im.rotor_half_thickness_m,
            eps_m: p.medium.eps_m,
            g_m_s2: g,
        }
    }
}

/// The sea at the step's start, held over its stages (spec section 1, "Sampling").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Held {
    /// At the CG: eta, the normal, u_w, a_w.
    pub cg: PointSample,
    /// At each pod: eta, a_w.
    pub pods: [PointSample; 4],
    /// At the hub.
    pub hub: PointSample,
    /// eta at each rotor disc [m].
    pub rotor_eta_m: [f64; 4],
}

impl Held {
    /// Still, flat water.
    pub const CALM: Held = Held {
        cg: PointSample::CALM,
        pods: [PointSample::CALM; 4],
        hub: PointSample::CALM,
        rotor_eta_m: [0.0; 4],
    };
}

/// Sample the sea for a step from `body` at time `t_s`.
pub fn sample(w: &WaveModel, body: &RigidBody, t_s: f64, scratch: &mut [(f64, f64)]) -> Held {
    let Some(sea) = &w.sea else {
        return Held::CALM;
    };
    let p = &body.position_enu_m;
    let mut h = Held::CALM;
    if !w.elements {
        h.cg = sea.sample(p, t_s, true, w.eps_m + MOTION_MARGIN_M, scratch);
        return h;
    }
    let r_be = attitude_matrix(body);
    h.cg = sea.sample(p, t_s, false, w.eps_m + MOTION_MARGIN_M, scratch);
    for i in 0..4 {
        let q = p + r_be * w.pod_body_m[i];
        h.pods[i] = sea.sample(&q, t_s, false, w.e_pod_m + MOTION_MARGIN_M, scratch);
        let r = p + r_be * w.rotor_body_m[i];
        h.rotor_eta_m[i] = sea.sample(&r, t_s, false, f64::NEG_INFINITY, scratch).eta_m;
    }
    if w.hub_share > 0.0 {
        let q = p + r_be * w.hub_body_m;
        h.hub = sea.sample(&q, t_s, false, w.eps_m + MOTION_MARGIN_M, scratch);
    }
    h
}

/// The shares of the elements at a state: (ks_v, pods' ks_i, hub's, rotors' kr_i).
#[inline(always)]
pub fn element_shares(
    w: &WaveModel,
    body: &RigidBody,
    r_be: &Matrix3<f64>,
    held: &Held,
) -> (f64, [f64; 4], f64, [f64; 4]) {
    let z = body.position_enu_m.z;
    let row = Vector3::new(r_be[(2, 0)], r_be[(2, 1)], r_be[(2, 2)]);
    let height = |r: &Vector3<f64>| z + row.dot(r);
    let pods = [0, 1, 2, 3].map(|i| ks(height(&w.pod_body_m[i]) - held.pods[i].eta_m, w.e_pod_m));
    let rotors = [0, 1, 2, 3].map(|i| {
        ks(
            height(&w.rotor_body_m[i]) - held.rotor_eta_m[i],
            w.e_rotor_m,
        )
    });
    let hub = if w.hub_share > 0.0 {
        ks(height(&w.hub_body_m) - held.hub.eta_m, w.eps_m)
    } else {
        0.0
    };
    let ks_v = w.pod_share * (pods[0] + pods[1] + pods[2] + pods[3]) + w.hub_share * hub;
    (ks_v, pods, hub, rotors)
}

/// Every load at a stage, in a sea or with the elements model.
#[inline(always)]
pub fn loads(
    c: &Coefficients,
    w: &WaveModel,
    body: &RigidBody,
    r_be: &Matrix3<f64>,
    act: &Actuation,
    sur: &Surroundings,
    held: &Held,
) -> Loads {
    let r_eb = r_be.transpose();
    let up_body = Vector3::new(r_be[(2, 0)], r_be[(2, 1)], r_be[(2, 2)]);
    let v = &body.velocity_body_m_s;
    let o = &act.omega_rad_s;
    let f = &sur.motor_thrust_factor;
    let omega_sq = [
        f[0] * o[0] * o[0],
        f[1] * o[1] * o[1],
        f[2] * o[2] * o[2],
        f[3] * o[3] * o[3],
    ];
    let water = sur.water_enu_m_s + held.cg.velocity_enu_m_s;
    let gyro = gyro_moment(&body.rates_body_rad_s, c.jr_kg_m2, o, act.cos_arm);
    if !w.elements {
        // The paper's one body with h -> d(CG) (spec section 2, "vehicle").
        let k = ks(body.position_enu_m.z - held.cg.eta_m, c.eps_m);
        let kt = blend(c.kt_air, c.kt_water, k);
        let kq = blend(c.kq_air, c.kq_water, k);
        let effort = control_effort(kt, kq, c.moment_arm_m, &omega_sq);
        let (thrust, rotor_moment) = rotor_wrench(&effort, act.cos_arm);
        let mut forces = super::forces::body_forces(
            c,
            k,
            &up_body,
            || relative_velocity(&r_eb, v, &water),
            || relative_velocity(&r_eb, v, &sur.air_enu_m_s),
            thrust,
            sur.force_body_n,
        );
        forces.waves = acting(k, || {
            k * w.fk_am_kg.component_mul(&(r_eb * held.cg.accel_enu_m_s2))
        });
        let mut moments = body_moments(
            c,
            k,
            &up_body,
            &forces.buoyancy,
            &body.rates_body_rad_s,
            rotor_moment,
            gyro,
            sur.moment_body_n_m,
        );
        moments.waterplane = waterplane_moment(c, k, &(r_eb * held.cg.normal_enu));
        return Loads {
            ks: k,
            effort,
            forces,
            moments,
        };
    }
    // Elements (spec section 2): pods, hub, rotor discs.
    let (ks_v, pods, hub, kr) = element_shares(w, body, r_be, held);
    let mut buoyancy = Vector3::zeros();
    let mut buoyancy_moment = Vector3::zeros();
    let g_up = Vector3::new(0.0, 0.0, w.g_m_s2);
    for ((k, pod), r) in pods.iter().zip(&held.pods).zip(&w.pod_body_m) {
        if *k > 0.0 {
            let fb = r_eb * ((k * w.pod_mass_kg) * (g_up + pod.accel_enu_m_s2));
            buoyancy += fb;
            buoyancy_moment += r.cross(&fb);
        }
    }
    if hub > 0.0 {
        let fb = r_eb * ((hub * w.hub_mass_kg) * (g_up + held.hub.accel_enu_m_s2));
        buoyancy += fb;
        buoyancy_moment += w.hub_body_m.cross(&fb);
    }
    let kt = kr.map(|k| blend(c.kt_air, c.kt_water, k));
    let kq = kr.map(|k| blend(c.kq_air, c.kq_water, k));
    let effort = effort_per_rotor(&kt, &kq, c.moment_arm_m, &omega_sq);
    let (thrust, rotor_moment) = rotor_wrench(&effort, act.cos_arm);
    let air_share = if c.air_drag { 1.0 - ks_v } else { 0.0 };
    let forces = Forces {
        gravity: -c.weight_n * up_body,
        buoyancy,
        water_drag: acting(ks_v, || {
            ks_v * quadratic_drag(&c.water_drag_kg_m, &relative_velocity(&r_eb, v, &water))
        }),
        air_drag: acting(air_share, || {
            (1.0 - ks_v)
                * quadratic_drag(
                    &c.air_drag_kg_m,
                    &relative_velocity(&r_eb, v, &sur.air_enu_m_s),
                )
        }),
        thrust,
        waves: acting(ks_v, || {
            ks_v * w
                .added_mass_kg
                .component_mul(&(r_eb * held.cg.accel_enu_m_s2))
        }),
        disturbance: sur.force_body_n,
    };
    let wb = &body.rates_body_rad_s;
    let moments = Moments {
        buoyancy: buoyancy_moment,
        waterplane: Vector3::zeros(),
        rot_drag: acting(ks_v, || {
            -ks_v * c.rot_drag_n_m_s2.component_mul(&wb.abs().component_mul(wb))
        }),
        rotor: rotor_moment,
        gyro,
        disturbance: sur.moment_body_n_m,
    };
    Loads {
        ks: ks_v,
        effort,
        forces,
        moments,
    }
}

/// U = K [kT_i O_i] per rotor (spec section 2, "Rotors"): equal kT_i give eq. (4).
#[inline(always)]
pub fn effort_per_rotor(
    kt: &[f64; 4],
    kq: &[f64; 4],
    moment_arm_m: f64,
    omega_sq: &[f64; 4],
) -> [f64; 4] {
    let t = [
        kt[0] * omega_sq[0],
        kt[1] * omega_sq[1],
        kt[2] * omega_sq[2],
        kt[3] * omega_sq[3],
    ];
    let q = [
        kq[0] * omega_sq[0],
        kq[1] * omega_sq[1],
        kq[2] * omega_sq[2],
        kq[3] * omega_sq[3],
    ];
    let row = |r: usize, x: &[f64; 4]| {
        f64::from(SIGNS[r][0]) * x[0]
            + f64::from(SIGNS[r][1]) * x[1]
            + f64::from(SIGNS[r][2]) * x[2]
            + f64::from(SIGNS[r][3]) * x[3]
    };
    [
        row(0, &t),
        moment_arm_m * row(1, &t),
        moment_arm_m * row(2, &t),
        row(3, &q),
    ]
}

/// d/dt of the state in the sea (the same equations of motion, `dynamics::accelerate`).
#[inline(always)]
pub fn derivative(
    c: &Coefficients,
    w: &WaveModel,
    body: &RigidBody,
    act: &Actuation,
    sur: &Surroundings,
    held: &Held,
) -> RigidBody {
    let r_be = attitude_matrix(body);
    let l = loads(c, w, body, &r_be, act, sur, held);
    accelerate(c, body, &r_be, &l)
}
