//! Processor in the loop (`--pil`, docs/pil.md): the firmware built for the flight controller's
//! instruction set (the `firmware-pil` image, thumbv7em) runs in QEMU's netduinoplus2 (an
//! STM32F405) and flies the same plant in lock-step. Each step the host sends the feedback and
//! the datagrams that arrived; the image answers with the actuator commands and the frames to
//! send ([`image`]). The plant gets the image's commands and the ground stations its frames.
//!
//! The host keeps its own build of the same firmware beside it, fed the same inputs: the twin
//! serves what the host reads of the firmware (parameters to persist, the signing state, the
//! statistics, the CSV's view) and checks the image step for step. The first command or frame
//! that differs ends the run with both values: the two builds are the same code in IEEE f32
//! with the same `libm`, so a difference is a finding, never noise. [`budget`] counts the
//! image's instructions per step and mode.

pub mod budget;
pub mod image;

use anyhow::Context;
pub use budget::Budget;
use firmware_core::autopilot::Autopilot;
use firmware_core::feedback::{Actuators, Feedback};
use firmware_core::flight::Setpoint;
use firmware_core::params::ParamStore;
use firmware_core::pil::Target;
pub use image::{Image, StepInput};
use std::collections::VecDeque;

/// The first difference between the image's commands and the host build's, if any.
fn compare(step: u64, now_us: u64, image: &Actuators, host: &Actuators) -> Option<String> {
    let all = |a: &Actuators| {
        let mut v = a.rotor_omega_cmd_rad_s.to_vec();
        v.push(a.arm_angle_cmd_rad);
        v
    };
    // Bit for bit, except the sign of a zero: f32::min/max leave it unspecified, and x86-64
    // (minss/maxss) and the M4F (libm's fminf/fmaxf: no VMINNM before Armv8) resolve it
    // differently (docs/pil.md, "Same results").
    let same = |x: f32, y: f32| x.to_bits() == y.to_bits() || (x == 0.0 && y == 0.0);
    let differ = all(image).iter().zip(all(host)).any(|(x, y)| !same(*x, y));
    differ.then(|| {
        format!(
            "PIL: step {step} (t = {:.3} s): the image commanded {:?} rad/s, arm {} rad; the \
             host build {:?} rad/s, arm {} rad (docs/pil.md: same results)",
            now_us as f64 * 1e-6,
            image.rotor_omega_cmd_rad_s,
            image.arm_angle_cmd_rad,
            host.rotor_omega_cmd_rad_s,
            host.arm_angle_cmd_rad
        )
    })
}

/// The flight controller alone in the image, for `sitl scenario --pil`.
pub struct PilController {
    image: Image,
    budget: Budget,
    steps: u64,
}

impl PilController {
    /// Start the image with the scenario's firmware parameters.
    pub fn start(params: &ParamStore) -> anyhow::Result<Self> {
        let mut image = Image::start(&image::image_path()?)?;
        let boot = firmware_core::autopilot::BootConfig::new(1, 0.0, 0.0, 0.0);
        image.boot(Target::FlightController, &boot, params, None)?;
        let budget = Budget {
            hello: image.hello(),
            ..Budget::default()
        };
        Ok(Self {
            image,
            budget,
            steps: 0,
        })
    }

    /// One step in the image; its commands, which must equal the host build's `host`.
    pub fn step(
        &mut self,
        now_us: u64,
        fb: &Feedback,
        sp: &Setpoint,
        armed: bool,
        host: &Actuators,
        mode: &str,
    ) -> anyhow::Result<Actuators> {
        let mut none = Vec::new();
        let (act, cost) = self.image.step(
            now_us,
            now_us,
            fb,
            StepInput::Scenario(sp, armed),
            &mut none,
        )?;
        self.budget.note(mode, now_us, cost);
        if let Some(diff) = compare(self.steps, now_us, &act, host) {
            anyhow::bail!(diff);
        }
        self.steps += 1;
        Ok(act)
    }

    /// End the run: the budget report.
    pub fn finish(mut self) -> anyhow::Result<Budget> {
        self.budget.stack_bytes = self.image.finish()?;
        Ok(self.budget)
    }
}

