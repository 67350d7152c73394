//! A mission's vocabulary: its items in domain terms, the validated plan, rally points.
//!
//! Plain data and the checks that make a list of items a mission; depends on nothing but the
//! plate modes.

use crate::control::PlateMode;

/// Most items a plan (mission, fence or rally) may hold.
pub const MAX_ITEMS: usize = 1000;

/// What an item's altitude is measured from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AltRef {
    /// Above mean sea level.
    Amsl,
    /// Above home.
    Home,
}

/// Where a mission item is, in the frame it was given in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ItemPosition {
    /// Latitude and longitude with an altitude.
    Global {
        /// Latitude and longitude, degrees (None: where the vehicle is when the item starts).
        lat_lon_deg: Option<(f64, f64)>,
        /// Altitude, m (None: the altitude the vehicle has when the item starts).
        alt_m: Option<f64>,
        /// What the altitude is measured from.
        alt_ref: AltRef,
    },
    /// Metres north, east and down of the local origin (where the vehicle booted).
    Local {
        /// North, m.
        north_m: f64,
        /// East, m.
        east_m: f64,
        /// Down, m (None: keep the altitude).
        down_m: Option<f64>,
    },
}

impl ItemPosition {
    /// True when the item names a horizontal position (rather than "where the vehicle is").
    pub fn has_horizontal(&self) -> bool {
        match self {
            ItemPosition::Global { lat_lon_deg, .. } => lat_lon_deg.is_some(),
            ItemPosition::Local { .. } => true,
        }
    }
}

/// How DO_CHANGE_SPEED changes the cruise speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SpeedChange {
    /// Cruise at this ground speed, m/s.
    To(f64),
    /// Back to the default cruise speed.
    Default,
    /// Leave the speed as it is.
    Keep,
}

/// One mission item.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MissionItem {
    /// Fly to a point, then hold there for `hold_s`.
    Waypoint {
        /// Where.
        at: ItemPosition,
        /// Time to hold once there, s.
        hold_s: f64,
        /// Horizontal acceptance radius, m (None: NAV_ACC_RAD).
        accept_radius_m: Option<f64>,
        /// Heading, rad (None: keep).
        yaw_rad: Option<f64>,
    },
    /// Climb to an altitude where the vehicle is (from the ground, or in the air).
    Takeoff {
        /// The altitude (its horizontal position is not flown to; None alt: MIS_TAKEOFF_ALT).
        at: ItemPosition,
        /// Heading, rad (None: keep).
        yaw_rad: Option<f64>,
    },
    /// Fly to a point (if given) and land there.
    Land {
        /// Where (None lat/lon: here).
        at: ItemPosition,
        /// Heading, rad (None: keep).
        yaw_rad: Option<f64>,
    },
    /// Leave the mission for the return mode (RTL).
    ReturnToLaunch,
    /// Fly to a point and hold there for a time.
    LoiterTime {
        /// Where.
        at: ItemPosition,
        /// Time to hold, s.
        time_s: f64,
    },
    /// Fly to a point and hold there until told otherwise.
    LoiterUnlimited {
        /// Where.
        at: ItemPosition,
        /// Heading, rad (None: keep).
        yaw_rad: Option<f64>,
    },
    /// Change the cruise speed for the rest of the mission.
    ChangeSpeed(SpeedChange),
    /// Continue at item `target`, `repeat` times (negative: forever), then go on.
    Jump {
        /// Index of the item to continue at.
        target: u16,
        /// How many times to jump (negative: forever).
        repeat: i32,
    },
    /// Hold where the vehicle is for a time.
    Delay {
        /// Time to hold, s.
        time_s: f64,
    },
    /// Move the plates or change their mode.
    SetPlates {
        /// EP1 setpoint, m (None: keep).
        ep1_m: Option<f64>,
        /// EP2 setpoint, m (None: keep).
        ep2_m: Option<f64>,
        /// Plate mode (None: keep).
        mode: Option<PlateMode>,
    },
    /// Where the mission's landing starts (DO_LAND_START): a marker, flown through.
    LandStart,
    /// Turn to a heading where the vehicle is and go on once within MIS_YAW_ERR of it
    /// (CONDITION_YAW); later items keep that heading unless they give their own.
    ConditionYaw(YawChange),
    /// Face a point from now on (DO_SET_ROI_LOCATION), or no longer (None: DO_SET_ROI_NONE).
    SetRoi(Option<ItemPosition>),
}

/// CONDITION_YAW's heading: absolute, or relative to the heading when the item starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum YawChange {
    /// This heading, rad.
    To(f64),
    /// Turn by this much from the current heading, rad (positive clockwise).
    By(f64),
}

impl MissionItem {
    /// True for the items that fly somewhere or take time (PX4's navigation items).
    pub fn is_nav(&self) -> bool {
        !matches!(
            self,
            MissionItem::ChangeSpeed(_)
                | MissionItem::Jump { .. }
                | MissionItem::SetPlates { .. }
                | MissionItem::LandStart
                | MissionItem::SetRoi(_)
        )
    }
}

/// Why a list of items is not a mission.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MissionError {
    /// More items than the vehicle stores.
    #[error("{0} items, at most {MAX_ITEMS} fit")]
    TooMany(usize),
    /// A jump leads past the last item.
    #[error("DO_JUMP to item {target} (counted from 0), past the last item")]
    JumpTarget {
        /// The jump's index.
        seq: usize,
        /// Where it leads.
        target: u16,
    },
}

/// A validated mission: items in order, the first at index 0 (PX4: no home item).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mission {
    items: Vec<MissionItem>,
}

impl Mission {
    /// Checks `items` (count, jump targets) and makes them a mission.
    pub fn new(items: Vec<MissionItem>) -> Result<Mission, MissionError> {
        if items.len() > MAX_ITEMS {
            return Err(MissionError::TooMany(items.len()));
        }
        for (seq, item) in items.iter().enumerate() {
            if let MissionItem::Jump { target, .. } = item
                && usize::from(*target) >= items.len()
            {
                return Err(MissionError::JumpTarget {
                    seq,
                    target: *target,
                });
            }
        }
        Ok(Mission { items })
    }

    /// The items.
    pub fn items(&self) -> &[MissionItem] {
        &self.items
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True when there is nothing to fly.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}

/// A rally (safe) point. Stored; RTL returns home and does not use them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RallyPoint {
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Altitude, m.
    pub alt_m: f64,
    /// What the altitude is measured from.
    pub alt_ref: AltRef,
}
