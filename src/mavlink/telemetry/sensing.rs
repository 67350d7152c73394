//! What the sensors measure: HIGHRES_IMU, SCALED_IMU, SCALED_PRESSURE and VIBRATION, from
//! each sensor's latest sample (`Sensing::latest`), stamped with the sample's own time as PX4
//! stamps them, so that a client can tell a repeated sample from a new one. On the truth
//! (EKF2_EN = 0) there are no sensors: HIGHRES_IMU and SCALED_IMU then carry the true motion,
//! SCALED_PRESSURE the ISA pressure of the true altitude, and VIBRATION is not sent.
//! May depend on the dialect, the vehicle, the flight loop's sensing and the sensors' types.

use super::{Build, Sources, Stream};
use crate::flight::Sensing;
use crate::mavlink::dialect::mavlink_core::MessageData;
use crate::mavlink::dialect::{
    HIGHRES_IMU_DATA, HighresImuUpdatedFlags, MavDataStream, MavMessage, SCALED_IMU_DATA,
    SCALED_PRESSURE_DATA, VIBRATION_DATA,
};
use crate::mavlink::units::{time_boot_ms, time_usec};
use crate::sensors::{isa_altitude_m, isa_pressure_pa};
use crate::vehicle::Autopilot;
use nalgebra::Vector3;

/// HIGHRES_IMU, off until asked (PX4 streams it on its onboard links only).
pub const HIGHRES_IMU: Stream = Stream {
    id: HIGHRES_IMU_DATA::ID,
    default_hz: Some(0.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_RAW_SENSORS),
    build: Build::State(highres_imu),
};

/// SCALED_IMU, off until asked (PX4 streams it on its onboard links only).
pub const SCALED_IMU: Stream = Stream {
    id: SCALED_IMU_DATA::ID,
    default_hz: Some(0.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_RAW_SENSORS),
    build: Build::State(scaled_imu),
};

/// SCALED_PRESSURE at 1 Hz (PX4's normal and onboard modes).
pub const SCALED_PRESSURE: Stream = Stream {
    id: SCALED_PRESSURE_DATA::ID,
    default_hz: Some(1.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_RAW_SENSORS),
    build: Build::State(scaled_pressure),
};

/// VIBRATION at 0.1 Hz (PX4's normal mode).
pub const VIBRATION: Stream = Stream {
    id: VIBRATION_DATA::ID,
    default_hz: Some(0.1),
    group: Some(MavDataStream::MAV_DATA_STREAM_EXTENDED_STATUS),
    build: Build::State(vibration),
};

/// A sample older than this is no longer reported, µs: the sensor has stopped (its failure
/// is OFF), as PX4 stops sending a stream whose topic no longer updates.
pub(super) const STALE_US: u64 = 2_000_000;

/// Standard gravity, m/s² (PX4's CONSTANTS_ONE_G): SCALED_IMU's milli-g.
const ONE_G: f64 = 9.80665;

/// Whether a sample taken at `sample_us` is still current at `now_us`.
pub(super) fn fresh(sample_us: u64, now_us: u64) -> bool {
    now_us.saturating_sub(sample_us) <= STALE_US
}

/// The barometer's latest pressure (Pa) and temperature (°C), while it is current.
fn baro(s: &Sensing, now_us: u64) -> Option<(f64, f64)> {
    s.latest()
        .baro
        .filter(|b| fresh(b.time_us, now_us))
        .map(|b| (b.pressure_pa, b.temperature_c))
}

/// The magnetometer's latest field, gauss, body FRD, while it is current.
fn mag(s: &Sensing, now_us: u64) -> Option<Vector3<f64>> {
    s.latest()
        .mag
        .filter(|m| fresh(m.time_us, now_us))
        .map(|m| m.field_gauss)
}

/// The IMU's latest gyro (rad/s) and accelerometer (m/s²) readings and their time, µs, while
/// the IMU is current; a channel that is off reads `None`.
type ImuReading = (u64, Option<Vector3<f64>>, Option<Vector3<f64>>);

fn imu(s: &Sensing, now_us: u64) -> Option<ImuReading> {
    s.latest()
        .imu
        .filter(|i| fresh(i.time_us, now_us))
        .map(|i| (i.time_us, i.gyro_rad_s, i.accel_m_s2))
}

/// The true motion, as a perfect IMU at the shell centre would read it (flying on truth).
fn true_imu(ap: &Autopilot) -> ImuReading {
    let s = ap.state();
    let g = Vector3::new(0.0, 0.0, ap.params().gravity);
    let f = s.attitude.inverse() * (s.accel_ned - g);
    (time_usec(ap), Some(s.omega_frd), Some(f))
}

/// The ISA pressure at the true altitude, Pa, and 20 °C (flying on truth).
fn true_baro(ap: &Autopilot) -> (f64, f64) {
    (isa_pressure_pa(ap.position_geo().alt_amsl_m), 20.0)
}

