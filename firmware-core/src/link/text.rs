//! STATUSTEXT composition without a heap: a buffer of [`TEXT_MAX_LEN`] bytes that `write!`
//! fills (cut at a character boundary when longer). The outbox sends a text of more than
//! [`STATUSTEXT_LEN`] bytes as a chunked STATUSTEXT (MAVLink 2 `id`, `chunk_seq`), which
//! MAVProxy, MAVSDK and QGroundControl join again.

use core::fmt;

/// Bytes of one STATUSTEXT.text field (one chunk).
pub const STATUSTEXT_LEN: usize = 50;
/// Longest text [bytes]: three chunks, the last one short (a [`Text`] stays small enough to be
/// passed and returned by value).
pub const TEXT_MAX_LEN: usize = 120;
const _: () = assert!(TEXT_MAX_LEN <= u8::MAX as usize, "Text::len is a u8");

/// A text of at most [`TEXT_MAX_LEN`] bytes.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Text {
    bytes: [u8; TEXT_MAX_LEN],
    len: u8,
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
            bytes: [0; TEXT_MAX_LEN],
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
        core::str::from_utf8(&self.bytes[..self.len()]).unwrap_or("")
    }

    /// Length [bytes].
    pub fn len(&self) -> usize {
        usize::from(self.len)
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The STATUSTEXT.text fields that carry the text, zero-padded: one for a text of up to
    /// [`STATUSTEXT_LEN`] bytes; else chunks of exactly that many bytes and a shorter last one,
    /// an empty one when the text fills its chunks (a receiver knows the last chunk by its
    /// terminating zero).
    pub fn chunks(&self) -> impl Iterator<Item = [u8; STATUSTEXT_LEN]> + '_ {
        let len = self.len();
        let n = if len <= STATUSTEXT_LEN {
            1
        } else {
            len / STATUSTEXT_LEN + 1
        };
        (0..n).map(move |i| {
            let mut field = [0u8; STATUSTEXT_LEN];
            let start = (i * STATUSTEXT_LEN).min(len);
            let end = (start + STATUSTEXT_LEN).min(len);
            field[..end - start].copy_from_slice(&self.bytes[start..end]);
            field
        })
    }

    /// The first STATUSTEXT.text field only (the text cut to one chunk): for a path that sends a
    /// single STATUSTEXT message.
    pub fn to_field(&self) -> [u8; STATUSTEXT_LEN] {
        let mut field = [0u8; STATUSTEXT_LEN];
        let n = self.len().min(STATUSTEXT_LEN);
        field[..n].copy_from_slice(&self.bytes[..n]);
        field
    }
}

impl fmt::Write for Text {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for c in s.chars() {
            let mut utf8 = [0u8; 4];
            let enc = c.encode_utf8(&mut utf8).as_bytes();
            let len = self.len();
            if len + enc.len() > TEXT_MAX_LEN {
                return Ok(());
            }
            self.bytes[len..len + enc.len()].copy_from_slice(enc);
            // At most TEXT_MAX_LEN (< 256): fits.
            self.len = (len + enc.len()) as u8;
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
    use std::vec::Vec;

    fn joined(t: &Text) -> Vec<u8> {
        t.chunks()
            .flat_map(|c| c.into_iter().take_while(|b| *b != 0).collect::<Vec<_>>())
            .collect()
    }

    #[test]
    fn test_long_text_is_cut_at_the_maximum_on_a_character_boundary() {
        let t = crate::text!("{} {:.1}", "x".repeat(200).as_str(), 1.25f32);
        assert_eq!(t.as_str().len(), TEXT_MAX_LEN);
        let u = Text::of("depth 3.0 m: é");
        assert_eq!(u.as_str(), "depth 3.0 m: é");
        let mut s = "y".repeat(TEXT_MAX_LEN - 1);
        s.push('é');
        assert_eq!(Text::of(&s).len(), TEXT_MAX_LEN - 1);
    }

    #[test]
    fn test_short_text_is_one_chunk() {
        let t = Text::of("Mode RTL: commanded");
        let c: Vec<_> = t.chunks().collect();
        assert_eq!(c.len(), 1);
        assert_eq!(&c[0][..19], b"Mode RTL: commanded");
        assert!(c[0][19..].iter().all(|b| *b == 0));
        let full = Text::of(&"z".repeat(STATUSTEXT_LEN));
        assert_eq!(
            full.chunks().count(),
            1,
            "50 bytes fit one field without a terminator"
        );
    }

    #[test]
    fn test_long_text_chunks_are_full_but_the_last_and_join_to_the_text() {
        for len in [51, 99, 100, 101, TEXT_MAX_LEN] {
            let s: std::string::String =
                (0..len).map(|i| (b'a' + (i % 26) as u8) as char).collect();
            let t = Text::of(&s);
            let c: Vec<_> = t.chunks().collect();
            assert_eq!(joined(&t), s.as_bytes(), "{len}");
            let (last, full) = c.split_last().unwrap();
            assert!(full.iter().all(|f| f.iter().all(|b| *b != 0)), "{len}");
            assert_eq!(
                *last.last().unwrap(),
                0,
                "{len}: the last chunk is terminated"
            );
            // A text that fills its chunks ends with an empty one.
            assert_eq!(c.len(), len / STATUSTEXT_LEN + 1, "{len}");
        }
    }
}
