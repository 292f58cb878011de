//! Host input: the seam between a host simulation's datagrams and the engine's host slot.
//!
//! - [`adapter`]: the [`HostAdapter`] trait (decode a datagram; optionally keep a
//!   subscription alive) and [`adapter_for`], the one place a format is registered;
//! - [`listener`]: one UDP listener per `[[host]]` table around its adapter;
//! - [`keepalive`]: an adapter's subscription sent, renewed and cancelled (X-Plane `RREF`);
//! - [`stream`]: one source per listener, the gravity check judged on the stream, refusals
//!   logged.

pub mod adapter;
pub mod keepalive;
pub mod listener;
pub mod stream;

pub use adapter::{adapter_for, Decoded, HostAdapter, Subscription};
pub use listener::HostListener;
