//! The navigator: what the vehicle flies toward in the automatic modes (takeoff, hold, goto,
//! return, land) and the mission executor ([`mission`]).
pub mod mission;
