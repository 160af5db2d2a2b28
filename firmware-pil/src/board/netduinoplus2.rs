//! QEMU's `netduinoplus2` (STM32F405RG, Cortex-M4F at 168 MHz): SysTick on the core clock as the
//! tick counter. On a real STM32F4 board the same works once the PLL runs the core at 168 MHz
//! (docs/pil.md says what to add: RCC/PLL and flash wait states).

use super::Board;
use cortex_m::peripheral::syst::SystClkSource;

/// The board.
pub struct Netduinoplus2 {
    syst: cortex_m::peripheral::SYST,
}

impl Board for Netduinoplus2 {
    fn init(p: cortex_m::Peripherals) -> Self {
        let mut syst = p.SYST;
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(0x00FF_FFFF);
        syst.clear_current();
        syst.enable_counter();
        Self { syst }
    }

    fn ticks(&self) -> u32 {
        let _ = &self.syst;
        cortex_m::peripheral::SYST::get_current()
    }
}
