//! The serial wire format of one activation: framed (sync, two payload bytes, check) or raw (the
//! two payload bytes alone), and a streaming decoder that resynchronises after noise.
//!
//! Framed layout (docs/robot-link.md has the byte-by-byte table and the reasoning):
//!
//! | byte | value                                                       |
//! |------|-------------------------------------------------------------|
//! | 0    | `0xA5`, the sync byte (most significant bit set)            |
//! | 1    | activation bits 0-7                                         |
//! | 2    | activation bits 8-15 (zero above bit 11 on six legs)        |
//! | 3    | CRC-7/MMC of bytes 0-2 (most significant bit always clear)  |
//!
//! Because the check byte never has its top bit set and the sync byte always has, no frame can
//! start at the check byte or end on the next frame's sync byte; with 12-bit activations the high
//! payload byte is at most 0x0F, so a clean stream of six-legged frames can only lock at true frame
//! starts, whatever byte the receiver starts listening at.

use crate::activation::Activation;
use crc::{CRC_7_MMC, Crc};

/// First byte of every framed activation.
pub const SYNC: u8 = 0xA5;

/// Bytes in one framed activation.
pub const FRAME_LEN: usize = 4;

/// Bytes in one raw activation.
pub const RAW_LEN: usize = 2;

const CHECK: Crc<u8> = Crc::<u8>::new(&CRC_7_MMC);

/// How activations are put on the serial line.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Framing {
    /// Sync byte, activation little-endian, check byte (4 bytes).
    Framed,
    /// Activation little-endian only (2 bytes); the receiver must count bytes from power-up.
    Raw,
}

impl Framing {
    pub const fn frame_len(self) -> usize {
        match self {
            Framing::Framed => FRAME_LEN,
            Framing::Raw => RAW_LEN,
        }
    }

    pub const fn name(self) -> &'static str {
        match self {
            Framing::Framed => "framed",
            Framing::Raw => "raw",
        }
    }
}

/// The check byte of a frame whose first three bytes are `head`.
pub fn check_byte(head: [u8; 3]) -> u8 {
    CHECK.checksum(&head)
}

/// One framed activation.
pub fn encode_framed(activation: Activation) -> [u8; FRAME_LEN] {
    let [low, high] = activation.0.to_le_bytes();
    [SYNC, low, high, check_byte([SYNC, low, high])]
}

/// One raw activation.
pub fn encode_raw(activation: Activation) -> [u8; RAW_LEN] {
    activation.0.to_le_bytes()
}

/// Encodes into `out` (at least 4 bytes) and returns the bytes to send, without allocating.
pub fn encode_into(framing: Framing, activation: Activation, out: &mut [u8; FRAME_LEN]) -> &[u8] {
    match framing {
        Framing::Framed => {
            *out = encode_framed(activation);
            &out[..]
        }
        Framing::Raw => {
            out[..RAW_LEN].copy_from_slice(&encode_raw(activation));
            &out[..RAW_LEN]
        }
    }
}

/// Whether four bytes form a valid frame.
pub fn is_valid_frame(bytes: [u8; FRAME_LEN]) -> bool {
    bytes[0] == SYNC && bytes[3] == check_byte([bytes[0], bytes[1], bytes[2]])
}

/// A byte-at-a-time receiver of framed activations, as the robot's side would run it: hunt for the
/// sync byte, collect four bytes, accept them if the check byte matches, else slide forward by one
/// byte and hunt again. It never allocates and never needs more than four bytes of memory.
#[derive(Clone, Debug, Default)]
pub struct FrameDecoder {
    window: [u8; FRAME_LEN],
    filled: usize,
    discarded: u64,
}

impl FrameDecoder {
    pub fn new() -> Self {
        Self::default()
    }

    /// Bytes thrown away while hunting for a frame (noise, or frames cut by a reconnect).
    pub fn discarded(&self) -> u64 {
        self.discarded
    }

    /// Feeds one byte; returns an activation when it completes a valid frame.
    pub fn push(&mut self, byte: u8) -> Option<Activation> {
        if self.filled == 0 && byte != SYNC {
            self.discarded += 1;
            return None;
        }
        self.window[self.filled] = byte;
        self.filled += 1;
        if self.filled < FRAME_LEN {
            return None;
        }
        if is_valid_frame(self.window) {
            self.filled = 0;
            return Some(Activation(u16::from_le_bytes([
                self.window[1],
                self.window[2],
            ])));
        }
        // Not a frame: the sync byte was noise or payload. Keep whatever follows it from the next
        // sync byte on, because a true frame may start inside the rejected window.
        let next_sync = self.window[1..]
            .iter()
            .position(|&b| b == SYNC)
            .map(|i| i + 1);
        match next_sync {
            Some(start) => {
                self.discarded += start as u64;
                self.window.copy_within(start.., 0);
                self.filled = FRAME_LEN - start;
            }
            None => {
                self.discarded += FRAME_LEN as u64;
                self.filled = 0;
            }
        }
        None
    }

