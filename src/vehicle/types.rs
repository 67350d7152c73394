//! The autopilot's vocabulary: modes, commands, results, setpoints and events.
//!
//! Domain types only; the MAVLink layer translates wire enums to and from these.

use super::Refusal;
use super::geo::GeoPoint;
use crate::control::PlateMode;
use nalgebra::Vector3;

/// A flight mode (PX4's set).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FlightMode {
    /// Sticks fly attitude and collective thrust (as STABILIZED for a multicopter).
    Manual,
    /// Altitude hold with level attitude; sticks fly roll, pitch, climb rate and yaw rate.
    AltCtl,
    /// Position hold; sticks fly velocity, climb rate and yaw rate.
    PosCtl,
    /// Circling a point (PX4's Orbit, reported as a POSCTL sub-mode; DO_ORBIT).
    Orbit,
    /// Sticks fly body rates and collective thrust.
    Acro,
    /// Setpoints from an offboard computer.
    Offboard,
    /// Sticks fly attitude and collective thrust.
    Stabilized,
    /// Automatic modes.
    Auto(AutoMode),
}

/// The automatic sub-modes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AutoMode {
    /// Ready (not selectable; reported before the first mode change only by PX4).
    Ready,
    /// Climb to the takeoff altitude, then hold.
    Takeoff,
    /// Hold a position (also the target of a reposition).
    Loiter,
    /// Fly the uploaded mission.
    Mission,
    /// Return to home and land.
    Rtl,
    /// Land where the vehicle is.
    Land,
}

impl FlightMode {
    /// True for the modes flown from stick input alone.
    pub fn needs_sticks(self) -> bool {
        matches!(
            self,
            FlightMode::Manual | FlightMode::Stabilized | FlightMode::Acro
        )
    }

    /// True for the modes that hold or fly to positions, and so need a position fix (LAND
    /// does not: without one it descends level).
    pub fn needs_position(self) -> bool {
        matches!(
            self,
            FlightMode::PosCtl | FlightMode::Orbit | FlightMode::Offboard | FlightMode::Auto(_)
        ) && self != FlightMode::Auto(AutoMode::Land)
    }

    /// A readable name, as PX4 spells it.
    pub fn name(self) -> &'static str {
        match self {
            FlightMode::Manual => "MANUAL",
            FlightMode::AltCtl => "ALTCTL",
            FlightMode::PosCtl => "POSCTL",
            FlightMode::Orbit => "ORBIT",
            FlightMode::Acro => "ACRO",
            FlightMode::Offboard => "OFFBOARD",
            FlightMode::Stabilized => "STABILIZED",
            FlightMode::Auto(a) => match a {
                AutoMode::Ready => "AUTO.READY",
                AutoMode::Takeoff => "AUTO.TAKEOFF",
                AutoMode::Loiter => "AUTO.LOITER",
                AutoMode::Mission => "AUTO.MISSION",
                AutoMode::Rtl => "AUTO.RTL",
                AutoMode::Land => "AUTO.LAND",
            },
        }
    }
}

/// How a command ended (one answer per command).
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Done, or started.
    Accepted,
    /// Refused in this state; the reason is told to the user.
    Denied(Refusal),
    /// Refused for now; may work a moment later.
    TemporarilyRejected(Refusal),
    /// Tried and failed.
    Failed(Refusal),
    /// Not something this vehicle does.
    Unsupported,
}

/// A position given in a command: each coordinate may be left as it is.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TargetPoint {
    /// Latitude, degrees (None = keep).
    pub lat_deg: Option<f64>,
    /// Longitude, degrees (None = keep).
    pub lon_deg: Option<f64>,
    /// Altitude AMSL, m (None = keep).
    pub alt_amsl_m: Option<f64>,
}

