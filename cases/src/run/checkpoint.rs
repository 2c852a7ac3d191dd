//! The run folder's `checkpoint.bin`: a fixed header, then the bincode 2 payload.
//!
//! ```text
//! offset  size  what
//!      0     8  magic "EKFSICKP"
//!      8     4  format version, u32 little-endian (FORMAT_VERSION)
//!     12     8  scene hash, u64 little-endian (FNV-1a 64 of the resolved scene TOML)
//!     20     …  bincode 2 (config::standard(), serde) of the runner's checkpoint
//! ```
//!
//! `--resume` checks the three in that order before it decodes anything, and a mismatch is one
//! line saying what differs (exit code 2, the folder untouched).

/// First 8 bytes of every checkpoint.
pub const MAGIC: &[u8; 8] = b"EKFSICKP";
/// Bumped whenever the payload changes shape. 2: header added (the stepper part was the list
/// of window attempts to replay); 3: the participants' exported states instead of the replayed
/// window list (restart without replay); 4: the runner's state split into the time loop's and
/// the probe's (`run/runner.rs`, `run/capsule.rs`).
pub const FORMAT_VERSION: u32 = 4;
const HEADER: usize = 20;

pub use crate::scene::{fnv1a64, scene_hash};

/// Header + payload.
pub fn encode(scene_toml: &str, payload: &[u8]) -> Vec<u8> {
    let mut v = Vec::with_capacity(HEADER + payload.len());
    v.extend_from_slice(MAGIC);
    v.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    v.extend_from_slice(&scene_hash(scene_toml).to_le_bytes());
    v.extend_from_slice(payload);
    v
}

/// What is wrong with a checkpoint file.
#[derive(Clone, Debug, PartialEq)]
pub enum HeaderError {
    /// Not a checkpoint at all (too short or no magic number).
    NotACheckpoint,
    /// Another format version.
    Version { found: u32 },
    /// Written for another scene; the payload is given so the caller can name the difference.
    Scene { found: u64, expected: u64 },
}

/// Checks the header against `scene_toml`; returns the payload.
pub fn check<'a>(bytes: &'a [u8], scene_toml: &str) -> Result<&'a [u8], HeaderError> {
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err(HeaderError::NotACheckpoint);
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != FORMAT_VERSION {
        return Err(HeaderError::Version { found: version });
    }
    let found = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    let expected = scene_hash(scene_toml);
    if found != expected {
        return Err(HeaderError::Scene { found, expected });
    }
    Ok(&bytes[HEADER..])
}

/// The payload of a checkpoint whose magic and version are right, whatever its scene.
pub fn payload(bytes: &[u8]) -> Option<&[u8]> {
    (bytes.len() >= HEADER && &bytes[..8] == MAGIC).then(|| &bytes[HEADER..])
}

/// The first line where two scene TOMLs differ, as "`a` here, `b` in the checkpoint".
pub fn first_difference(now: &str, stored: &str) -> String {
    let (a, b): (Vec<&str>, Vec<&str>) = (now.lines().collect(), stored.lines().collect());
    // The section a line is in makes the key unambiguous ("[time] end = …").
    let mut section = String::new();
    for k in 0..a.len().max(b.len()) {
        let (x, y) = (a.get(k).copied(), b.get(k).copied());
        if let Some(l) = x.filter(|l| l.trim_start().starts_with('[')) {
            section = format!("{} ", l.trim());
        }
        if x != y {
            let show = |l: Option<&str>| match l {
                Some(l) => format!("`{section}{}`", l.trim()),
                None => "nothing".to_string(),
            };
            return format!("{} now, {} in the checkpoint", show(x), show(y));
        }
    }
    "the texts are equal but their hashes differ".into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_round_trip_and_each_mismatch() {
        let b = encode("a = 1\n", b"xyz");
        assert_eq!(check(&b, "a = 1\n"), Ok(&b"xyz"[..]));
        assert!(matches!(
            check(&b, "a = 2\n"),
            Err(HeaderError::Scene { .. })
        ));
        let mut v = b.clone();
        v[8] = 1;
        assert_eq!(check(&v, "a = 1\n"), Err(HeaderError::Version { found: 1 }));
        assert_eq!(
            check(b"garbage", "a = 1\n"),
            Err(HeaderError::NotACheckpoint)
        );
        assert_eq!(
            first_difference("[time]\nend = 1\n", "[time]\nend = 2\n"),
            "`[time] end = 1` now, `[time] end = 2` in the checkpoint"
        );
    }
}
