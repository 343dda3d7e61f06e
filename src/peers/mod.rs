//! The peer codes: the scene a peer runs ([`scene`]), its data file
//! ([`datafile`]), the export ([`mod@export`]; of a native checkpoint:
//! [`continuation`]), running a peer and reading its
//! curve back ([`run`]), the agreement metrics ([`compare`]) and the
//! validation pipeline with the peer policy ([`mod@validate`]).
//!
//! | peer | binary | bond law it can run |
//! |---|---|---|
//! | `lammps` | LAMMPS 22Jul2025 wheel in the project venv (`target/peers/venv/bin/lmp`) | `bpm/rotational` (native `bpm`; `pfc` compared, not matched) |
//! | `lammps-debian` | Debian's LAMMPS 7Jan2022 (`/usr/bin/lmp`) | harmonic central springs (native `central`) |
//! | `liggghts` | Debian's LIGGGHTS-PUBLIC 3.8.0 (`/usr/bin/liggghts`) | harmonic central springs (native `central`) |

pub mod compare;
pub mod continuation;
pub mod datafile;
pub mod export;
pub mod run;
pub mod scene;
pub mod validate;

use crate::experiment::params::BondLawKind;
use serde::{Deserialize, Serialize};

pub use continuation::{Continuation, export_checkpoint};
pub use export::{export, export_compression};
pub use run::{PeerRun, find_executable, run_peer};
pub use scene::PeerScene;
pub use validate::{PeerProgress, Validation, peer_params, validate};

/// A peer code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Peer {
    /// LAMMPS with the BPM package (PyPI wheel in the project venv).
    Lammps,
    /// Debian's LAMMPS (no BPM package: central springs).
    LammpsDebian,
    /// Debian's LIGGGHTS (central springs).
    Liggghts,
}

impl Peer {
    /// The name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Peer::Lammps => "lammps",
            Peer::LammpsDebian => "lammps-debian",
            Peer::Liggghts => "liggghts",
        }
    }

    /// The native bond law that runs the same physics as this peer.
    pub fn matching_law(self) -> BondLawKind {
        match self {
            Peer::Lammps => BondLawKind::Bpm,
            Peer::LammpsDebian | Peer::Liggghts => BondLawKind::Central,
        }
    }

    /// Default final strain of a run beside this peer: past sigma_c for the
    /// bonded model (N = 2048 at (0.3, 0.13) peaks at 0.13), 0.1 for the
    /// central-spring mechanism.
    pub fn default_strain(self) -> f64 {
        match self {
            Peer::Lammps => 0.2,
            Peer::LammpsDebian | Peer::Liggghts => 0.1,
        }
    }

    /// Whether the peer can run a scene made for `law`.
    pub fn supports(self, law: BondLawKind) -> bool {
        match self {
            // the pfc scene is exported with the bpm mapping (compared, not matched)
            Peer::Lammps => matches!(law, BondLawKind::Bpm | BondLawKind::Pfc),
            Peer::LammpsDebian | Peer::Liggghts => law == BondLawKind::Central,
        }
    }
}
