//! Offboard and stick input: SET_POSITION_TARGET_*, SET_ATTITUDE_TARGET and MANUAL_CONTROL
//! become the autopilot's setpoints, with the type masks MAVSDK and PX4 use.

use super::dialect::{
    AttitudeTargetTypemask, MANUAL_CONTROL_DATA, MavFrame, PositionTargetTypemask,
    SET_ATTITUDE_TARGET_DATA, SET_POSITION_TARGET_GLOBAL_INT_DATA,
    SET_POSITION_TARGET_LOCAL_NED_DATA,
};
use super::frames::GlobalAlt;
use super::units::{self, from_deg_e7};
use crate::vehicle::{Autopilot, OffboardFrame, OffboardSetpoint, Sticks, geo::GeoPoint};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

type Mask = PositionTargetTypemask;

use crate::control::YAW_RATE_LIMIT_RADPS;
use crate::vehicle::SetpointError;

/// Why an offboard setpoint was dropped (it changes nothing).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum OffboardError {
    /// A coordinate frame the message cannot be given in.
    #[error("frame {0:?} is not supported")]
    Frame(MavFrame),
    /// A finite yaw rate beyond [`YAW_RATE_LIMIT_RADPS`], rad/s.
    #[error("yaw rate {0} rad/s is beyond ±{YAW_RATE_LIMIT_RADPS} rad/s")]
    YawRate(f64),
    /// A global position that is no place on Earth.
    #[error("global setpoint is not a valid position")]
    InvalidPosition,
    /// A collective thrust outside 0 … 1.
    #[error("thrust {0} is outside 0 … 1")]
    Thrust(f64),
    /// An attitude quaternion far from unit length.
    #[error("attitude quaternion is not a unit quaternion")]
    NotAUnitQuaternion,
    /// Refused by the autopilot.
    #[error(transparent)]
    Autopilot(#[from] SetpointError),
}

fn axis(mask: Mask, ignore: Mask, v: f32) -> Option<f64> {
    (!mask.contains(ignore)).then_some(f64::from(v))
}

struct Parts {
    pos: [Option<f64>; 3],
    vel: [Option<f64>; 3],
    acc: [Option<f64>; 3],
    yaw: Option<f64>,
    yaw_rate: Option<f64>,
}

impl Parts {
    /// Refuses a finite yaw rate beyond [`YAW_RATE_LIMIT_RADPS`].
    fn check_yaw_rate(&self) -> Result<(), OffboardError> {
        match self.yaw_rate {
            Some(r) if r.is_finite() && r.abs() > YAW_RATE_LIMIT_RADPS => {
                Err(OffboardError::YawRate(r))
            }
            _ => Ok(()),
        }
    }
}

fn parts(mask: Mask, p: [f32; 3], v: [f32; 3], a: [f32; 3], yaw: f32, yaw_rate: f32) -> Parts {
    Parts {
        pos: [
            axis(mask, Mask::POSITION_TARGET_TYPEMASK_X_IGNORE, p[0]),
            axis(mask, Mask::POSITION_TARGET_TYPEMASK_Y_IGNORE, p[1]),
            axis(mask, Mask::POSITION_TARGET_TYPEMASK_Z_IGNORE, p[2]),
        ],
        vel: [
            axis(mask, Mask::POSITION_TARGET_TYPEMASK_VX_IGNORE, v[0]),
            axis(mask, Mask::POSITION_TARGET_TYPEMASK_VY_IGNORE, v[1]),
            axis(mask, Mask::POSITION_TARGET_TYPEMASK_VZ_IGNORE, v[2]),
        ],
        acc: [
            axis(mask, Mask::POSITION_TARGET_TYPEMASK_AX_IGNORE, a[0]),
            axis(mask, Mask::POSITION_TARGET_TYPEMASK_AY_IGNORE, a[1]),
            axis(mask, Mask::POSITION_TARGET_TYPEMASK_AZ_IGNORE, a[2]),
        ],
        yaw: axis(mask, Mask::POSITION_TARGET_TYPEMASK_YAW_IGNORE, yaw),
        yaw_rate: axis(
            mask,
            Mask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE,
            yaw_rate,
        ),
    }
}

