//! acts-recording: everything needed to decode a session recording (`DIR/session.mcap`),
//! and nothing that writes one or serves a live view (that is the monitor, with the Foxglove
//! SDK). Depends on `mcap` only, so a real-time process (the haptic replay driver) can read a
//! recording without linking the SDK.
//!
//! - [`codec`]: the samples as CDR messages (plain CDR, little endian) with ros2msg schemas.
//! - [`schema`]: the file's layout (topics, attachment, metadata), version [`FORMAT`].
//! - [`reader`]: [`read`] every sample in file order, or only the [`head`] (metadata and
//!   attachments).
//! - [`tally`]: messages per channel, the report's `recording` object.
//!
//! Values and units are those of `acts_shm_types` (SI, quaternions `[w, x, y, z]`).

pub mod codec;
pub mod reader;
pub mod schema;
pub mod tally;

pub use reader::{Contents, Item, ReadError, head, read};
pub use schema::{CONFIG_ATTACHMENT, FILE_NAME, FORMAT, META_END, META_SESSION, topic};
pub use tally::{ChannelTally, Stamp, Tally, summary_json};
