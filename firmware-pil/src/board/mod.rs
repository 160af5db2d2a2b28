//! The board layer: what the image needs of the chip besides the core, one file per board.
//! A board gives [`Board::init`] (clocks, the counter) and [`Board::ticks`] (a free-running
//! down-counter of core clock ticks, 24 bits, as SysTick). Porting to another board is one more
//! file here and the `use` below (docs/pil.md).

mod netduinoplus2;

pub use netduinoplus2::Netduinoplus2 as Current;

/// What the image asks of a board.
pub trait Board {
    /// Bring up the clock and the tick counter.
    fn init(p: cortex_m::Peripherals) -> Self;
    /// The tick counter now (counts down, wraps at 2^24).
    fn ticks(&self) -> u32;
}

/// Ticks from `start` to `end` of a 24-bit down-counter (one wrap at most).
pub fn elapsed_ticks(start: u32, end: u32) -> u32 {
    start.wrapping_sub(end) & 0x00FF_FFFF
}
