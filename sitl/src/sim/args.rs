//! `sitl run`'s command line and what it resolves to: endpoints (PX4 SITL ports, shifted by
//! `--instance`), identity, home, directories.

use crate::net::EndpointConfig;
use std::net::SocketAddr;
use std::path::PathBuf;

/// PX4 SITL: the vehicle's ground-station socket binds 18570 + instance...
pub const GCS_BIND_PORT: u16 = 18570;
/// ...and sends to QGroundControl's 14550 (the same for every instance, so one ground station sees
/// every vehicle).
pub const GCS_REMOTE_PORT: u16 = 14550;
/// The SDK/offboard socket binds 14580 + instance...
pub const SDK_BIND_PORT: u16 = 14580;
/// ...and sends to 14540 + instance (MAVSDK's `udpin://0.0.0.0:14540` for instance 0).
pub const SDK_REMOTE_PORT: u16 = 14540;

/// Arguments of `sitl run`.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// Vehicle parameters (the plant's TOML, overlays, --set).
    #[command(flatten)]
    pub params: crate::cli::ParamArgs,
    /// Simulated seconds per wall-clock second; `inf` runs as fast as the machine can. Only how
    /// long the loop sleeps depends on it (see docs/sitl.md, "Time").
    #[arg(
        long,
        default_value_t = 1.0,
        value_name = "N",
        allow_negative_numbers = true
    )]
    pub speedup: f64,
    /// Vehicle instance N: bound ports +N, SDK remote port +N, system id 1+N (PX4's multi-vehicle
    /// convention). Explicit address flags are used as given.
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub instance: u8,
    /// MAVLink system id (default 1 + instance).
    #[arg(long, value_name = "N")]
    pub sysid: Option<u8>,
    /// Where the ground-station endpoint sends [default: 127.0.0.1:14550].
    #[arg(long, value_name = "ADDR")]
    pub gcs_remote: Option<SocketAddr>,
    /// Where the SDK endpoint sends [default: 127.0.0.1:(14540 + instance)].
    #[arg(long, value_name = "ADDR")]
    pub sdk_remote: Option<SocketAddr>,
    /// Local address of the ground-station endpoint [default: 0.0.0.0:(18570 + instance)].
    #[arg(long, value_name = "ADDR")]
    pub gcs_bind: Option<SocketAddr>,
    /// Local address of the SDK endpoint [default: 0.0.0.0:(14580 + instance)].
    #[arg(long, value_name = "ADDR")]
    pub sdk_bind: Option<SocketAddr>,
    /// Home on the water surface: latitude [deg], longitude [deg], altitude AMSL [m].
    #[arg(
        long,
        value_name = "LAT,LON,ALT",
        default_value = "38.8670,121.5310,0.0",
        value_parser = parse_home,
        allow_hyphen_values = true
    )]
    pub home: Home,
    /// Persistent state (params.toml, signing.bin) [default: sitl-data/<instance>].
    #[arg(long, value_name = "DIR")]
    pub data_dir: Option<PathBuf>,
    /// Wipe the persisted parameters and the signing key at start (like ArduPilot's -w).
    #[arg(short = 'w', long)]
    pub wipe: bool,
    /// Turn MAVLink 2 signing on with the key in FILE (64 hex digits; keep it owner-only). The
    /// key is then kept in the data directory (see docs/security.md).
    #[arg(long, value_name = "FILE", conflicts_with = "clear_signing_key")]
    pub signing_key_file: Option<PathBuf>,
    /// Delete the stored signing key at start: signing off (`-w` does this too).
    #[arg(long)]
    pub clear_signing_key: bool,
    /// Where each run writes <stamp>.tlog and <stamp>.csv [default: <data-dir>/logs].
    #[arg(long, value_name = "DIR")]
    pub log_dir: Option<PathBuf>,
    /// Most runs (tlog + CSV pairs) kept in the log directory, this one included; the oldest
    /// are removed first (ArduPilot's LOG_MAX_FILES default).
    #[arg(long, default_value_t = 500, value_name = "N",
          value_parser = clap::value_parser!(u32).range(1..))]
    pub log_max_runs: u32,
    /// Most megabytes the log directory's runs take together; the oldest are removed first,
    /// and a run that alone exceeds it stops writing its logs.
    #[arg(long, default_value_t = 2048, value_name = "MB")]
    pub log_max_mb: u64,
    /// The run stops writing its logs when the disk has less free space than this (PX4's
    /// logger: "SD almost full" below 50 MB), which keeps room for the parameter, plan and key
    /// saves.
    #[arg(long, default_value_t = 50, value_name = "MB")]
    pub log_min_free_mb: u64,
    /// Write the state CSV while disarmed too (`false`: only while armed, ArduPilot's
    /// LOG_DISARMED 0).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set, value_name = "BOOL")]
    pub log_disarmed: bool,
    /// Stop after this many simulated seconds (default: run until Ctrl-C).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Rows per simulated second in the state CSV (at most one per integration step).
    #[arg(long, default_value_t = 50.0, value_name = "HZ")]
    pub csv_rate: f64,
    /// Firmware controller defaults (`NAME = value`; not the vehicle model or SIM_*, which come
    /// from the vehicle file), applied before the persisted parameters [default:
    /// params/controller.toml if present, else the firmware's built-in defaults it lists].
    #[arg(long, value_name = "FILE")]
    pub controller: Option<PathBuf>,
    /// The vehicle model the firmware flies with: `plant` (VEH_* from the plant's parameters,
    /// after --params, --overlay and --set) or `nominal` (the bundled vehicle's, whatever the
    /// overlays change: a vehicle that is not its model). Persisted VEH_* values still apply on
    /// top.
    #[arg(long, value_enum, default_value_t = crate::bridge::FirmwareModel::Plant)]
    pub firmware_model: crate::bridge::FirmwareModel,
    /// Serve the live 3D view on ADDR:PORT (read-only; docs/view.md) [default when given
    /// without a value: 127.0.0.1:8080].
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1,
          default_missing_value = crate::view::DEFAULT_ADDR)]
    pub view: Option<SocketAddr>,
    /// Processor in the loop: fly the firmware built for the flight controller (the
    /// firmware-pil image) in QEMU's STM32F405 instead of the host build (docs/pil.md).
    #[arg(long)]
    pub pil: bool,
}

