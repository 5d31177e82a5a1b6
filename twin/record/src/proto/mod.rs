//! Protobuf for the per-step channels: the wire format, the schemas as
//! `FileDescriptorSet`s, and the codecs of the per-step messages.

pub mod codec;
mod descriptor;
mod schemas;
mod wire;

pub use schemas::schema_data;
pub use wire::Encoder;
pub use wire::WireError;
