//! The svquad dialect (common.xml plus the plate messages), generated at build time by the
//! `svquad-dialect` crate. Everything MAVLink in this crate goes through this module.

pub use svquad_dialect::*;