/// Home position on the water surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Home {
    /// Latitude [deg].
    pub lat_deg: f64,
    /// Longitude [deg].
    pub lon_deg: f64,
    /// Altitude of the water surface above mean sea level [m].
    pub alt_amsl_m: f32,
}

fn parse_home(s: &str) -> Result<Home, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [lat, lon, alt] = parts[..] else {
        return Err(format!("expected LAT,LON,ALT, got {s:?}"));
    };
    let num = |what: &str, v: &str| {
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{what} {v:?} is not a number"))
    };
    let (lat_deg, lon_deg, alt) = (
        num("latitude", lat)?,
        num("longitude", lon)?,
        num("altitude", alt)?,
    );
    if !(-90.0..=90.0).contains(&lat_deg) {
        return Err(format!("latitude {lat_deg} outside [-90, 90]"));
    }
    if !(-180.0..=180.0).contains(&lon_deg) {
        return Err(format!("longitude {lon_deg} outside [-180, 180]"));
    }
    if !(-1000.0..=10_000.0).contains(&alt) {
        return Err(format!("altitude {alt} m outside [-1000, 10000]"));
    }
    Ok(Home {
        lat_deg,
        lon_deg,
        alt_amsl_m: alt as f32,
    })
}

/// Everything `sitl run` derives from its arguments, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct RunConfig {
    /// MAVLink system id.
    pub system_id: u8,
    /// The ground-station endpoint, then the SDK endpoint.
    pub endpoints: Vec<EndpointConfig>,
    /// Home.
    pub home: Home,
    /// Speedup (> 0, may be infinite).
    pub speedup: f64,
    /// Simulated run length [us], if bounded.
    pub duration_us: Option<u64>,
    /// Directory of params.toml.
    pub data_dir: PathBuf,
    /// Directory of the tlog and the state CSV.
    pub log_dir: PathBuf,
    /// State CSV rows per simulated second.
    pub csv_rate_hz: f64,
}

/// An argument combination that cannot run.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum ArgsError {
    /// Bad --speedup.
    #[error("--speedup {0} must be a positive number (or inf)")]
    Speedup(f64),
    /// Bad --duration.
    #[error("--duration {0} must be a positive number of seconds")]
    Duration(f64),
    /// System id 0 or above 255.
    #[error("system id {0} must be in 1..=255 (--sysid, or 1 + --instance)")]
    SystemId(u32),
    /// A shifted default port past 65535.
    #[error("--instance {0} shifts a port past 65535")]
    Instance(u8),
    /// Bad --csv-rate.
    #[error("--csv-rate {0} must be a positive number")]
    CsvRate(f64),
}