/// SET_POSITION_TARGET_LOCAL_NED (frames LOCAL_NED, LOCAL_OFFSET_NED, BODY_NED, BODY_OFFSET_NED).
pub fn local_ned(
    ap: &mut Autopilot,
    m: &SET_POSITION_TARGET_LOCAL_NED_DATA,
) -> Result<(), OffboardError> {
    let frame = match m.coordinate_frame {
        MavFrame::MAV_FRAME_LOCAL_NED => OffboardFrame::LocalNed,
        MavFrame::MAV_FRAME_BODY_NED
        | MavFrame::MAV_FRAME_BODY_OFFSET_NED
        | MavFrame::MAV_FRAME_LOCAL_OFFSET_NED
        | MavFrame::MAV_FRAME_BODY_FRD => OffboardFrame::BodyNed,
        other => return Err(OffboardError::Frame(other)),
    };
    let p = parts(
        m.type_mask,
        [m.x, m.y, m.z],
        [m.vx, m.vy, m.vz],
        [m.afx, m.afy, m.afz],
        m.yaw,
        m.yaw_rate,
    );
    p.check_yaw_rate()?;
    ap.offboard_setpoint(OffboardSetpoint::Local {
        frame,
        pos: p.pos,
        vel: p.vel,
        acc: p.acc,
        yaw_rad: p.yaw,
        yaw_rate_radps: p.yaw_rate,
    })
    .map_err(OffboardError::from)
}

/// SET_POSITION_TARGET_GLOBAL_INT: the position is turned into the local frame.
pub fn global_int(
    ap: &mut Autopilot,
    m: &SET_POSITION_TARGET_GLOBAL_INT_DATA,
) -> Result<(), OffboardError> {
    // The ground is flat at home's height here, so above the terrain is above home.
    let reference = match super::frames::global_alt(m.coordinate_frame) {
        Some(GlobalAlt::MeanSeaLevel) => GlobalAlt::MeanSeaLevel,
        Some(GlobalAlt::Home | GlobalAlt::Ground) => GlobalAlt::Home,
        None => return Err(OffboardError::Frame(m.coordinate_frame)),
    };
    let mut p = parts(
        m.type_mask,
        [0.0, 0.0, m.alt],
        [m.vx, m.vy, m.vz],
        [m.afx, m.afy, m.afz],
        m.yaw,
        m.yaw_rate,
    );
    p.check_yaw_rate()?;
    let horizontal = !m
        .type_mask
        .contains(Mask::POSITION_TARGET_TYPEMASK_X_IGNORE)
        && !m
            .type_mask
            .contains(Mask::POSITION_TARGET_TYPEMASK_Y_IGNORE);
    let alt_amsl = p.pos[2].map(|a| units::amsl(ap, reference, a));
    let here = ap.position_geo();
    let point = GeoPoint {
        lat_deg: if horizontal {
            from_deg_e7(m.lat_int)
        } else {
            here.lat_deg
        },
        lon_deg: if horizontal {
            from_deg_e7(m.lon_int)
        } else {
            here.lon_deg
        },
        alt_amsl_m: alt_amsl.unwrap_or(here.alt_amsl_m),
    };
    if !point.is_valid() {
        return Err(OffboardError::InvalidPosition);
    }
    let ned = ap.local_frame().to_ned(&point);
    if horizontal {
        p.pos[0] = Some(ned.x);
        p.pos[1] = Some(ned.y);
    } else {
        p.pos[0] = None;
        p.pos[1] = None;
    }
    if alt_amsl.is_some() {
        p.pos[2] = Some(ned.z);
    }
    ap.offboard_setpoint(OffboardSetpoint::Local {
        frame: OffboardFrame::LocalNed,
        pos: p.pos,
        vel: p.vel,
        acc: p.acc,
        yaw_rad: p.yaw,
        yaw_rate_radps: p.yaw_rate,
    })
    .map_err(OffboardError::from)
}

