//! GHV flight logs: writes bus payloads to MCAP with schemas Foxglove decodes natively,
//! plus the Foxglove well-known channels for the 3D, Map and Log panels, and the log tools
//! (`ghv log info|export|recover`). No IPC: the recorder process (its bus loop) lives in
//! `ghv-runtime` and calls this crate's writer.
//!
//! Why its own MCAP writer (`mcap_out`) rather than the `foxglove` SDK or the `mcap`
//! crate's writer: the bus payloads already carry a field table, from which this crate
//! derives protobuf schemas and encodings with no generated code; the recorder closes a
//! chunk every simulated second (crash safety), and both libraries keep every chunk's index
//! in memory until the file is finished, so a long flight's recorder grew without bound.
//! The reader side is `scan` (verifying) and, in the tests, the `mcap` crate, PyPI `mcap`,
//! npm `@mcap/core` and Foxglove itself.

pub mod airframe;
pub mod foxglove;
pub mod live;
pub mod logtime;
pub mod mcap_out;
pub mod proto;
pub mod scan;
pub mod tools;
pub mod writer;

pub use writer::{McapRecorder, RecordError, RecorderConfig};
