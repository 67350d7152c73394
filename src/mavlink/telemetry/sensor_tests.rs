//! Tests of what the tools see of the sensors and the estimator: the sensor streams carry
//! the sensors' samples, the estimator's streams its status, SIM_STATE the truth, and
//! SYS_STATUS's health bits the sensors' failures.

use super::estimator::solution_flags;
use super::status::sensing_faults;
use super::{PlanStatus, Sources, find};
use crate::mavlink::dialect::mavlink_core::MessageData;
use crate::mavlink::dialect::{
    ESTIMATOR_STATUS_DATA, EstimatorStatusFlags, GPS_RAW_INT_DATA, GpsFixType, HIGHRES_IMU_DATA,
    MavMessage, MavSysStatusSensor, MissionState, ODOMETRY_DATA, SCALED_PRESSURE_DATA,
    SIM_STATE_DATA, VIBRATION_DATA,
};
use crate::mavlink::units::deg_e7;
use crate::params::ParamSet;
use crate::sensors::{Failure, Unit};
use crate::vehicle::Autopilot;
use crate::vehicle::geo::DEFAULT_HOME;

const PLANS: PlanStatus = PlanStatus {
    current: 0,
    total: 0,
    state: MissionState::MISSION_STATE_NO_MISSION,
    mission_id: 0,
    fence_id: 0,
    rally_id: 0,
};

/// A vehicle on the ground whose estimator has converged (EKF2_EN = 1, the default).
/// The default parameters flying on the sensors and the EKF (EKF2_EN 1).
fn ekf() -> ParamSet {
    ParamSet {
        ekf2_en: 1,
        ..ParamSet::default()
    }
}

fn settled() -> Autopilot {
    let mut ap = Autopilot::new(ekf(), DEFAULT_HOME, 0.0);
    ap.settle(60.0);
    ap
}

/// A vehicle flying on the truth (EKF2_EN = 0).
fn on_truth() -> Autopilot {
    let params = ParamSet {
        ekf2_en: 0,
        ..ekf()
    };
    Autopilot::new(params, DEFAULT_HOME, 0.0)
}

/// Message `id` as the stream builds it now.
fn build(ap: &Autopilot, id: u32) -> Option<MavMessage> {
    let src = Sources {
        ap,
        plans: &PLANS,
        unix_start_us: 0,
    };
    find(id).and_then(|s| s.message(&src))
}

#[test]
fn highres_imu_carries_the_latest_imu_sample_stamped_with_its_own_time() {
    let ap = settled();
    let s = ap.flight().sensing().expect("sensing");
    let imu = s.latest().imu.expect("an IMU sample");
    let baro = s.latest().baro.expect("a baro sample");
    let Some(MavMessage::HIGHRES_IMU(m)) = build(&ap, HIGHRES_IMU_DATA::ID) else {
        panic!("no HIGHRES_IMU")
    };
    assert_eq!(m.time_usec, imu.time_us);
    let (w, a) = (
        imu.gyro_rad_s.expect("gyro"),
        imu.accel_m_s2.expect("accel"),
    );
    assert_eq!(
        (m.xgyro, m.ygyro, m.zgyro),
        (w.x as f32, w.y as f32, w.z as f32)
    );
    assert_eq!(
        (m.xacc, m.yacc, m.zacc),
        (a.x as f32, a.y as f32, a.z as f32)
    );
    assert_eq!(m.abs_pressure, (baro.pressure_pa / 100.0) as f32);
    // At rest the accelerometer feels gravity upwards, with its noise and bias on top.
    assert!((m.zacc + 9.8).abs() < 1.0, "{}", m.zacc);
}

#[test]
fn gps_raw_int_reports_the_receivers_fix_and_its_accuracies() {
    let ap = settled();
    let g = ap
        .flight()
        .sensing()
        .and_then(|s| s.latest().gps)
        .expect("a fix");
    let Some(MavMessage::GPS_RAW_INT(m)) = build(&ap, GPS_RAW_INT_DATA::ID) else {
        panic!("no GPS_RAW_INT")
    };
    assert_eq!(m.time_usec, g.time_us);
    assert_eq!((m.lat, m.lon), (deg_e7(g.lat_deg), deg_e7(g.lon_deg)));
    assert_eq!(m.fix_type, GpsFixType::GPS_FIX_TYPE_3D_FIX);
    assert_eq!(m.satellites_visible, g.satellites_used);
    assert_eq!(m.h_acc, (g.eph_m * 1000.0).round() as u32);
    assert_eq!(m.eph, (g.hdop * 100.0).round() as u16);
}

#[test]
fn on_the_truth_gps_raw_int_is_as_before_and_the_estimator_streams_are_silent() {
    let ap = on_truth();
    let Some(MavMessage::GPS_RAW_INT(m)) = build(&ap, GPS_RAW_INT_DATA::ID) else {
        panic!("no GPS_RAW_INT")
    };
    assert_eq!((m.eph, m.epv, m.satellites_visible), (70, 90, 14));
    assert!(build(&ap, ESTIMATOR_STATUS_DATA::ID).is_none());
    assert!(build(&ap, VIBRATION_DATA::ID).is_none());
    // The ISA pressure of the boot altitude.
    let Some(MavMessage::SCALED_PRESSURE(p)) = build(&ap, SCALED_PRESSURE_DATA::ID) else {
        panic!("no SCALED_PRESSURE")
    };
    let isa_hpa = crate::sensors::isa_pressure_pa(DEFAULT_HOME.alt_amsl_m) / 100.0;
    assert!((f64::from(p.press_abs) - isa_hpa).abs() < 1e-3);
}

