//! Instructions per step, per mode, as the image counted them under `-icount`, and the memory
//! figures: the PIL run's budget report (docs/pil.md, docs/performance.md).

use super::image::{Hello, StepCost};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// The worst step a 1 kHz loop may take [instructions] (docs/performance.md: ~15 % of 1 ms at
/// 168 MHz and the CPI assumed there).
pub const WORST_STEP_INSTRUCTIONS: u64 = 15_000;
/// The worst autopilot step measured today (a step that encodes telemetry; docs/pil.md says
/// why it is above [`WORST_STEP_INSTRUCTIONS`] and what is left to do): a regression guard.
pub const AUTOPILOT_WORST_STEP_NOW: u64 = 22_000;
/// The mean step [instructions].
pub const MEAN_STEP_INSTRUCTIONS: u64 = 7_000;
/// RAM the firmware may take: .data + .bss + the stack's high-water mark [B].
pub const RAM_BYTES: u64 = 96 * 1024;
/// Flash the firmware may take [B].
pub const FLASH_BYTES: u64 = 256 * 1024;

/// One mode's counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ModeStats {
    /// Steps.
    pub steps: u64,
    /// Sum of the steps' instructions (step + transmit).
    pub total: u64,
    /// The worst step (step + transmit).
    pub worst: u64,
    /// Simulated time of the worst step [us].
    pub worst_at_us: u64,
    /// The worst control step alone (without draining the frames).
    pub worst_step_only: u64,
}

impl ModeStats {
    /// Mean instructions per step.
    pub fn mean(&self) -> f64 {
        self.total as f64 / self.steps.max(1) as f64
    }
}

/// The counts of a run.
#[derive(Clone, Debug, Default)]
pub struct Budget {
    /// Per mode name ("disarmed", "AIR", "WATER", ...), in name order.
    pub modes: BTreeMap<String, ModeStats>,
    /// The image's memory figures.
    pub hello: Hello,
    /// Stack high-water mark [B] (at the end of the run).
    pub stack_bytes: u32,
}

impl Budget {
    /// Count one step of `mode` at `now_us`.
    pub fn note(&mut self, mode: &str, now_us: u64, c: StepCost) {
        let m = self.modes.entry(mode.to_string()).or_default();
        let total = u64::from(c.step) + u64::from(c.transmit);
        m.steps += 1;
        m.total += total;
        if total > m.worst {
            m.worst = total;
            m.worst_at_us = now_us;
        }
        m.worst_step_only = m.worst_step_only.max(u64::from(c.step));
    }

    /// Every mode together.
    pub fn all(&self) -> ModeStats {
        let mut a = ModeStats::default();
        for m in self.modes.values() {
            a.steps += m.steps;
            a.total += m.total;
            if m.worst > a.worst {
                a.worst = m.worst;
                a.worst_at_us = m.worst_at_us;
            }
            a.worst_step_only = a.worst_step_only.max(m.worst_step_only);
        }
        a
    }

    /// RAM: .data + .bss + stack [B].
    pub fn ram_bytes(&self) -> u64 {
        u64::from(self.hello.data_bytes)
            + u64::from(self.hello.bss_bytes)
            + u64::from(self.stack_bytes)
    }

    /// What exceeds a budget, one line each (empty when all hold).
    pub fn violations(&self) -> Vec<String> {
        let mut v = Vec::new();
        let a = self.all();
        if a.worst > WORST_STEP_INSTRUCTIONS {
            v.push(format!(
                "worst step {} instructions at t = {:.3} s > {WORST_STEP_INSTRUCTIONS}",
                a.worst,
                a.worst_at_us as f64 * 1e-6
            ));
        }
        if a.mean() > MEAN_STEP_INSTRUCTIONS as f64 {
            v.push(format!(
                "mean step {:.0} instructions > {MEAN_STEP_INSTRUCTIONS}",
                a.mean()
            ));
        }
        if self.ram_bytes() > RAM_BYTES {
            v.push(format!("RAM {} B > {RAM_BYTES}", self.ram_bytes()));
        }
        if u64::from(self.hello.flash_bytes) > FLASH_BYTES {
            v.push(format!(
                "flash {} B > {FLASH_BYTES}",
                self.hello.flash_bytes
            ));
        }
        v
    }

    /// The report: a table per mode, memory, and the budgets.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "PIL budget (QEMU netduinoplus2, -icount shift=0: instructions; 1 ms at 168 MHz = 168 k cycles)"
        );
        let _ = writeln!(
            s,
            "  {:<12} {:>8} {:>9} {:>9} {:>12} {:>10}",
            "mode", "steps", "mean", "worst", "worst at s", "step only"
        );
        let row = |s: &mut String, name: &str, m: &ModeStats| {
            let _ = writeln!(
                s,
                "  {:<12} {:>8} {:>9.0} {:>9} {:>12.3} {:>10}",
                name,
                m.steps,
                m.mean(),
                m.worst,
                m.worst_at_us as f64 * 1e-6,
                m.worst_step_only
            );
        };
        for (name, m) in &self.modes {
            row(&mut s, name, m);
        }
        row(&mut s, "all", &self.all());
        let h = &self.hello;
        let _ = writeln!(
            s,
            "  memory: Autopilot {} B; .data {} B, .bss {} B, stack high-water {} B: RAM {} B of {} (budget); flash {} B of {} (budget)",
            h.autopilot_bytes,
            h.data_bytes,
            h.bss_bytes,
            self.stack_bytes,
            self.ram_bytes(),
            RAM_BYTES,
            h.flash_bytes,
            FLASH_BYTES
        );
        let v = self.violations();
        if v.is_empty() {
            let _ = writeln!(
                s,
                "  budgets held: worst <= {WORST_STEP_INSTRUCTIONS}, mean <= {MEAN_STEP_INSTRUCTIONS} instructions, RAM, flash"
            );
        }
        for line in v {
            let _ = writeln!(s, "  OVER BUDGET: {line}");
        }
        s
    }
}
