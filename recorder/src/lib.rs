//! GHV flight logs: writes bus payloads to MCAP with schemas Foxglove decodes natively,
//! plus the Foxglove well-known channels for the 3D, Map and Log panels, and the log tools
//! (`ghv log info|export|recover`). No IPC: the recorder process (its bus loop) lives in
//! `ghv-runtime` and calls this crate's writer.
//!
//! Why the `mcap` crate directly rather than the `foxglove` SDK: the bus payloads already
//! carry a field table, from which this crate derives protobuf schemas and encodings with
//! no generated code, and the recorder needs control over chunk flushing (crash safety)
//! and exact per-channel counts; live WebSocket serving is not needed for replay.

pub mod foxglove;
pub mod proto;
pub mod scan;
pub mod tools;
pub mod writer;

pub use writer::{McapRecorder, RecordError, RecorderConfig};