#[test]
fn a_converged_estimator_reports_a_full_solution_and_a_cold_one_none() {
    let ap = settled();
    let st = ap.flight().sensing().expect("sensing").estimator.status();
    let f = solution_flags(st);
    for want in [
        EstimatorStatusFlags::ESTIMATOR_ATTITUDE,
        EstimatorStatusFlags::ESTIMATOR_VELOCITY_HORIZ,
        EstimatorStatusFlags::ESTIMATOR_VELOCITY_VERT,
        EstimatorStatusFlags::ESTIMATOR_POS_HORIZ_ABS,
        EstimatorStatusFlags::ESTIMATOR_POS_VERT_ABS,
    ] {
        assert!(f.contains(want), "{f:?} lacks {want:?}");
    }
    assert!(!f.contains(EstimatorStatusFlags::ESTIMATOR_CONST_POS_MODE));
    let Some(MavMessage::ESTIMATOR_STATUS(m)) = build(&ap, ESTIMATOR_STATUS_DATA::ID) else {
        panic!("no ESTIMATOR_STATUS")
    };
    assert_eq!(m.flags, f);
    assert!(m.pos_horiz_accuracy > 0.0 && m.pos_horiz_accuracy < 5.0);

    let cold = Autopilot::new(ekf(), DEFAULT_HOME, 0.0);
    let st = cold.flight().sensing().expect("sensing").estimator.status();
    assert!(!solution_flags(st).contains(EstimatorStatusFlags::ESTIMATOR_POS_HORIZ_ABS));
}

#[test]
fn sim_state_carries_the_truth() {
    let ap = settled();
    let t = ap.truth();
    let Some(MavMessage::SIM_STATE(m)) = build(&ap, SIM_STATE_DATA::ID) else {
        panic!("no SIM_STATE")
    };
    assert_eq!(
        [m.q1, m.q2, m.q3, m.q4],
        [
            t.attitude.w as f32,
            t.attitude.i as f32,
            t.attitude.j as f32,
            t.attitude.k as f32
        ]
    );
    let geo = ap.local_frame().to_geo(&t.pos_ned);
    assert_eq!(
        (m.lat_int, m.lon_int),
        (deg_e7(geo.lat_deg), deg_e7(geo.lon_deg))
    );
    // The estimate is not the truth: SIM_STATE must not be built from it.
    assert_ne!(ap.state().attitude, t.attitude);
    // At rest the true specific force is gravity's reaction, exactly.
    assert!(
        (f64::from(m.zacc) + ap.params().gravity).abs() < 1e-4,
        "{}",
        m.zacc
    );
}

#[test]
fn odometry_is_the_estimate_with_its_position_variances() {
    let ap = settled();
    let Some(MavMessage::ODOMETRY(m)) = build(&ap, ODOMETRY_DATA::ID) else {
        panic!("no ODOMETRY")
    };
    let s = ap.state();
    assert_eq!(
        (m.x, m.y, m.z),
        (s.pos_ned.x as f32, s.pos_ned.y as f32, s.pos_ned.z as f32)
    );
    let st = ap.flight().sensing().expect("sensing").estimator.status();
    let h2 = (st.pos_horiz_accuracy_m * st.pos_horiz_accuracy_m) as f32;
    assert_eq!((m.pose_covariance[0], m.pose_covariance[6]), (h2, h2));
}

#[test]
fn a_failed_sensor_loses_its_health_bit_and_a_settled_vehicle_has_none_lost() {
    let ap = settled();
    let now_us = (ap.time_s() * 1e6).round() as u64;
    let sensing = ap.flight().sensing().expect("sensing");
    assert_eq!(sensing_faults(sensing, now_us), MavSysStatusSensor::empty());
    for (unit, bit) in [
        (
            Unit::Gyro,
            MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO,
        ),
        (
            Unit::Accel,
            MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_ACCEL,
        ),
        (Unit::Mag, MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_MAG),
        (
            Unit::Baro,
            MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE,
        ),
        (Unit::Gps, MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS),
    ] {
        let mut broken = sensing.clone();
        broken.sensors.set_failure(unit, Failure::Off).expect("OFF");
        assert!(sensing_faults(&broken, now_us).contains(bit), "{unit:?}");
    }
    // A fix that has stopped coming is no fix.
    let later = now_us + super::sensing::STALE_US + 1;
    assert!(sensing_faults(sensing, later).contains(MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS));
}

#[test]
fn the_accelerometer_vibration_metric_is_the_mean_change_between_samples() {
    let ap = settled();
    let Some(MavMessage::VIBRATION(m)) = build(&ap, VIBRATION_DATA::ID) else {
        panic!("no VIBRATION")
    };
    // At rest the change between two samples is white noise of σ√2 per axis (σ = N/√dt), whose
    // length averages σ√2·√(8/π).
    let p = ap.params();
    let sigma = p.sim_acc_noise * f64::from(p.sim_imu_rate).sqrt();
    let expected = sigma * 2f64.sqrt() * (8.0 / std::f64::consts::PI).sqrt();
    let got = f64::from(m.vibration_z);
    assert!((got / expected - 1.0).abs() < 0.2, "{got} vs {expected}");
    assert!(m.vibration_y > 0.0 && m.vibration_x > 0.0);
}