    /// Feeds many bytes, calling `emit` for each decoded activation.
    pub fn push_all(&mut self, bytes: &[u8], mut emit: impl FnMut(Activation)) {
        for &byte in bytes {
            if let Some(activation) = self.push(byte) {
                emit(activation);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn decode(bytes: &[u8]) -> Vec<u16> {
        let mut decoder = FrameDecoder::new();
        let mut out = Vec::new();
        decoder.push_all(bytes, |a| out.push(a.0));
        out
    }

    #[test]
    fn known_frames_byte_by_byte() {
        // The paper's tripod phase 100101101001 = 0x969.
        let frame = encode_framed(Activation(0x969));
        assert_eq!(&frame[..3], &[0xA5, 0x69, 0x09]);
        assert_eq!(frame[3], check_byte([0xA5, 0x69, 0x09]));
        assert!(frame[3] < 0x80);
        assert_eq!(encode_raw(Activation(0x969)), [0x69, 0x09]);
        // The examples of docs/robot-link.md.
        assert_eq!(encode_framed(Activation(0x969)), [0xA5, 0x69, 0x09, 0x61]);
        assert_eq!(
            encode_framed(Activation::RELAX_ALL),
            [0xA5, 0x00, 0x00, 0x6C]
        );
        assert_eq!(encode_framed(Activation(0x696)), [0xA5, 0x96, 0x06, 0x0A]);
        assert_eq!(encode_framed(Activation(0xBEEF)), [0xA5, 0xEF, 0xBE, 0x5D]);
        // CRC-7/MMC's catalogue check value, so the receiver can use any conforming implementation.
        assert_eq!(CHECK.checksum(b"123456789"), 0x75);
    }

    #[test]
    fn check_byte_never_has_its_top_bit_set() {
        for word in 0..=u16::MAX {
            assert!(encode_framed(Activation(word))[3] < 0x80, "{word:#06x}");
        }
    }

    #[test]
    fn every_single_and_double_bit_error_is_detected() {
        for word in (0..=u16::MAX).step_by(331) {
            let frame = u32::from_le_bytes(encode_framed(Activation(word)));
            for i in 0..32 {
                for j in i..32 {
                    // i == j: one flipped bit; otherwise two.
                    let damaged = (frame ^ (1 << i | 1 << j)).to_le_bytes();
                    assert!(!is_valid_frame(damaged), "{word:#06x} bits {i} {j}");
                }
            }
        }
    }

    #[test]
    fn a_clean_twelve_bit_stream_locks_only_on_true_frames_from_any_offset() {
        // Exhaustive over every pair of consecutive 12-bit activations would be 2^24 streams; the
        // argument only needs each activation once as the first and as the second frame.
        for word in 0..0x1000u16 {
            let next = word.rotate_left(5) & 0x0fff;
            let mut stream = Vec::new();
            for w in [word, next, word] {
                stream.extend_from_slice(&encode_framed(Activation(w)));
            }
            for offset in 1..FRAME_LEN {
                let decoded = decode(&stream[offset..]);
                assert_eq!(
                    decoded,
                    vec![next, word],
                    "word {word:#05x} offset {offset}"
                );
            }
        }
    }

    #[test]
    fn encode_into_gives_frame_or_raw_bytes() {
        let mut buffer = [0u8; FRAME_LEN];
        assert_eq!(
            encode_into(Framing::Raw, Activation(0xBEEF), &mut buffer),
            &[0xEF, 0xBE]
        );
        assert_eq!(
            encode_into(Framing::Framed, Activation(0xBEEF), &mut buffer).len(),
            4
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x6a17d),
            failure_persistence: None,
            ..ProptestConfig::default()
        })]

        #[test]
        fn decoder_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
            let decoded = decode(&bytes);
            prop_assert!(decoded.len() <= bytes.len() / FRAME_LEN);
        }

        #[test]
        fn encode_decode_round_trip(words in proptest::collection::vec(any::<u16>(), 0..64)) {
            let mut stream = Vec::new();
            for &w in &words {
                stream.extend_from_slice(&encode_framed(Activation(w)));
            }
            prop_assert_eq!(decode(&stream), words);
        }

        #[test]
        fn resynchronises_after_garbage(
            garbage in proptest::collection::vec(any::<u8>(), 0..64),
            words in proptest::collection::vec(0u16..0x1000, 1..16),
        ) {
            // Garbage can at worst complete one false frame that swallows the start of the first
            // true frame; after that every frame of a six-legged stream decodes.
            let mut stream = garbage.clone();
            for &w in &words {
                stream.extend_from_slice(&encode_framed(Activation(w)));
            }
            let decoded = decode(&stream);
            let tail = &words[1..];
            prop_assert!(decoded.len() >= tail.len());
            prop_assert_eq!(&decoded[decoded.len() - tail.len()..], tail);
            let last_before_tail = decoded.len() - tail.len();
            // Whatever came before the tail is at most the garbage's false frames and the first word.
            prop_assert!(last_before_tail <= garbage.len() / FRAME_LEN + 1);
        }
    }
}
