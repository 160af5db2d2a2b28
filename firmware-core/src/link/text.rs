//! STATUSTEXT composition without a heap: a 50-byte buffer that `write!` fills and silently cuts
//! (at a character boundary) when the text is longer than the MAVLink field.

use core::fmt;

/// Bytes of STATUSTEXT.text.
pub const STATUSTEXT_LEN: usize = 50;

/// A text of at most [`STATUSTEXT_LEN`] bytes.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Text {
    bytes: [u8; STATUSTEXT_LEN],
    len: usize,
}

impl Default for Text {
    fn default() -> Self {
        Self::new()
    }
}

impl Text {
    /// Empty text.
    pub const fn new() -> Self {
        Self {
            bytes: [0; STATUSTEXT_LEN],
            len: 0,
        }
    }

    /// Text of a string, cut to fit.
    pub fn of(s: &str) -> Self {
        let mut t = Self::new();
        let _ = fmt::Write::write_str(&mut t, s);
        t
    }

    /// The text.
    pub fn as_str(&self) -> &str {
        core::str::from_utf8(&self.bytes[..self.len]).unwrap_or("")
    }

    /// The text as the zero-padded MAVLink field.
    pub fn to_field(&self) -> [u8; STATUSTEXT_LEN] {
        self.bytes
    }
}

impl fmt::Write for Text {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for c in s.chars() {
            let mut utf8 = [0u8; 4];
            let enc = c.encode_utf8(&mut utf8).as_bytes();
            if self.len + enc.len() > STATUSTEXT_LEN {
                return Ok(());
            }
            self.bytes[self.len..self.len + enc.len()].copy_from_slice(enc);
            self.len += enc.len();
        }
        Ok(())
    }
}

impl fmt::Debug for Text {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.as_str(), f)
    }
}

/// `text!("fmt", args..)`: a [`Text`] from a format string.
#[macro_export]
macro_rules! text {
    ($($arg:tt)*) => {{
        let mut t = $crate::link::text::Text::new();
        let _ = core::fmt::Write::write_fmt(&mut t, format_args!($($arg)*));
        t
    }};
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_long_text_is_cut_at_fifty_bytes() {
        let t = crate::text!("{} {:.1}", "x".repeat(60).as_str(), 1.25f32);
        assert_eq!(t.as_str().len(), STATUSTEXT_LEN);
        let u = Text::of("depth 3.0 m: é");
        assert_eq!(u.as_str(), "depth 3.0 m: é");
    }
}
