//! The run's archive, without the viewer: the MCAP writer ([`McapSink`], protobuf messages
//! whose schemas travel in the file), the bounded, damage-tolerant reader ([`mcap_read`],
//! [`archive::stream`]), the run's steps read back as its records ([`steps`]), the typed
//! outcome ([`outcome`]), the run's summary JSON ([`summary`]), `inspect`, `recover` and
//! `resume`.  Depends on the core, scene and
//! run crates and on the MCAP and protobuf crates only: a program that reads or continues
//! runs builds no Rerun, Arrow, Parquet or plotting.

#![deny(missing_docs)]

pub mod archive;
mod inspect;
pub mod mcap_read;
mod mcap_sink;
pub mod outcome;
pub mod proto;
pub mod recover;
pub mod replace;
pub mod resume;
pub mod runs;
pub mod steps;
pub mod style;
pub mod summary;
pub mod topics;
pub mod wall_checkpoint;

pub use mcap_sink::McapSink;