fn highres_imu(src: &Sources<'_>) -> Option<MavMessage> {
    use HighresImuUpdatedFlags as F;
    let ap = src.ap;
    let now_us = time_usec(ap);
    let (reading, baro, mag) = match ap.flight().sensing() {
        Some(s) => (imu(s, now_us)?, baro(s, now_us), mag(s, now_us)),
        None => (true_imu(ap), Some(true_baro(ap)), None),
    };
    let (time_us, gyro, accel) = reading;
    let mut updated = F::empty();
    let nan3 = Vector3::repeat(f64::NAN);
    if accel.is_some() {
        updated |=
            F::HIGHRES_IMU_UPDATED_XACC | F::HIGHRES_IMU_UPDATED_YACC | F::HIGHRES_IMU_UPDATED_ZACC;
    }
    if gyro.is_some() {
        updated |= F::HIGHRES_IMU_UPDATED_XGYRO
            | F::HIGHRES_IMU_UPDATED_YGYRO
            | F::HIGHRES_IMU_UPDATED_ZGYRO;
    }
    if mag.is_some() {
        updated |=
            F::HIGHRES_IMU_UPDATED_XMAG | F::HIGHRES_IMU_UPDATED_YMAG | F::HIGHRES_IMU_UPDATED_ZMAG;
    }
    if baro.is_some() {
        updated |= F::HIGHRES_IMU_UPDATED_ABS_PRESSURE
            | F::HIGHRES_IMU_UPDATED_PRESSURE_ALT
            | F::HIGHRES_IMU_UPDATED_TEMPERATURE;
    }
    let (a, w, m) = (
        accel.unwrap_or(nan3),
        gyro.unwrap_or(nan3),
        mag.unwrap_or(nan3),
    );
    let (pressure_pa, temperature_c) = baro.unwrap_or((f64::NAN, f64::NAN));
    Some(MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
        time_usec: time_us,
        xacc: a.x as f32,
        yacc: a.y as f32,
        zacc: a.z as f32,
        xgyro: w.x as f32,
        ygyro: w.y as f32,
        zgyro: w.z as f32,
        xmag: m.x as f32,
        ymag: m.y as f32,
        zmag: m.z as f32,
        abs_pressure: (pressure_pa / 100.0) as f32,
        diff_pressure: 0.0,
        pressure_alt: isa_altitude_m(pressure_pa) as f32,
        temperature: temperature_c as f32,
        fields_updated: updated,
        id: 0,
    }))
}

/// A reading in SCALED_IMU's integer units (`per_unit` of them to one SI unit), 0 when
/// there is none.
fn scaled(v: Option<Vector3<f64>>, per_unit: f64) -> [i16; 3] {
    let v = v.unwrap_or_else(Vector3::zeros) * per_unit;
    let c = |x: f64| x.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16;
    [c(v.x), c(v.y), c(v.z)]
}

fn scaled_imu(src: &Sources<'_>) -> Option<MavMessage> {
    let ap = src.ap;
    let now_us = time_usec(ap);
    let ((time_us, gyro, accel), mag) = match ap.flight().sensing() {
        Some(s) => (imu(s, now_us)?, mag(s, now_us)),
        None => (true_imu(ap), None),
    };
    let a = scaled(accel, 1000.0 / ONE_G);
    let w = scaled(gyro, 1000.0);
    let m = scaled(mag, 1000.0);
    Some(MavMessage::SCALED_IMU(SCALED_IMU_DATA {
        time_boot_ms: (time_us / 1000) as u32,
        xacc: a[0],
        yacc: a[1],
        zacc: a[2],
        xgyro: w[0],
        ygyro: w[1],
        zgyro: w[2],
        xmag: m[0],
        ymag: m[1],
        zmag: m[2],
        temperature: 0,
    }))
}

fn scaled_pressure(src: &Sources<'_>) -> Option<MavMessage> {
    let ap = src.ap;
    let now_us = time_usec(ap);
    let (time_ms, (pressure_pa, temperature_c)) = match ap.flight().sensing() {
        Some(s) => {
            let b = s.latest().baro.filter(|b| fresh(b.time_us, now_us))?;
            ((b.time_us / 1000) as u32, (b.pressure_pa, b.temperature_c))
        }
        None => (time_boot_ms(ap), true_baro(ap)),
    };
    Some(MavMessage::SCALED_PRESSURE(SCALED_PRESSURE_DATA {
        time_boot_ms: time_ms,
        press_abs: (pressure_pa / 100.0) as f32,
        press_diff: 0.0,
        temperature: (temperature_c * 100.0).round() as i16,
        temperature_press_diff: 0,
    }))
}

/// VIBRATION as PX4 fills it (not to the MAVLink spec): x the gyro's coning metric, y its
/// high-frequency vibration, z the accelerometer's; the simulated accelerometer never clips.
fn vibration(src: &Sources<'_>) -> Option<MavMessage> {
    let ap = src.ap;
    let v = ap.flight().sensing()?.vibration();
    Some(MavMessage::VIBRATION(VIBRATION_DATA {
        time_usec: time_usec(ap),
        vibration_x: v.coning as f32,
        vibration_y: v.gyro as f32,
        vibration_z: v.accel as f32,
        clipping_0: 0,
        clipping_1: 0,
        clipping_2: 0,
    }))
}
