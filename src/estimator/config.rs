//! The figures the estimator assumes, from the EKF2_* parameters (PX4's names and defaults).

use super::HeightSource;
use super::filter::ProcessNoise;
use crate::params::ParamSet;

/// The estimator's configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config {
    /// Prediction interval (EKF2_PREDICT_US), s.
    pub predict_dt_s: f64,
    /// Gravity, m/s² (SV_GRAVITY, the plant's).
    pub gravity: f64,
    /// Process noise (EKF2_GYR_NOISE, EKF2_ACC_NOISE, EKF2_GYR_B_NOISE, EKF2_ACC_B_NOISE).
    pub(crate) process: ProcessNoise,
    /// Initial attitude error (EKF2_ANGERR_INIT), rad.
    pub angerr_init: f64,
    /// Initial gyro bias uncertainty (EKF2_GBIAS_INIT), rad/s.
    pub gyro_bias_init: f64,
    /// Initial accelerometer bias uncertainty (EKF2_ABIAS_INIT), m/s².
    pub accel_bias_init: f64,
    /// Which GPS measurements are fused (EKF2_GPS_CTRL: 1 position, 2 altitude, 4 velocity).
    pub gps_ctrl: i32,
    /// GPS position noise floor (EKF2_GPS_P_NOISE), m.
    pub gps_pos_noise: f64,
    /// GPS velocity noise floor (EKF2_GPS_V_NOISE), m/s.
    pub gps_vel_noise: f64,
    /// GPS position gate (EKF2_GPS_P_GATE), standard deviations.
    pub gps_pos_gate: f64,
    /// GPS velocity gate (EKF2_GPS_V_GATE), standard deviations.
    pub gps_vel_gate: f64,
    /// GPS delay (EKF2_GPS_DELAY), µs.
    pub gps_delay_us: u64,
    /// Barometric height fused (EKF2_BARO_CTRL).
    pub baro_ctrl: bool,
    /// Barometric height noise (EKF2_BARO_NOISE), m.
    pub baro_noise: f64,
    /// Height gate, baro and GPS (EKF2_BARO_GATE), standard deviations.
    pub baro_gate: f64,
    /// Heading noise (EKF2_HEAD_NOISE), rad.
    pub head_noise: f64,
    /// Heading gate (EKF2_HDG_GATE), standard deviations.
    pub hdg_gate: f64,
    /// Magnetic declination, rad: SIM_MAG_DECL, as PX4's EKF2 takes it from the same world
    /// magnetic model its SITL magnetometer is simulated with.
    pub mag_decl_rad: f64,
    /// The height reference (EKF2_HGT_REF: 0 baro, 1 GPS).
    pub height_ref: HeightSource,
    /// Longest time without aiding before the estimator resets or holds (EKF2_NOAID_TOUT), µs.
    pub noaid_timeout_us: u64,
    /// Fake position noise in the air without aiding (EKF2_NOAID_NOISE), m.
    pub noaid_noise: f64,
    /// GPS checks: the most horizontal (EKF2_REQ_EPH) and vertical (EKF2_REQ_EPV) accuracy, m,
    /// speed accuracy (EKF2_REQ_SACC), m/s, the fewest satellites (EKF2_REQ_NSATS), and how
    /// long they must pass before GPS is used (EKF2_REQ_GPS_H), µs.
    pub req_eph: f64,
    /// See [`Config::req_eph`].
    pub req_epv: f64,
    /// See [`Config::req_eph`].
    pub req_sacc: f64,
    /// See [`Config::req_eph`].
    pub req_nsats: i32,
    /// See [`Config::req_eph`].
    pub req_gps_h_us: u64,
}

impl Config {
    /// The configuration `params` describe.
    pub fn from_params(p: &ParamSet) -> Config {
        Config {
            predict_dt_s: f64::from(p.ekf2_predict_us) * 1e-6,
            gravity: p.gravity,
            process: ProcessNoise {
                gyro: p.ekf2_gyr_noise,
                accel: p.ekf2_acc_noise,
                gyro_bias: p.ekf2_gyr_b_noise,
                accel_bias: p.ekf2_acc_b_noise,
            },
            angerr_init: p.ekf2_angerr_init,
            gyro_bias_init: p.ekf2_gbias_init,
            accel_bias_init: p.ekf2_abias_init,
            gps_ctrl: p.ekf2_gps_ctrl,
            gps_pos_noise: p.ekf2_gps_p_noise,
            gps_vel_noise: p.ekf2_gps_v_noise,
            gps_pos_gate: p.ekf2_gps_p_gate,
            gps_vel_gate: p.ekf2_gps_v_gate,
            gps_delay_us: (p.ekf2_gps_delay.max(0.0) * 1000.0).round() as u64,
            baro_ctrl: p.ekf2_baro_ctrl != 0,
            baro_noise: p.ekf2_baro_noise,
            baro_gate: p.ekf2_baro_gate,
            head_noise: p.ekf2_head_noise,
            hdg_gate: p.ekf2_hdg_gate,
            mag_decl_rad: p.sim_mag_decl.to_radians(),
            height_ref: if p.ekf2_hgt_ref == 0 {
                HeightSource::Baro
            } else {
                HeightSource::Gps
            },
            noaid_timeout_us: p.ekf2_noaid_tout.max(0) as u64,
            noaid_noise: p.ekf2_noaid_noise,
            req_eph: p.ekf2_req_eph,
            req_epv: p.ekf2_req_epv,
            req_sacc: p.ekf2_req_sacc,
            req_nsats: p.ekf2_req_nsats,
            req_gps_h_us: (p.ekf2_req_gps_h.max(0.0) * 1e6).round() as u64,
        }
    }
}
