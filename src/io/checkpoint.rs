//! Checkpoint files: the complete state of a run, written atomically (temporary file, fsync,
//! rename) so that a crash at any instant leaves the previous checkpoint intact, and read back
//! only if it is whole and from this very version of clump.
//!
//! Layout: magic `CLUMPCKP`, format number (u32 LE), length of the program version (u32 LE) and
//! the version, payload length (u64 LE), CRC-32 of the payload (u32 LE), payload (postcard).

use std::io::Write;
use std::path::Path;

use serde::Serialize;
use serde::de::DeserializeOwned;

const MAGIC: &[u8; 8] = b"CLUMPCKP";
const FORMAT: u32 = 15;
const VERSION: &str = env!("CARGO_PKG_VERSION");

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{path}: cannot be read: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: cannot be written: {source}")]
    Write {
        path: String,
        source: std::io::Error,
    },
    #[error("{0}: not a clump checkpoint")]
    NotACheckpoint(String),
    #[error(
        "{path}: written by clump {found} (format {format}); this is clump {VERSION} (format {FORMAT}), which cannot continue it"
    )]
    OtherVersion {
        path: String,
        found: String,
        format: u32,
    },
    #[error("{path}: damaged ({why}); nothing was read from it")]
    Damaged { path: String, why: String },
}

pub fn write<T: Serialize>(path: &Path, value: &T) -> Result<(), CheckpointError> {
    let failed = |source| CheckpointError::Write {
        path: path.display().to_string(),
        source,
    };
    let payload = postcard::to_allocvec(value).map_err(|e| failed(std::io::Error::other(e)))?;
    let bytes = frame(&payload);
    let tmp = path.with_extension("tmp");
    let mut file = std::fs::File::create(&tmp).map_err(failed)?;
    file.write_all(&bytes).map_err(failed)?;
    file.sync_all().map_err(failed)?;
    drop(file);
    std::fs::rename(&tmp, path).map_err(failed)?;
    // The rename is durable only once the directory entry is.
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::File::open(dir)
            .and_then(|d| d.sync_all())
            .map_err(failed)?;
    }
    Ok(())
}

/// A checkpoint file's bytes around an encoded `payload`: the header this version of clump
/// writes and the payload's checksum. Fuzzing frames arbitrary payloads with it, so that the
/// decoder behind the checksum is what is tried.
pub fn frame(payload: &[u8]) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(payload.len() + 64);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT.to_le_bytes());
    bytes.extend_from_slice(&(VERSION.len() as u32).to_le_bytes());
    bytes.extend_from_slice(VERSION.as_bytes());
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
    bytes.extend_from_slice(payload);
    bytes
}

pub fn read<T: DeserializeOwned>(path: &Path) -> Result<T, CheckpointError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| CheckpointError::Read {
        path: name.clone(),
        source,
    })?;
    decode(&bytes, &name)
}

/// Decodes checkpoint bytes; `name` is only for messages.
pub fn decode<T: DeserializeOwned>(bytes: &[u8], name: &str) -> Result<T, CheckpointError> {
    let damaged = |why: &str| CheckpointError::Damaged {
        path: name.to_string(),
        why: why.to_string(),
    };
    let mut rest = bytes;
    let mut take = |n: usize| -> Option<&[u8]> {
        let (head, tail) = rest.split_at_checked(n)?;
        rest = tail;
        Some(head)
    };
    if take(MAGIC.len()) != Some(MAGIC.as_slice()) {
        return Err(CheckpointError::NotACheckpoint(name.to_string()));
    }
    let u32_at = |b: Option<&[u8]>| b.map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")));
    let format = u32_at(take(4)).ok_or_else(|| damaged("truncated header"))?;
    let version_len = u32_at(take(4)).ok_or_else(|| damaged("truncated header"))? as usize;
    let version = take(version_len).ok_or_else(|| damaged("truncated header"))?;
    let version = String::from_utf8_lossy(version).into_owned();
    if format != FORMAT || version != VERSION {
        return Err(CheckpointError::OtherVersion {
            path: name.to_string(),
            found: version,
            format,
        });
    }
    let length = take(8)
        .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
        .ok_or_else(|| damaged("truncated header"))?;
    let crc = u32_at(take(4)).ok_or_else(|| damaged("truncated header"))?;
    if rest.len() as u64 != length {
        return Err(damaged(&format!(
            "payload of {} bytes, header says {length}",
            rest.len()
        )));
    }
    if crc32fast::hash(rest) != crc {
        return Err(damaged("checksum mismatch"));
    }
    postcard::from_bytes(rest).map_err(|e| damaged(&format!("undecodable payload: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_refusals() {
        let dir = std::env::temp_dir().join(format!("clump-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.bin");
        let value = (
            vec![1.5f64, -2.0, f64::NAN.copysign(1.0)],
            "x".to_string(),
            7u64,
        );
        write(&path, &value).unwrap();
        let back: (Vec<f64>, String, u64) = read(&path).unwrap();
        assert_eq!(back.0[..2], value.0[..2]);
        assert_eq!((back.1, back.2), (value.1, value.2));
        let bytes = std::fs::read(&path).unwrap();
        let mut flipped = bytes.clone();
        *flipped.last_mut().unwrap() ^= 1;
        assert!(matches!(
            decode::<(Vec<f64>, String, u64)>(&flipped, "f"),
            Err(CheckpointError::Damaged { .. })
        ));
        assert!(matches!(
            decode::<(Vec<f64>, String, u64)>(&bytes[..bytes.len() - 3], "f"),
            Err(CheckpointError::Damaged { .. })
        ));
        assert!(matches!(
            decode::<u8>(b"hello", "f"),
            Err(CheckpointError::NotACheckpoint(_))
        ));
        let mut other = bytes.clone();
        other[8] = 99;
        assert!(matches!(
            decode::<(Vec<f64>, String, u64)>(&other, "f"),
            Err(CheckpointError::OtherVersion { .. })
        ));
    }
}
