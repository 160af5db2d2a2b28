//! The frames and their conversions: ENU <-> NED (inertial), FLU <-> FRD (body), the paper's
//! Euler angles <-> MAVLink's, quaternions, and local ENU metres <-> WGS-84 latitude/longitude
//! around the origin ([`GeoOrigin`], a local tangent plane).
//!
//! Inside the firmware everything is ENU / body-FLU (z up, the paper's convention); every MAVLink
//! message is NED / body-FRD. In the firmware only the MAVLink boundary (`link/`) calls these
//! conversions: it decodes what comes in into the firmware's own types and encodes what goes
//! out. This module knows nothing of MAVLink (the host uses it too, e.g. for the feedback
//! quaternion).

use libm::{atan2f, cos, cosf, sinf};

/// Mean Earth radius used for the local tangent plane [m] (WGS-84 equatorial, as PX4's map projection).
pub const EARTH_RADIUS_M: f64 = 6_378_137.0;

/// ENU vector (east, north, up) -> NED vector (north, east, down).
pub fn enu_to_ned(v: [f32; 3]) -> [f32; 3] {
    [v[1], v[0], -v[2]]
}

/// NED vector (north, east, down) -> ENU vector (east, north, up).
pub fn ned_to_enu(v: [f32; 3]) -> [f32; 3] {
    [v[1], v[0], -v[2]]
}

/// Body FLU vector (forward, left, up) -> body FRD vector (forward, right, down).
pub fn flu_to_frd(v: [f32; 3]) -> [f32; 3] {
    [v[0], -v[1], -v[2]]
}