/// The whole autopilot in the image, beside the host's twin, for `sitl run --pil`.
pub struct PilAutopilot {
    image: Option<Image>,
    budget: Budget,
    frames: VecDeque<Vec<u8>>,
    link_us: u64,
    steps: u64,
    failed: Option<String>,
}

impl PilAutopilot {
    /// Start the image and boot it as `twin` was booted (boot configuration, parameters,
    /// signing state).
    pub fn start(twin: &Autopilot) -> anyhow::Result<Self> {
        let mut image = Image::start(&image::image_path()?)?;
        let record = twin.signing_record();
        image
            .boot(
                Target::Autopilot,
                twin.boot_config(),
                twin.params(),
                record.as_ref().map(|r| &r[..]),
            )
            .context("cannot boot the PIL image")?;
        let budget = Budget {
            hello: image.hello(),
            ..Budget::default()
        };
        Ok(Self {
            image: Some(image),
            budget,
            frames: VecDeque::new(),
            link_us: 0,
            steps: 0,
            failed: None,
        })
    }

    /// Why the run must stop, once it must.
    pub fn failed(&self) -> Option<&str> {
        self.failed.as_deref()
    }

    fn fail(&mut self, e: anyhow::Error) {
        if self.failed.is_none() {
            self.failed = Some(format!("{e:#}"));
        }
        // The image is of no use past the first error; dropping it ends QEMU.
        self.image = None;
    }

    /// The link clock of the step boundary.
    pub fn set_link_time(&mut self, link_us: u64) {
        self.link_us = link_us;
    }

    /// A datagram the twin was handed too.
    pub fn receive(&mut self, now_us: u64, peer: u8, bytes: &[u8]) {
        let Some(image) = self.image.as_mut() else {
            return;
        };
        if let Err(e) = image.datagram(now_us, self.link_us, peer, bytes) {
            self.fail(e);
        }
    }

    /// The image's step; `host` is the twin's commands of the same step, `mode` its mode name
    /// for the budget.
    pub fn control(
        &mut self,
        now_us: u64,
        fb: &Feedback,
        sensors: &firmware_core::sensors::Sensors,
        host: &Actuators,
        mode: &str,
    ) -> Actuators {
        let Some(image) = self.image.as_mut() else {
            return *host;
        };
        let mut frames = Vec::new();
        match image.step(
            now_us,
            self.link_us,
            fb,
            StepInput::Autopilot(sensors),
            &mut frames,
        ) {
            Ok((act, cost)) => {
                self.budget.note(mode, now_us, cost);
                self.frames.extend(frames);
                if let Some(diff) = compare(self.steps, now_us, &act, host) {
                    self.fail(anyhow::anyhow!(diff));
                }
                self.steps += 1;
                act
            }
            Err(e) => {
                self.fail(e);
                *host
            }
        }
    }

    /// The image's next frame into `out`, checked against the twin's (`twin`, already in `out`).
    pub fn poll_transmit(&mut self, twin: Option<usize>, out: &mut [u8]) -> Option<usize> {
        let mine = self.frames.pop_front();
        let same = match (&mine, twin) {
            (None, None) => return None,
            (Some(f), Some(n)) => out.get(..n) == Some(&f[..]),
            _ => false,
        };
        if !same {
            let id = |b: &[u8]| {
                firmware_core::link::wire::Frames::new(b)
                    .next()
                    .and_then(|f| f.ok())
                    .map(|f| f.msgid)
            };
            let host_id = twin.and_then(|n| id(&out[..n]));
            let image_id = mine.as_deref().and_then(id);
            self.fail(anyhow::anyhow!(
                "PIL: step {}: the image sent frame {:?} (message id {image_id:?}), the host build \
                 {:?} (message id {host_id:?}) (docs/pil.md: same results)",
                self.steps,
                mine.as_ref().map(Vec::len),
                twin
            ));
            return None;
        }
        let f = mine?;
        out[..f.len()].copy_from_slice(&f);
        Some(f.len())
    }

    /// End the run: the budget report (the stack's high-water mark read from the image).
    pub fn finish(mut self) -> anyhow::Result<Budget> {
        if let Some(e) = self.failed.take() {
            anyhow::bail!(e);
        }
        if let Some(image) = self.image.take() {
            self.budget.stack_bytes = image.finish()?;
        }
        Ok(self.budget)
    }
}