impl RunArgs {
    /// Resolve defaults and check every value.
    pub fn resolve(&self) -> Result<RunConfig, ArgsError> {
        if self.speedup.is_nan() || self.speedup <= 0.0 {
            return Err(ArgsError::Speedup(self.speedup));
        }
        if !(self.csv_rate.is_finite() && self.csv_rate > 0.0) {
            return Err(ArgsError::CsvRate(self.csv_rate));
        }
        let duration_us = match self.duration {
            None => None,
            Some(d) if d.is_finite() && d > 0.0 && d < 1e9 => Some((d * 1e6).round() as u64),
            Some(d) => return Err(ArgsError::Duration(d)),
        };
        let n = self.instance;
        let system_id = match self.sysid {
            Some(id) => id,
            None => {
                u8::try_from(1 + u32::from(n)).map_err(|_| ArgsError::SystemId(1 + u32::from(n)))?
            }
        };
        if system_id == 0 {
            return Err(ArgsError::SystemId(0));
        }
        let port = |base: u16| base.checked_add(u16::from(n)).ok_or(ArgsError::Instance(n));
        let any = |p: u16| SocketAddr::from(([0, 0, 0, 0], p));
        let local = |p: u16| SocketAddr::from(([127, 0, 0, 1], p));
        let endpoints = vec![
            EndpointConfig {
                name: "gcs".into(),
                bind: self.gcs_bind.unwrap_or(any(port(GCS_BIND_PORT)?)),
                default_remote: self.gcs_remote.unwrap_or(local(GCS_REMOTE_PORT)),
            },
            EndpointConfig {
                name: "sdk".into(),
                bind: self.sdk_bind.unwrap_or(any(port(SDK_BIND_PORT)?)),
                default_remote: self.sdk_remote.unwrap_or(local(port(SDK_REMOTE_PORT)?)),
            },
        ];
        let data_dir = self
            .data_dir
            .clone()
            .unwrap_or_else(|| PathBuf::from("sitl-data").join(n.to_string()));
        let log_dir = self
            .log_dir
            .clone()
            .unwrap_or_else(|| data_dir.join("logs"));
        Ok(RunConfig {
            system_id,
            endpoints,
            home: self.home,
            speedup: self.speedup,
            duration_us,
            data_dir,
            log_dir,
            csv_rate_hz: self.csv_rate,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Wrap {
        #[command(flatten)]
        run: RunArgs,
    }

    fn parse(args: &[&str]) -> Result<RunConfig, String> {
        let w = Wrap::try_parse_from(std::iter::once("sitl").chain(args.iter().copied()))
            .map_err(|e| e.to_string())?;
        w.run.resolve().map_err(|e| e.to_string())
    }

    #[test]
    fn test_defaults_are_px4_ports_sysid_1_and_the_harbour() {
        let c = parse(&[]).unwrap();
        assert_eq!(c.system_id, 1);
        assert_eq!(c.endpoints[0].bind, "0.0.0.0:18570".parse().unwrap());
        assert_eq!(
            c.endpoints[0].default_remote,
            "127.0.0.1:14550".parse().unwrap()
        );
        assert_eq!(c.endpoints[1].bind, "0.0.0.0:14580".parse().unwrap());
        assert_eq!(
            c.endpoints[1].default_remote,
            "127.0.0.1:14540".parse().unwrap()
        );
        assert_eq!(
            c.home,
            Home {
                lat_deg: 38.867,
                lon_deg: 121.531,
                alt_amsl_m: 0.0
            }
        );
        assert_eq!(c.data_dir, PathBuf::from("sitl-data/0"));
        assert_eq!(c.log_dir, PathBuf::from("sitl-data/0/logs"));
        assert_eq!((c.speedup, c.duration_us), (1.0, None));
    }

    #[test]
    fn test_firmware_model_flag() {
        use crate::bridge::FirmwareModel;
        let args = |a: &[&str]| {
            Wrap::try_parse_from(std::iter::once("sitl").chain(a.iter().copied()))
                .map(|w| w.run.firmware_model)
                .map_err(|e| e.to_string())
        };
        assert_eq!(args(&[]), Ok(FirmwareModel::Plant));
        assert_eq!(
            args(&["--firmware-model", "nominal"]),
            Ok(FirmwareModel::Nominal)
        );
        assert!(args(&["--firmware-model", "table"]).is_err());
    }

    #[test]
    fn test_instance_shifts_ports_and_sysid() {
        let c = parse(&["--instance", "3"]).unwrap();
        assert_eq!(c.system_id, 4);
        assert_eq!(c.endpoints[0].bind.port(), 18573);
        assert_eq!(c.endpoints[0].default_remote.port(), 14550);
        assert_eq!(c.endpoints[1].bind.port(), 14583);
        assert_eq!(c.endpoints[1].default_remote.port(), 14543);
        assert_eq!(c.data_dir, PathBuf::from("sitl-data/3"));
        // Explicit values win over the shift.
        let c = parse(&[
            "--instance",
            "3",
            "--sysid",
            "42",
            "--sdk-bind",
            "127.0.0.1:0",
        ])
        .unwrap();
        assert_eq!(c.system_id, 42);
        assert_eq!(c.endpoints[1].bind, "127.0.0.1:0".parse().unwrap());
    }

    #[test]
    fn test_negative_speedup_is_refused_as_a_number() {
        let e = parse(&["--speedup", "-10"]).unwrap_err();
        assert!(e.contains("--speedup -10 must be a positive number"), "{e}");
    }

    #[test]
    fn test_bad_values_are_refused() {
        for bad in [
            &["--speedup", "0"][..],
            &["--speedup", "-2"],
            &["--speedup", "NaN"],
            &["--duration", "0"],
            &["--sysid", "0"],
            &["--instance", "255"],
            &["--home", "91,0,0"],
            &["--home", "1,2"],
            &["--home", "a,b,c"],
            &["--csv-rate", "0"],
        ] {
            assert!(parse(bad).is_err(), "{bad:?} accepted");
        }
        let c = parse(&[
            "--speedup",
            "inf",
            "--duration",
            "2.5",
            "--home",
            "-33.86,151.21,1.5",
        ])
        .unwrap();
        assert!(c.speedup.is_infinite());
        assert_eq!(c.duration_us, Some(2_500_000));
        assert_eq!(c.home.lat_deg, -33.86);
    }
}