/// Rotate an ENU vector into the body frame (FLU) of the attitude `q` (w, x, y, z; rotating
/// body vectors into ENU): q^-1 v q.
pub fn enu_to_body(q: [f32; 4], v: [f32; 3]) -> [f32; 3] {
    let [w, x, y, z] = q;
    // v' = v + 2 u x (u x v + w v) with u = -(x, y, z), the conjugate's vector part.
    let u = [-x, -y, -z];
    let cross = |a: [f32; 3], b: [f32; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let c = cross(u, v);
    let t = [c[0] + w * v[0], c[1] + w * v[1], c[2] + w * v[2]];
    let d = cross(u, t);
    [v[0] + 2.0 * d[0], v[1] + 2.0 * d[1], v[2] + 2.0 * d[2]]
}

/// Paper Euler angles (roll, pitch, yaw; ZYX in ENU/FLU, yaw from east counter-clockwise) ->
/// MAVLink Euler angles (roll, pitch, yaw; ZYX in NED/FRD, yaw from north clockwise) [rad].
///
/// Roll is the same physical rotation in both; a positive FLU pitch (about the left axis) is nose
/// down, so the FRD pitch is its negative; yaw_ned = pi/2 - yaw_enu, wrapped to (-pi, pi].
pub fn euler_enu_flu_to_ned_frd(e: [f32; 3]) -> [f32; 3] {
    [e[0], -e[1], wrap_pi(core::f32::consts::FRAC_PI_2 - e[2])]
}

/// Inverse of [`euler_enu_flu_to_ned_frd`].
pub fn euler_ned_frd_to_enu_flu(e: [f32; 3]) -> [f32; 3] {
    [e[0], -e[1], wrap_pi(core::f32::consts::FRAC_PI_2 - e[2])]
}

/// MAVLink yaw (from north, clockwise) -> paper yaw (from east, counter-clockwise) [rad].
pub fn yaw_ned_to_enu(yaw_ned_rad: f32) -> f32 {
    wrap_pi(core::f32::consts::FRAC_PI_2 - yaw_ned_rad)
}

/// Unit quaternion (w, x, y, z) of ZYX Euler angles (roll, pitch, yaw), any frame pair.
pub fn quaternion_from_euler(e: [f32; 3]) -> [f32; 4] {
    let (sr, cr) = (sinf(e[0] * 0.5), cosf(e[0] * 0.5));
    let (sp, cp) = (sinf(e[1] * 0.5), cosf(e[1] * 0.5));
    let (sy, cy) = (sinf(e[2] * 0.5), cosf(e[2] * 0.5));
    [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
}

/// Wrap an angle to (-pi, pi] [rad].
pub fn wrap_pi(a: f32) -> f32 {
    atan2f(sinf(a), cosf(a))
}

/// Home of the local tangent plane: the ENU origin is on the water surface at this point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeoOrigin {
    /// Latitude [deg].
    pub lat_deg: f64,
    /// Longitude [deg].
    pub lon_deg: f64,
    /// Altitude of the water surface above mean sea level [m].
    pub alt_amsl_m: f32,
}

impl GeoOrigin {
    /// Local ENU position [m] of a WGS-84 point (flat-earth approximation, fine over kilometres).
    pub fn to_local_enu(&self, lat_deg: f64, lon_deg: f64, alt_amsl_m: f32) -> [f32; 3] {
        let north_m = (lat_deg - self.lat_deg).to_radians() * EARTH_RADIUS_M;
        let east_m =
            (lon_deg - self.lon_deg).to_radians() * EARTH_RADIUS_M * cos(self.lat_deg.to_radians());
        [east_m as f32, north_m as f32, alt_amsl_m - self.alt_amsl_m]
    }

    /// WGS-84 latitude [deg], longitude [deg] and altitude AMSL [m] of a local ENU position.
    pub fn to_global(&self, enu_m: [f32; 3]) -> (f64, f64, f32) {
        let lat_deg = self.lat_deg + (enu_m[1] as f64 / EARTH_RADIUS_M).to_degrees();
        let lon_deg = self.lon_deg
            + (enu_m[0] as f64 / (EARTH_RADIUS_M * cos(self.lat_deg.to_radians()))).to_degrees();
        (lat_deg, lon_deg, self.alt_amsl_m + enu_m[2])
    }
}

/// The origin the crate's tests use, its water surface at `alt_amsl_m`.
#[cfg(test)]
pub(crate) const fn test_origin(alt_amsl_m: f32) -> GeoOrigin {
    GeoOrigin {
        lat_deg: 38.867,
        lon_deg: 121.531,
        alt_amsl_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enu_ned_round_trip_and_axes() {
        let v = [1.0, 2.0, 3.0];
        assert_eq!(enu_to_ned(v), [2.0, 1.0, -3.0]);
        assert_eq!(ned_to_enu(enu_to_ned(v)), v);
        assert_eq!(flu_to_frd(v), [1.0, -2.0, -3.0]);
    }

    #[test]
    fn euler_round_trip_and_heading() {
        // Facing east in ENU is yaw 0; in NED that is heading 90 degrees.
        let ned = euler_enu_flu_to_ned_frd([0.1, 0.2, 0.0]);
        assert!((ned[2] - core::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert!((ned[1] + 0.2).abs() < 1e-6);
        for e in [[0.1f32, -0.3, 2.0], [-0.5, 0.4, -3.0], [0.0, 0.0, 3.1]] {
            let back = euler_ned_frd_to_enu_flu(euler_enu_flu_to_ned_frd(e));
            for i in 0..3 {
                assert!((wrap_pi(back[i] - e[i])).abs() < 1e-5, "{e:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn quaternion_is_unit_and_matches_yaw() {
        let q = quaternion_from_euler([0.0, 0.0, 1.0]);
        let n = q.iter().map(|c| c * c).sum::<f32>();
        assert!((n - 1.0).abs() < 1e-6);
        assert!((q[0] - cosf(0.5)).abs() < 1e-6 && (q[3] - sinf(0.5)).abs() < 1e-6);
    }

    #[test]
    fn geodetic_round_trip() {
        let home = test_origin(0.0);
        let p = [120.0, -45.0, -3.5];
        let (lat, lon, alt) = home.to_global(p);
        let back = home.to_local_enu(lat, lon, alt);
        for i in 0..3 {
            assert!((back[i] - p[i]).abs() < 1e-3, "{back:?}");
        }
        // 1e-5 degree of latitude is about 1.11 m north.
        let north = home.to_local_enu(home.lat_deg + 1e-5, home.lon_deg, 0.0);
        assert!((north[1] - 1.113).abs() < 0.01);
    }
}