/// A command to the autopilot.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// Arm the motors (`force` skips the checks).
    Arm {
        /// Skip the pre-arm checks.
        force: bool,
    },
    /// Disarm the motors (`force` also in the air).
    Disarm {
        /// Disarm even in the air.
        force: bool,
    },
    /// Take off to an altitude (AMSL, None = MIS_TAKEOFF_ALT above home) with a heading.
    Takeoff {
        /// Target altitude AMSL, m.
        alt_amsl_m: Option<f64>,
        /// Heading, rad (None = keep).
        yaw_rad: Option<f64>,
    },
    /// Land where the vehicle is.
    Land {
        /// Heading, rad (None = keep).
        yaw_rad: Option<f64>,
    },
    /// Return to home and land.
    ReturnToLaunch,
    /// Change the flight mode.
    SetMode(FlightMode),
    /// Fly to a point and hold there.
    Reposition {
        /// Where to go.
        target: TargetPoint,
        /// Ground speed, m/s (None = the cruise speed).
        speed_mps: Option<f64>,
        /// Heading, rad (None = keep).
        yaw_rad: Option<f64>,
    },
    /// Change the horizontal cruise speed (None = back to MPC_XY_CRUISE).
    ChangeSpeed {
        /// Ground speed, m/s.
        speed_mps: Option<f64>,
    },
    /// Move home to the current position or to a given point.
    SetHome {
        /// Use the current position (otherwise `point`).
        use_current: bool,
        /// The new home when not using the current position.
        point: GeoPoint,
    },
    /// Move the plates or change their mode.
    SetPlates {
        /// EP1 setpoint, m (None = keep).
        ep1_m: Option<f64>,
        /// EP2 setpoint, m (None = keep).
        ep2_m: Option<f64>,
        /// Plate mode (None = keep).
        mode: Option<PlateMode>,
    },
    /// Break (or mend) a motor, the GPS or a plate (MAV_CMD_INJECT_FAILURE).
    InjectFailure {
        /// What breaks.
        unit: super::FailureUnit,
        /// How.
        kind: super::FailureKind,
    },
    /// Fly the mission (AUTO.MISSION), arming first if needed (PX4's MISSION_START).
    StartMission {
        /// Item to start at (None = the current item).
        first: Option<u16>,
    },
    /// Start again as a reboot would (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN): see
    /// [`super::Autopilot::command`].
    Reboot,
    /// Start or cancel a sensor calibration (MAV_CMD_PREFLIGHT_CALIBRATION).
    Calibrate(super::CalibrationRequest),
    /// Circle a point (MAV_CMD_DO_ORBIT): each None keeps the current orbit's value, or the
    /// default (see [`super::navigator::orbit::Orbit::new`]).
    Orbit {
        /// Radius, m: positive clockwise, negative counter-clockwise.
        radius_m: Option<f64>,
        /// Tangential speed, m/s.
        speed_mps: Option<f64>,
        /// Yaw behaviour (None = unchanged, or MC_ORBIT_YAW_MOD).
        yaw: Option<super::navigator::orbit::OrbitYaw>,
        /// The centre (unset latitude or longitude = here) and altitude (unset = as now).
        center: TargetPoint,
    },
    /// Face a point in the AUTO modes (DO_SET_ROI_LOCATION), or stop facing it (None:
    /// DO_SET_ROI_NONE).
    SetRoi(Option<GeoPoint>),
    /// Fly the mission's landing, from its DO_LAND_START item on (MAV_CMD_DO_LAND_START).
    LandStart,
    /// Spin one motor on the ground, disarmed (DO_MOTOR_TEST, ACTUATOR_TEST); a `fraction`
    /// of None stops every motor test.
    MotorTest {
        /// The motor, 0-based.
        motor: usize,
        /// Thrust as a fraction of SV_THR_MAX, 0…1 (None = stop).
        fraction: Option<f64>,
        /// How long, s (at most 3 s, as PX4).
        duration_s: f64,
    },
    /// Make a mission item the current one.
    SetMissionCurrent {
        /// The item's index.
        seq: u16,
        /// Also forget how often each DO_JUMP has been taken.
        reset_jumps: bool,
    },
}

/// The frame of an offboard local setpoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OffboardFrame {
    /// Local NED around home.
    LocalNed,
    /// Velocities and accelerations in the NED axes turned by the current heading
    /// (forward, right, down); positions relative to the current position.
    BodyNed,
}

/// A setpoint streamed by an offboard computer. Each part may be absent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OffboardSetpoint {
    /// Position, velocity and acceleration targets.
    Local {
        /// Frame of the vectors.
        frame: OffboardFrame,
        /// Position, m (per axis: None = not given).
        pos: [Option<f64>; 3],
        /// Velocity, m/s.
        vel: [Option<f64>; 3],
        /// Acceleration, m/s².
        acc: [Option<f64>; 3],
        /// Heading, rad.
        yaw_rad: Option<f64>,
        /// Yaw rate, rad/s.
        yaw_rate_radps: Option<f64>,
    },
    /// An attitude with a collective thrust (0…1 of the motor range).
    Attitude {
        /// Roll, pitch, yaw, rad.
        euler_rad: Vector3<f64>,
        /// Normalised collective thrust, 0…1.
        thrust: f64,
    },
    /// Body rates with a collective thrust.
    Rates {
        /// Roll, pitch, yaw rates, rad/s.
        rates_radps: Vector3<f64>,
        /// Normalised collective thrust, 0…1.
        thrust: f64,
    },
}

/// Virtual-joystick input (MANUAL_CONTROL), each axis normalised.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sticks {
    /// Pitch stick, −1 (back) … 1 (forward).
    pub pitch: f64,
    /// Roll stick, −1 (left) … 1 (right).
    pub roll: f64,
    /// Throttle, 0 … 1 (0.5 = hold altitude in the altitude modes).
    pub throttle: f64,
    /// Yaw stick, −1 … 1.
    pub yaw: f64,
}

/// How grave a status message is (as MAV_SEVERITY).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    /// The system is unusable.
    Emergency,
    /// A failure that needs action now.
    Critical,
    /// Something failed.
    Error,
    /// Something may go wrong.
    Warning,
    /// A normal but significant event.
    Notice,
    /// Information.
    Info,
}

/// Something the autopilot tells its users.
#[derive(Clone, Debug, PartialEq)]
pub struct StatusEvent {
    /// Severity.
    pub severity: Severity,
    /// The text.
    pub text: String,
}

/// A mission's state as clients see it (as MISSION_STATE).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MissionState {
    /// No mission stored.
    NoMission,
    /// Stored, not flown yet.
    NotStarted,
    /// Being flown (AUTO.MISSION).
    Active,
    /// Started, but the vehicle is in another mode.
    Paused,
    /// Finished.
    Complete,
}

/// What the vehicle is doing with respect to the ground (as MAV_LANDED_STATE).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LandedState {
    /// On the ground.
    OnGround,
    /// Taking off.
    Takeoff,
    /// Flying.
    InAir,
    /// Landing.
    Landing,
}
