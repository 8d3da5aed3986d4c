//! Restart files: a whole simulation (particles with orientations, settings, time step, energy
//! ledger, contact states, walls with their pose and servos, neighbour-list state) saved in a
//! compact binary form and loaded back, so that running 2N steps equals running N, saving,
//! loading and running N, bit for bit.
//!
//! Layout: the 8-byte magic `DEMRST\0\0`, the format version (u32, little endian), the payload
//! length (u64), its CRC-32 (u32), then the payload: the saved type's declared name
//! ([`FormatName`], e.g. `simulation<2d, contact<2d, linear>>`) and the state, in postcard's
//! encoding. A file of another version, a truncated or altered file, or one holding another
//! type is refused with [`RestartError`] before anything is built; decoding allocates in
//! proportion to the file, never more.
//!
//! Version history: 2 named the type by the compiler's `type_name` (which changes with module
//! paths); 3 by the declared [`FormatName`]; 4 keeps the contact tables' last relative
//! velocities (for dashpots at second order). A file of another version is refused with
//! [`RestartError::Version`], which says which.

use dem_core::{Dim, ForceStage, FormatName, Simulation};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::Path;

/// Format version written, and the only one read.
pub const FORMAT_VERSION: u32 = 4;
const MAGIC: &[u8; 8] = b"DEMRST\0\0";
const HEADER: usize = 8 + 4 + 8 + 4;

/// Why a restart file was refused.
#[derive(Debug, thiserror::Error)]
pub enum RestartError {
    /// The bytes do not start with the restart magic.
    #[error("not a dem restart file (bad magic)")]
    NotARestartFile,
    /// Another format version.
    #[error(
        "restart file of format version {found}; this build reads version {expected} only: load it \
         with the release that wrote it"
    )]
    Version {
        /// Version in the file.
        found: u32,
        /// Version read by this build.
        expected: u32,
    },
    /// Fewer bytes than the header announces.
    #[error("restart file truncated: {found} bytes, {expected} expected")]
    Truncated {
        /// Bytes expected.
        expected: u64,
        /// Bytes present.
        found: u64,
    },
    /// The payload does not match its checksum.
    #[error("restart file corrupt: checksum {found:08x}, header says {expected:08x}")]
    Checksum {
        /// CRC-32 in the header.
        expected: u32,
        /// CRC-32 of the payload.
        found: u32,
    },
    /// The file holds another kind of state.
    #[error("restart file holds `{found}`, not `{expected}`")]
    WrongType {
        /// Type saved.
        found: String,
        /// Type asked for.
        expected: String,
    },
    /// The payload could not be decoded or encoded, or decodes to an inconsistent state.
    #[error("restart payload invalid: {0}")]
    Invalid(String),
    /// Reading or writing the file failed.
    #[error("restart file i/o: {0}")]
    Io(#[from] std::io::Error),
}

/// Encodes any serializable state as a restart file.
pub fn save<T: Serialize + FormatName>(state: &T) -> Result<Vec<u8>, RestartError> {
    let invalid = |e: postcard::Error| RestartError::Invalid(e.to_string());
    let mut body = postcard::to_allocvec(&T::format_name()).map_err(invalid)?;
    body.extend_from_slice(&postcard::to_allocvec(state).map_err(invalid)?);
    let mut out = Vec::with_capacity(HEADER + body.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&body).to_le_bytes());
    out.extend_from_slice(&body);
    Ok(out)
}

/// Decodes a restart file made by [`save`] for the same type.
pub fn load<T: DeserializeOwned + FormatName>(bytes: &[u8]) -> Result<T, RestartError> {
    if bytes.len() < 8 || &bytes[..8] != MAGIC {
        return Err(RestartError::NotARestartFile);
    }
    if bytes.len() < HEADER {
        return Err(RestartError::Truncated {
            expected: HEADER as u64,
            found: bytes.len() as u64,
        });
    }
    let word = |a: usize| u32::from_le_bytes(bytes[a..a + 4].try_into().expect("4 bytes"));
    let version = word(8);
    if version != FORMAT_VERSION {
        return Err(RestartError::Version {
            found: version,
            expected: FORMAT_VERSION,
        });
    }
    let length = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    let body = &bytes[HEADER..];
    if body.len() as u64 != length {
        return Err(RestartError::Truncated {
            expected: HEADER as u64 + length,
            found: bytes.len() as u64,
        });
    }
    let (expected, found) = (word(20), crc32fast::hash(body));
    if expected != found {
        return Err(RestartError::Checksum { expected, found });
    }
    let invalid = |e: postcard::Error| RestartError::Invalid(e.to_string());
    let (kind, state): (String, &[u8]) = postcard::take_from_bytes(body).map_err(invalid)?;
    let wanted = T::format_name();
    if kind != wanted {
        return Err(RestartError::WrongType {
            found: kind,
            expected: wanted,
        });
    }
    postcard::from_bytes(state).map_err(invalid)
}

/// Saves a simulation to `path`.
pub fn save_simulation<D: Dim, S: ForceStage<D> + Serialize + FormatName>(
    sim: &Simulation<D, S>,
    path: &Path,
) -> Result<(), RestartError> {
    std::fs::write(path, save(sim)?)?;
    Ok(())
}

/// Loads a simulation from restart bytes and checks that its world is consistent.
pub fn load_simulation<D: Dim, S: ForceStage<D> + DeserializeOwned + FormatName>(
    bytes: &[u8],
) -> Result<Simulation<D, S>, RestartError> {
    let sim: Simulation<D, S> = load(bytes)?;
    let invalid = |e: dem_core::InputError| RestartError::Invalid(e.to_string());
    sim.world.check_consistency().map_err(invalid)?;
    sim.stages.check_consistency(sim.world.particles()).map_err(invalid)?;
    Ok(sim)
}

/// Loads a simulation from a file saved by [`save_simulation`].
pub fn load_simulation_file<D: Dim, S: ForceStage<D> + DeserializeOwned + FormatName>(
    path: &Path,
) -> Result<Simulation<D, S>, RestartError> {
    load_simulation(&std::fs::read(path)?)
}