/// SET_ATTITUDE_TARGET: an attitude (quaternion) or body rates, with a collective thrust.
pub fn attitude(ap: &mut Autopilot, m: &SET_ATTITUDE_TARGET_DATA) -> Result<(), OffboardError> {
    let mask = m.type_mask;
    let thrust = if mask.contains(AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE)
    {
        hover_fraction(ap)
    } else {
        f64::from(m.thrust)
    };
    if !thrust.is_finite() || !(-0.01..=1.01).contains(&thrust) {
        return Err(OffboardError::Thrust(thrust));
    }
    let setpoint =
        if mask.contains(AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE) {
            let rate = |ignore: AttitudeTargetTypemask, v: f32| {
                if mask.contains(ignore) {
                    0.0
                } else {
                    f64::from(v)
                }
            };
            OffboardSetpoint::Rates {
                rates_radps: Vector3::new(
                    rate(
                        AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE,
                        m.body_roll_rate,
                    ),
                    rate(
                        AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE,
                        m.body_pitch_rate,
                    ),
                    rate(
                        AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE,
                        m.body_yaw_rate,
                    ),
                ),
                thrust,
            }
        } else {
            let q = Quaternion::new(
                f64::from(m.q[0]),
                f64::from(m.q[1]),
                f64::from(m.q[2]),
                f64::from(m.q[3]),
            );
            let n = q.norm();
            if !n.is_finite() || !(0.9..=1.1).contains(&n) {
                return Err(OffboardError::NotAUnitQuaternion);
            }
            let (roll, pitch, yaw) = UnitQuaternion::from_quaternion(q).euler_angles();
            OffboardSetpoint::Attitude {
                euler_rad: Vector3::new(roll, pitch, yaw),
                thrust,
            }
        };
    Ok(ap.offboard_setpoint(setpoint)?)
}

/// Normalised collective thrust that hovers.
fn hover_fraction(ap: &Autopilot) -> f64 {
    ap.flight().plant.airframe().hover_thrust_n() / ap.params().thrust_max.max(1e-6)
}

/// MANUAL_CONTROL: x pitch, y roll, r yaw in −1000…1000; z throttle in 0…1000.
pub fn manual_control(ap: &mut Autopilot, m: &MANUAL_CONTROL_DATA) {
    let n = |v: i16| (f64::from(v) / 1000.0).clamp(-1.0, 1.0);
    ap.manual_control(Sticks {
        pitch: n(m.x),
        roll: n(m.y),
        throttle: n(m.z).clamp(0.0, 1.0),
        yaw: n(m.r),
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ParamSet;
    use crate::vehicle::geo::DEFAULT_HOME;

    fn yaw_rate_setpoint(yaw_rate: f32) -> SET_POSITION_TARGET_LOCAL_NED_DATA {
        SET_POSITION_TARGET_LOCAL_NED_DATA {
            coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
            type_mask: Mask::POSITION_TARGET_TYPEMASK_VX_IGNORE
                | Mask::POSITION_TARGET_TYPEMASK_VY_IGNORE
                | Mask::POSITION_TARGET_TYPEMASK_VZ_IGNORE
                | Mask::POSITION_TARGET_TYPEMASK_AX_IGNORE
                | Mask::POSITION_TARGET_TYPEMASK_AY_IGNORE
                | Mask::POSITION_TARGET_TYPEMASK_AZ_IGNORE
                | Mask::POSITION_TARGET_TYPEMASK_YAW_IGNORE,
            z: -5.0,
            yaw_rate,
            ..Default::default()
        }
    }

    #[test]
    fn an_absurd_yaw_rate_is_refused_and_a_fast_one_taken() {
        let mut ap = Autopilot::new(ParamSet::default(), DEFAULT_HOME, 0.0);
        for bad in [1e30, -1e30, 50.5, f32::MAX] {
            let e = local_ned(&mut ap, &yaw_rate_setpoint(bad)).unwrap_err();
            assert!(matches!(e, OffboardError::YawRate(_)), "{bad}: {e}");
            let global = SET_POSITION_TARGET_GLOBAL_INT_DATA {
                coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                type_mask: yaw_rate_setpoint(bad).type_mask,
                lat_int: units::deg_e7(DEFAULT_HOME.lat_deg),
                lon_int: units::deg_e7(DEFAULT_HOME.lon_deg),
                alt: 5.0,
                yaw_rate: bad,
                ..Default::default()
            };
            assert!(matches!(
                global_int(&mut ap, &global),
                Err(OffboardError::YawRate(_))
            ));
        }
        for good in [0.0, 3.0, -49.0, 50.0] {
            local_ned(&mut ap, &yaw_rate_setpoint(good)).unwrap();
        }
        // Non-finite rates are still refused, as before, by the autopilot.
        for bad in [f32::NAN, f32::INFINITY] {
            let e = local_ned(&mut ap, &yaw_rate_setpoint(bad)).unwrap_err();
            assert!(e.to_string().contains("non-finite"), "{bad}: {e}");
        }
    }
}
