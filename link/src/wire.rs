//! The bytes on the wire. The payload is the `#[repr(C)]` sample exactly as it lies in iceoryx2's
//! shared memory (little-endian on every platform the project builds for; a big-endian peer's
//! `layout_version` reads wrong and is refused). The Zenoh attachment is an [`Envelope`].

use interfaces::{CommandSample, CoverageSample, MapSample, StateSample};

/// A sample type that may cross the link as its bytes.
///
/// # Safety
/// The type is `#[repr(C)]` without padding (its compile-time size check in `interfaces` equals
/// the sum of its fields), so every byte of a value is initialised; and every bit pattern of its
/// size is a valid value (numbers only, enums as `u32`: the `ZeroCopySend` contract of
/// `interfaces`), so any received bytes of the right length may be read as one.
pub unsafe trait WireSample: Copy + 'static {}

// SAFETY: see the trait; each is one of `interfaces`' size-checked samples.
unsafe impl WireSample for StateSample {}
// SAFETY: as above.
unsafe impl WireSample for CommandSample {}
// SAFETY: as above.
unsafe impl WireSample for MapSample {}
// SAFETY: as above.
unsafe impl WireSample for CoverageSample {}

/// The sample's bytes.
pub fn as_bytes<T: WireSample>(value: &T) -> &[u8] {
    // SAFETY: `T: WireSample` has no padding, so all `size_of::<T>()` bytes are initialised; the
    // slice borrows `value`.
    unsafe { std::slice::from_raw_parts((value as *const T).cast::<u8>(), std::mem::size_of::<T>()) }
}

/// Received bytes that are not one sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("payload of {got} bytes, expected {expected}")]
pub struct SizeError {
    pub got: usize,
    pub expected: usize,
}

/// The sample in `bytes`, which must be exactly one `T`.
pub fn from_bytes<T: WireSample>(bytes: &[u8]) -> Result<T, SizeError> {
    if bytes.len() != std::mem::size_of::<T>() {
        return Err(SizeError { got: bytes.len(), expected: std::mem::size_of::<T>() });
    }
    // SAFETY: the length is that of `T`, any bit pattern is a valid `T` (`WireSample`), and the
    // read does not assume alignment.
    Ok(unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) })
}

/// Identifies an envelope (and its layout): "SAR" and version 1.
pub const ENVELOPE_MAGIC: u32 = u32::from_le_bytes(*b"SAR1");
pub const ENVELOPE_LEN: usize = 32;

/// What the link adds to each sample, as the Zenoh attachment (32 bytes, little-endian).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Envelope {
    /// [`crate::keys::Topic::id`] of the key it was published on.
    pub topic: u32,
    /// Per link process and topic, from 1, +1 per publication (a restarted link starts again).
    pub link_sequence: u64,
    /// The vehicle's `CLOCK_MONOTONIC` at publication [ns] (the time base of the samples' own
    /// timestamps).
    pub monotonic_ns: u64,
    /// The vehicle's `CLOCK_REALTIME` at publication [ns since 1970] (a receiver on another
    /// machine, with a synchronised clock, tells the age of the sample by it).
    pub realtime_ns: u64,
}

/// An attachment that is not an envelope.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum EnvelopeError {
    #[error("no attachment")]
    Missing,
    #[error("attachment of {0} bytes, expected {ENVELOPE_LEN}")]
    Length(usize),
    #[error("attachment is not a link envelope (magic {0:#010x})")]
    Magic(u32),
}

impl Envelope {
    pub fn encode(&self) -> [u8; ENVELOPE_LEN] {
        let mut b = [0u8; ENVELOPE_LEN];
        b[0..4].copy_from_slice(&ENVELOPE_MAGIC.to_le_bytes());
        b[4..8].copy_from_slice(&self.topic.to_le_bytes());
        b[8..16].copy_from_slice(&self.link_sequence.to_le_bytes());
        b[16..24].copy_from_slice(&self.monotonic_ns.to_le_bytes());
        b[24..32].copy_from_slice(&self.realtime_ns.to_le_bytes());
        b
    }

    pub fn decode(b: Option<&[u8]>) -> Result<Envelope, EnvelopeError> {
        let b = b.ok_or(EnvelopeError::Missing)?;
        if b.len() != ENVELOPE_LEN {
            return Err(EnvelopeError::Length(b.len()));
        }
        let u32_at = |i: usize| u32::from_le_bytes(b[i..i + 4].try_into().expect("4 bytes"));
        let u64_at = |i: usize| u64::from_le_bytes(b[i..i + 8].try_into().expect("8 bytes"));
        if u32_at(0) != ENVELOPE_MAGIC {
            return Err(EnvelopeError::Magic(u32_at(0)));
        }
        Ok(Envelope { topic: u32_at(4), link_sequence: u64_at(8), monotonic_ns: u64_at(16), realtime_ns: u64_at(24) })
    }
}

/// `CLOCK_REALTIME` now [ns since 1970].
pub fn realtime_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_survives_its_bytes_and_a_wrong_length_is_refused() {
        let s = StateSample { layout_version: 5, valid: 1, sequence: 7, position: [1.0, -2.0, 3.5], ..Default::default() };
        let bytes = as_bytes(&s).to_vec();
        assert_eq!(bytes.len(), 88);
        assert_eq!(from_bytes::<StateSample>(&bytes), Ok(s));
        assert_eq!(from_bytes::<StateSample>(&bytes[..87]), Err(SizeError { got: 87, expected: 88 }));
        let mut long = bytes.clone();
        long.push(0);
        assert_eq!(from_bytes::<StateSample>(&long), Err(SizeError { got: 89, expected: 88 }));
        // Unaligned input reads the same.
        let mut shifted = vec![0u8];
        shifted.extend_from_slice(&bytes);
        assert_eq!(from_bytes::<StateSample>(&shifted[1..]), Ok(s));
    }

    #[test]
    fn envelopes_round_trip_and_others_are_refused() {
        let e = Envelope { topic: 2, link_sequence: 9, monotonic_ns: 123, realtime_ns: 456 };
        assert_eq!(Envelope::decode(Some(&e.encode())), Ok(e));
        assert_eq!(Envelope::decode(None), Err(EnvelopeError::Missing));
        assert_eq!(Envelope::decode(Some(&[0u8; 31])), Err(EnvelopeError::Length(31)));
        assert_eq!(Envelope::decode(Some(&[0u8; 32])), Err(EnvelopeError::Magic(0)));
    }
}
