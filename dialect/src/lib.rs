//! Rust bindings of the svquad MAVLink dialect, generated at build time.
//!
//! `svquad.xml` (at the workspace root) includes `common.xml` and adds the extension-plate
//! vocabulary: the enums [`PlateMode`] and [`PlateStatusFlags`], the messages `PLATE_STATUS`
//! (id 53100, [`PLATE_STATUS_DATA`]) and `PLATE_SETPOINT` (id 53101, [`PLATE_SETPOINT_DATA`]),
//! and the command `MAV_CMD_DO_SET_PLATES` (46100, a [`MavCmd`] variant). [`MavMessage`] holds
//! every common message and ours.
//!
//! Apart from this file, the crate is generated code: `build.rs` runs mavlink-bindgen on the XML
//! and the single `include!` below pulls the output in; the bindings are never edited by hand,
//! and the lint allowances are crate-wide. It is a crate of its own because the generated common dialect is large and
//! slow to compile, and rarely changes.
//!
//! The framing layer is re-exported as [`mavlink_core`] (`write_v2_msg`, `MavlinkReader`,
//! `MAVLinkV2MessageRaw`, `MavHeader`, and with the `signing` feature `SigningConfig` /
//! `SigningData`), so users need no direct dependency on it and cannot pick a mismatched version.
//! Note that [`MavFrame`] here is the generated `MAV_FRAME` enum; mavlink-core's frame struct is
//! `mavlink_core::MavFrame`.
//!
//! Generated-code conventions worth knowing: enum fields are Rust enums and decoding fails with
//! `ParserError::InvalidEnum` on an unknown value (which is why `PLATE_SETPOINT.mode`, where 255
//! means "keep", is a plain `u8`); bitmask fields are `bitflags` types that keep unknown bits;
//! MAVLink 2 extension fields are present (bindgen's `mav2-message-extensions`).

// The generated code carries `cfg(feature = "serde" | "arbitrary" | "ts-rs")` attributes for
// features this crate deliberately does not offer (each would pull in more dependencies), and it
// is not written to clippy's taste.
#![allow(unexpected_cfgs)]
#![allow(clippy::all)]
#![allow(missing_docs)]
#![allow(
    rustdoc::bare_urls,
    rustdoc::broken_intra_doc_links,
    rustdoc::invalid_html_tags
)]

include!(concat!(env!("OUT_DIR"), "/mod.rs"));

pub use mavlink_core;
/// `FromPrimitive`/`ToPrimitive`, to turn a raw wire value into a generated enum
/// (`PlateMode::from_u8(sp.mode)`) and back.
pub use num_traits;
pub use svquad::*;
