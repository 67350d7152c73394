//! The one declaration of every parameter, and the typed [`ParamSet`] it generates.
//!
//! Reference values are those of `shared/spec/vehicle-model.md` (the source paper's table 1
//! and table 5); PX4 names are kept for the parameters that clients read or set.

use super::{ParamDef, ParamType, ParamValue};

/// Turns a typed field into a [`ParamValue`] and back; one impl per field type.
trait Field: Copy {
    const KIND: ParamType;
    fn to_value(self) -> ParamValue;
    fn from_value(v: ParamValue) -> Self;
}

impl Field for f64 {
    const KIND: ParamType = ParamType::Real;
    fn to_value(self) -> ParamValue {
        ParamValue::Real(self)
    }
    fn from_value(v: ParamValue) -> Self {
        v.as_f64()
    }
}

impl Field for i32 {
    const KIND: ParamType = ParamType::Int;
    fn to_value(self) -> ParamValue {
        ParamValue::Int(self)
    }
    fn from_value(v: ParamValue) -> Self {
        // Only called with values that `ParamDef::validate` typed as Int.
        v.as_f64() as i32
    }
}

macro_rules! declare_params {
    ($( $field:ident $name:literal : $ty:ty = $default:expr, [$min:expr, $max:expr], $unit:literal, $desc:literal; )*) => {
        /// Every parameter's current value, as typed fields (one per declaration).
        #[derive(Clone, Debug, PartialEq)]
        pub struct ParamSet {
            $( #[doc = $desc] pub $field: $ty, )*
        }

        impl Default for ParamSet {
            fn default() -> Self {
                Self { $( $field: $default, )* }
            }
        }

        /// The declaration table, in the stable order that gives each parameter its index.
        pub static DEFS: &[ParamDef] = &[
            $( ParamDef {
                name: $name,
                kind: <$ty as Field>::KIND,
                default: $default as f64,
                min: $min as f64,
                max: $max as f64,
                unit: $unit,
                description: $desc,
                get: |p: &ParamSet| Field::to_value(p.$field),
                set: |p: &mut ParamSet, v: ParamValue| p.$field = Field::from_value(v),
            }, )*
        ];
    };
}

declare_params! {
    // --- Airframe (the paper's table 1) ---
    gravity "SV_GRAVITY": f64 = 9.81, [0.0, 30.0], "m/s^2", "Gravitational acceleration.";
    mass_shell "SV_MASS_SHELL": f64 = 1.35, [0.05, 50.0], "kg", "Mass of the shell: frame, arms, motors, propellers.";
    mass_ep1 "SV_MASS_EP1": f64 = 0.2685, [0.0, 10.0], "kg", "Mass of extendable plate 1 (slides along body y).";
    mass_ep2 "SV_MASS_EP2": f64 = 0.2685, [0.0, 10.0], "kg", "Mass of extendable plate 2 (slides along body x).";
    i_shell_xx "SV_IS_XX": f64 = 9.9492e-3, [1e-6, 10.0], "kg.m^2", "Shell moment of inertia about body x, about the shell centre.";
    i_shell_yy "SV_IS_YY": f64 = 9.9492e-3, [1e-6, 10.0], "kg.m^2", "Shell moment of inertia about body y, about the shell centre.";
    i_shell_zz "SV_IS_ZZ": f64 = 1.9689e-2, [1e-6, 10.0], "kg.m^2", "Shell moment of inertia about body z, about the shell centre.";
    i_ep1_xx "SV_IEP1_XX": f64 = 4.5388e-3, [0.0, 10.0], "kg.m^2", "EP1 moment of inertia about body x, about its own centre.";
    i_ep1_yy "SV_IEP1_YY": f64 = 3.843e-5, [0.0, 10.0], "kg.m^2", "EP1 moment of inertia about body y, about its own centre.";
    i_ep1_zz "SV_IEP1_ZZ": f64 = 4.573e-3, [0.0, 10.0], "kg.m^2", "EP1 moment of inertia about body z, about its own centre.";
    i_ep2_xx "SV_IEP2_XX": f64 = 3.843e-5, [0.0, 10.0], "kg.m^2", "EP2 moment of inertia about body x, about its own centre.";
    i_ep2_yy "SV_IEP2_YY": f64 = 4.5388e-3, [0.0, 10.0], "kg.m^2", "EP2 moment of inertia about body y, about its own centre.";
    i_ep2_zz "SV_IEP2_ZZ": f64 = 4.573e-3, [0.0, 10.0], "kg.m^2", "EP2 moment of inertia about body z, about its own centre.";
    arm_length "SV_ARM_LEN": f64 = 0.225, [0.01, 5.0], "m", "Arm length, motor axis to shell centre.";
    thrust_factor "SV_THR_FACTOR": f64 = 6.317e-4, [1e-9, 1.0], "N.s^2", "Thrust factor b = C_T.rho.D^4: thrust = b.n^2 with n in rev/s.";
    drag_factor "SV_DRAG_FACTOR": f64 = 1.61e-4, [0.0, 1.0], "N.m.s^2", "Drag (yaw) factor d: yaw reaction torque = (d/b).thrust.";
    thrust_min "SV_THR_MIN": f64 = 0.0, [0.0, 100.0], "N", "Smallest thrust of one motor.";
    thrust_max "SV_THR_MAX": f64 = 12.0, [0.1, 200.0], "N", "Largest thrust of one motor.";
    plate_travel "SV_PLATE_TRAVEL": f64 = 0.15, [0.0, 2.0], "m", "Plate travel to each mechanical stop (both plates).";

    // --- Plant model and its options (all options off by default: the paper's model) ---
    model "SIM_MODEL": i32 = 0, [0, 1], "", "Plant model: 0 = the paper's Euler model, 1 = rigid multibody (moving COM, plate reactions).";
    rate_hz "SIM_RATE_HZ": i32 = 1000, [100, 20000], "Hz", "Physics and controller rate (fixed-step RK4). Takes effect at restart.";
    motor_tau "SIM_MOT_TAU": f64 = 0.0, [0.0, 1.0], "s", "First-order motor time constant; 0 = thrust follows the command at once.";
    drag_lin "SIM_DRAG_LIN": f64 = 0.0, [0.0, 10.0], "1/s", "Linear drag per unit mass on the air-relative velocity; 0 = none (wind then has no effect).";
    wind_n "SIM_WIND_N": f64 = 0.0, [-50.0, 50.0], "m/s", "Constant wind, north component (the direction the air moves to).";
    wind_e "SIM_WIND_E": f64 = 0.0, [-50.0, 50.0], "m/s", "Constant wind, east component.";
    wind_d "SIM_WIND_D": f64 = 0.0, [-20.0, 20.0], "m/s", "Constant wind, down component.";
    gust_std "SIM_GUST_STD": f64 = 0.0, [0.0, 20.0], "m/s", "Gust standard deviation per axis (first-order filtered noise); 0 = no gusts.";
    gust_tau "SIM_GUST_TAU": f64 = 2.0, [0.01, 100.0], "s", "Gust correlation time.";
    seed "SIM_SEED": i32 = 1, [0, 2147483647], "", "Seed of the gust noise; the same seed gives the same flight.";
    rotor_j "SIM_ROTOR_J": f64 = 0.0, [0.0, 0.001], "kg.m^2", "Rotor inertia for the gyroscopic term (a small propeller has ~1e-5); 0 = term off (as in the paper). Larger values make the term too stiff for the step.";

    // --- Controller (the paper's section 5, table 5) ---
    alt_p "SV_ALT_P": f64 = 10.1, [0.0, 1000.0], "N/m", "Altitude P gain (per-motor thrust per metre).";
    alt_i "SV_ALT_I": f64 = 0.01, [0.0, 1000.0], "N/(m.s)", "Altitude I gain.";
    alt_d "SV_ALT_D": f64 = 7.5, [0.0, 1000.0], "N.s/m", "Altitude D gain, on the measured climb rate.";
    roll_p "SV_ROLL_P": f64 = 5.5, [0.0, 1000.0], "N/rad", "Roll P gain (thrust difference per radian).";
    roll_i "SV_ROLL_I": f64 = 0.01, [0.0, 1000.0], "N/(rad.s)", "Roll I gain.";
    roll_d "SV_ROLL_D": f64 = 1.1, [0.0, 1000.0], "N.s/rad", "Roll D gain, on the measured body rate.";
    pitch_p "SV_PITCH_P": f64 = 5.5, [0.0, 1000.0], "N/rad", "Pitch P gain.";
    pitch_i "SV_PITCH_I": f64 = 0.01, [0.0, 1000.0], "N/(rad.s)", "Pitch I gain.";
    pitch_d "SV_PITCH_D": f64 = 1.1, [0.0, 1000.0], "N.s/rad", "Pitch D gain, on the measured body rate.";
    yaw_p "SV_YAW_P": f64 = 4.2, [0.0, 1000.0], "N/rad", "Yaw P gain (error wrapped to +-pi).";
    yaw_i "SV_YAW_I": f64 = 0.01, [0.0, 1000.0], "N/(rad.s)", "Yaw I gain.";
    yaw_d "SV_YAW_D": f64 = 0.8, [0.0, 1000.0], "N.s/rad", "Yaw D gain, on the measured body rate.";
    xy_p "SV_XY_P": f64 = 3.9, [0.0, 1000.0], "1/s^2", "Horizontal position P gain (desired acceleration per metre).";
    xy_i "SV_XY_I": f64 = 0.001, [0.0, 1000.0], "1/s^3", "Horizontal position I gain.";
    xy_d "SV_XY_D": f64 = 4.3, [0.0, 1000.0], "1/s", "Horizontal position D gain, on the measured velocity.";
    ep_p "SV_EP_P": f64 = 22.0, [0.0, 10000.0], "N/m", "Plate position P gain (both plates).";
    ep_i "SV_EP_I": f64 = 0.0, [0.0, 10000.0], "N/(m.s)", "Plate position I gain.";
    ep_d "SV_EP_D": f64 = 4.1, [0.0, 10000.0], "N.s/m", "Plate position D gain, on the measured plate velocity.";
    att_lim "SV_ATT_LIM": f64 = 0.6, [0.05, 1.4], "rad", "Roll and pitch setpoint limit.";
    int_lim "SV_INT_LIM": f64 = 2.0, [0.0, 100.0], "", "Limit of each PID's integral term, in the unit of its output.";
    assist_r "SV_ASSIST_R": f64 = 0.13, [0.0, 2.0], "m", "Plate travel used by plate assist at full tilt (paper eqs 57-58).";
    pos_profile "SV_POS_PROFILE": i32 = 0, [0, 1], "", "Position controller: 0 = speed-limited (default), 1 = the paper's pure PID.";

    // --- Speed limits of the position modes (PX4 names) ---
    xy_vel_max "MPC_XY_VEL_MAX": f64 = 12.0, [0.5, 40.0], "m/s", "Largest horizontal speed in the position modes.";
    xy_cruise "MPC_XY_CRUISE": f64 = 8.0, [0.5, 40.0], "m/s", "Horizontal cruise speed of the AUTO modes (DO_CHANGE_SPEED changes it in flight).";
    z_vel_max_up "MPC_Z_VEL_MAX_UP": f64 = 3.0, [0.2, 20.0], "m/s", "Largest climb rate.";
    z_vel_max_dn "MPC_Z_VEL_MAX_DN": f64 = 1.5, [0.2, 20.0], "m/s", "Largest descent rate.";
    land_speed "MPC_LAND_SPEED": f64 = 0.7, [0.1, 5.0], "m/s", "Descent rate of the last part of a landing.";
    tko_speed "MPC_TKO_SPEED": f64 = 1.5, [0.1, 10.0], "m/s", "Climb rate of a takeoff.";
    acc_hor "MPC_ACC_HOR": f64 = 3.0, [2.0, 15.0], "m/s^2", "Horizontal acceleration an orbit may ask for: its speed on a radius r is at most sqrt(a.r).";
    orbit_rad_max "MC_ORBIT_RAD_MAX": f64 = 1000.0, [1.0, 10000.0], "m", "Largest orbit radius (DO_ORBIT); larger radii are clamped to it.";
    orbit_yaw_mod "MC_ORBIT_YAW_MOD": i32 = 0, [0, 4], "", "Orbit yaw behaviour when DO_ORBIT gives none (ORBIT_YAW_BEHAVIOUR: 0 front to centre, 1 initial heading, 2 uncontrolled, 3 tangent, 4 RC).";

    // --- Autopilot: takeoff, return, acceptance, failsafes (PX4 names and meanings) ---
    takeoff_alt "MIS_TAKEOFF_ALT": f64 = 2.5, [0.5, 1000.0], "m", "Takeoff altitude above home when a takeoff gives none.";
    rtl_return_alt "RTL_RETURN_ALT": f64 = 60.0, [0.0, 1000.0], "m", "Altitude above home at which RTL returns (it climbs there first if lower).";
    nav_acc_rad "NAV_ACC_RAD": f64 = 2.0, [0.05, 200.0], "m", "Default acceptance radius of a waypoint.";
    yaw_err "MIS_YAW_ERR": f64 = 12.0, [0.0, 90.0], "deg", "Heading error within which a mission's CONDITION_YAW counts as reached.";
    mot_test_en "COM_MOT_TEST_EN": i32 = 1, [0, 1], "", "Allow the motor test (DO_MOTOR_TEST, ACTUATOR_TEST) when disarmed on the ground; 0 denies it.";
    dl_loss_t "COM_DL_LOSS_T": f64 = 10.0, [1.0, 300.0], "s", "Time without a ground-station heartbeat before the data-link failsafe.";
    dll_act "NAV_DLL_ACT": i32 = 0, [0, 3], "", "Data-link loss action in AUTO and OFFBOARD: 0 none, 1 hold, 2 return, 3 land.";
    of_loss_t "COM_OF_LOSS_T": f64 = 1.0, [0.1, 60.0], "s", "Time without offboard setpoints before the offboard-loss failsafe.";
    obl_act "COM_OBL_RC_ACT": i32 = 0, [0, 5], "", "Offboard loss action: 0 position, 1 altitude, 2 manual, 3 return, 4 land, 5 hold.";
    rc_loss_t "COM_RC_LOSS_T": f64 = 0.5, [0.1, 35.0], "s", "Time without MANUAL_CONTROL before the stick-loss failsafe (then hold).";
    disarm_land "COM_DISARM_LAND": f64 = 2.0, [-1.0, 20.0], "s", "Delay from touchdown to auto-disarm; negative = never.";
    disarm_prflt "COM_DISARM_PRFLT": f64 = 10.0, [-1.0, 60.0], "s", "Delay from arming to auto-disarm when no takeoff follows; negative = never.";
    sys_autostart "SYS_AUTOSTART": i32 = 4001, [0, 9999999], "", "Airframe id, as PX4 (4001 = generic quadcopter); read by ground stations only.";
    cal_gyro0_id "CAL_GYRO0_ID": i32 = 1310988, [0, 2147483647], "", "Gyro calibration id (non-zero: calibrated); read by ground stations only.";
    cal_acc0_id "CAL_ACC0_ID": i32 = 1310988, [0, 2147483647], "", "Accelerometer calibration id (non-zero: calibrated); read by ground stations only.";
    cal_mag0_id "CAL_MAG0_ID": i32 = 197388, [0, 2147483647], "", "Magnetometer calibration id (non-zero: calibrated); read by ground stations only.";
    cal_gyro0_xoff "CAL_GYRO0_XOFF": f64 = 0.0, [-10.0, 10.0], "rad/s", "Gyro offset, x, subtracted from the raw samples before the estimator gets them; the gyro calibration finds it (MAV_CMD_PREFLIGHT_CALIBRATION param1 = 1). Takes effect at once.";
    cal_gyro0_yoff "CAL_GYRO0_YOFF": f64 = 0.0, [-10.0, 10.0], "rad/s", "Gyro offset, y (see CAL_GYRO0_XOFF).";
    cal_gyro0_zoff "CAL_GYRO0_ZOFF": f64 = 0.0, [-10.0, 10.0], "rad/s", "Gyro offset, z (see CAL_GYRO0_XOFF).";
    sens_board_x_off "SENS_BOARD_X_OFF": f64 = 0.0, [-45.0, 45.0], "deg", "Board roll offset: the IMU's samples are rotated by it before the estimator gets them; the level-horizon calibration finds it (param5 = 2). Takes effect at once.";
    sens_board_y_off "SENS_BOARD_Y_OFF": f64 = 0.0, [-45.0, 45.0], "deg", "Board pitch offset (see SENS_BOARD_X_OFF).";
    sens_board_z_off "SENS_BOARD_Z_OFF": f64 = 0.0, [-45.0, 45.0], "deg", "Board yaw offset (see SENS_BOARD_X_OFF); no calibration sets it.";
    sys_has_mag "SYS_HAS_MAG": i32 = 1, [0, 1], "", "A magnetometer is fitted; read by ground stations only.";
    rc_in_mode "COM_RC_IN_MODE": i32 = 1, [0, 4], "", "Manual input source, as PX4 (1 = MAVLink joystick only); read by ground stations only.";

    // --- Battery (a simple model: capacity, cells, power drawn by the rotors) ---
    bat_capacity "BAT1_CAPACITY": f64 = 5000.0, [10.0, 100000.0], "mAh", "Battery capacity.";
    bat_n_cells "BAT1_N_CELLS": i32 = 4, [1, 16], "", "Cells in series.";
    bat_v_charged "BAT1_V_CHARGED": f64 = 4.2, [3.0, 5.0], "V", "Cell voltage when full.";
    bat_v_empty "BAT1_V_EMPTY": f64 = 3.5, [2.5, 4.5], "V", "Cell voltage when empty.";
    bat_low_thr "BAT_LOW_THR": f64 = 0.15, [0.05, 0.5], "", "Charge fraction below which the battery is low (a warning).";
    bat_crit_thr "BAT_CRIT_THR": f64 = 0.07, [0.03, 0.3], "", "Charge fraction below which the battery is critical (COM_LOW_BAT_ACT acts).";
    bat_emergen_thr "BAT_EMERGEN_THR": f64 = 0.05, [0.0, 0.2], "", "Charge fraction below which the battery is an emergency (land).";
    low_bat_act "COM_LOW_BAT_ACT": i32 = 3, [0, 3], "", "Battery failsafe, as PX4: 0 warn only, 2 land at critical, 3 return at critical and land at emergency (1 behaves as 3).";

    // --- Plates at start ---
    plate_mode "SV_PLATE_MODE": i32 = 0, [0, 2], "", "Plate mode at start: 0 manual, 1 assist, 2 locked.";

    // --- Geofence (PX4 names and meanings; the zones come from the fence plan) ---
    gf_action "GF_ACTION": i32 = 3, [0, 5], "", "Geofence breach action when flying: 0 none, 1 warning, 2 hold, 3 return, 4 terminate (disarm), 5 land.";

    // --- Failure injection and the failure detector (PX4 names and meanings) ---
    failure_en "SYS_FAILURE_EN": i32 = 0, [0, 1], "", "Allow MAV_CMD_INJECT_FAILURE (motors, plates, and the gyro, accelerometer, magnetometer, barometer and GPS off or stuck, the GPS also wrong or drifting); 0 denies it.";
    fd_fail_r "FD_FAIL_R": f64 = 60.0, [0.0, 180.0], "deg", "Roll beyond which the failure detector reports an attitude failure (0 = off).";
    fd_fail_p "FD_FAIL_P": f64 = 60.0, [0.0, 180.0], "deg", "Pitch beyond which the failure detector reports an attitude failure (0 = off).";
    act_fail_act "COM_ACT_FAIL_ACT": i32 = 4, [0, 4], "", "Motor failure in flight: 0 warn only, 1 hold, 2 land, 3 return, 4 terminate (a '+' quadrotor cannot fly on three rotors; PX4's default is 0).";
    fd_act_en "FD_ACT_EN": i32 = 1, [0, 1], "", "Attitude failure in flight (not ACRO): 1 terminates the flight (motors off), 0 only reports it.";
    pos_fs_eph "COM_POS_FS_EPH": f64 = 5.0, [-1.0, 400.0], "m", "Position-loss failsafe: the estimate's horizontal accuracy (1σ) a position mode needs; once valid it fails at 2.5 times this (PX4's hysteresis). Negative = no accuracy check.";
    vel_fs_evh "COM_VEL_FS_EVH": f64 = 1.0, [0.0, 100.0], "m/s", "Position-loss failsafe: the estimate's horizontal velocity accuracy (1σ) a position mode needs; once valid it fails at 2.5 times this.";

    // --- Simulated sensors (PX4 SITL's models and figures; see docs/estimator.md) ---
    sim_imu_rate "SIM_IMU_RATE": i32 = 250, [50, 1000], "Hz", "IMU (gyro and accelerometer) sample rate; PX4 SITL's IMU runs at 250 Hz.";
    sim_gyr_noise "SIM_GYR_NOISE": f64 = 1.8665e-4, [0.0, 0.1], "rad/s/sqrt(Hz)", "Gyro white noise density (PX4 SITL's Gazebo iris IMU).";
    sim_gyr_rw "SIM_GYR_RW": f64 = 3.8785e-5, [0.0, 0.01], "rad/s^2/sqrt(Hz)", "Gyro bias random walk.";
    sim_gyr_bias_tc "SIM_GYR_BIAS_TC": f64 = 1000.0, [0.0, 100000.0], "s", "Gyro bias correlation time (0 = a pure random walk).";
    sim_gyr_bias_on "SIM_GYR_BIAS_ON": f64 = 0.0, [0.0, 0.5], "rad/s", "Standard deviation of the gyro turn-on bias (drawn once per axis); 0 as in PX4's gz x500, whose calibrated IMU has none (Gazebo classic's iris drew 0.0087).";
    sim_acc_noise "SIM_ACC_NOISE": f64 = 1.86e-3, [0.0, 1.0], "m/s^2/sqrt(Hz)", "Accelerometer white noise density (PX4 SITL's Gazebo iris IMU).";
    sim_acc_rw "SIM_ACC_RW": f64 = 6.0e-3, [0.0, 0.1], "m/s^3/sqrt(Hz)", "Accelerometer bias random walk.";
    sim_acc_bias_tc "SIM_ACC_BIAS_TC": f64 = 300.0, [0.0, 100000.0], "s", "Accelerometer bias correlation time (0 = a pure random walk).";
    sim_acc_bias_on "SIM_ACC_BIAS_ON": f64 = 0.0, [0.0, 2.0], "m/s^2", "Standard deviation of the accelerometer turn-on bias (drawn once per axis); 0 as in PX4's gz x500, whose calibrated IMU has none (Gazebo classic's iris drew 0.196, a 1 deg tilt error at rest).";
    sim_gyr_range "SIM_GYR_RANGE": f64 = 34.9, [1.0, 100.0], "rad/s", "Gyro full-scale range per axis (2000 deg/s, as PX4's usual IMUs): faster rates read as this.";
    sim_acc_range "SIM_ACC_RANGE": f64 = 156.9, [10.0, 1000.0], "m/s^2", "Accelerometer full-scale range per axis (16 g, as PX4's usual IMUs): an impact reads as this.";
    sim_baro_rate "SIM_BARO_RATE": i32 = 20, [1, 200], "Hz", "Barometer sample rate (PX4 SensorBaroSim: 20 Hz).";
    sim_baro_noise "SIM_BARO_NOISE": f64 = 1.0, [0.0, 100.0], "Pa", "Barometer white noise, RMS (PX4 SensorBaroSim: 1 Pa).";
    sim_baro_drift "SIM_BARO_DRIFT": f64 = 0.0, [-10.0, 10.0], "Pa/s", "Barometer pressure drift rate (PX4 SensorBaroSim: none).";
    sim_baro_off_p "SIM_BARO_OFF_P": f64 = 0.0, [-10000.0, 10000.0], "Pa", "Barometer pressure offset.";
    sim_baro_off_t "SIM_BARO_OFF_T": f64 = 0.0, [-100.0, 100.0], "degC", "Barometer temperature offset.";
    sim_mag_rate "SIM_MAG_RATE": i32 = 50, [1, 500], "Hz", "Magnetometer sample rate (PX4 SensorMagSim: 50 Hz).";
    sim_mag_noise "SIM_MAG_NOISE": f64 = 0.02, [0.0, 1.0], "gauss", "Magnetometer white noise on the body x and y axes (PX4 SensorMagSim: 0.02).";
    sim_mag_noise_z "SIM_MAG_NOISE_Z": f64 = 0.03, [0.0, 1.0], "gauss", "Magnetometer white noise on the body z axis (PX4 SensorMagSim: 0.03).";
    sim_mag_offset_x "SIM_MAG_OFFSET_X": f64 = 0.0, [-10.0, 10.0], "gauss", "Magnetometer offset, body x.";
    sim_mag_offset_y "SIM_MAG_OFFSET_Y": f64 = 0.0, [-10.0, 10.0], "gauss", "Magnetometer offset, body y.";
    sim_mag_offset_z "SIM_MAG_OFFSET_Z": f64 = 0.0, [-10.0, 10.0], "gauss", "Magnetometer offset, body z.";
    sim_mag_decl "SIM_MAG_DECL": f64 = 3.3, [-180.0, 180.0], "deg", "Magnetic declination at home, east of north (WMM at PX4's default home, Zurich).";
    sim_mag_incl "SIM_MAG_INCL": f64 = 63.6, [-90.0, 90.0], "deg", "Magnetic inclination at home, down from horizontal (WMM at Zurich).";
    sim_mag_str "SIM_MAG_STR": f64 = 0.483, [0.1, 1.0], "gauss", "Magnetic field strength at home (WMM at Zurich).";
    sim_gps_rate "SIM_GPS_RATE": i32 = 8, [1, 50], "Hz", "GPS update rate (PX4 SensorGpsSim: 8 Hz).";
    sim_gps_delay "SIM_GPS_DELAY": i32 = 0, [0, 1000], "ms", "GPS latency: a fix arrives this long after the instant it describes (PX4 SITL: none).";
    sim_gps_used "SIM_GPS_USED": i32 = 10, [0, 50], "", "Satellites used; fewer than 4 is no fix.";
    sim_gps_p_noise "SIM_GPS_P_NOISE": f64 = 0.0246, [0.0, 50.0], "m", "GPS horizontal position noise, stationary standard deviation (PX4 SensorGpsSim's Gauss-Markov figures).";
    sim_gps_pz_noise "SIM_GPS_PZ_NOISE": f64 = 0.0369, [0.0, 50.0], "m", "GPS vertical position noise, stationary standard deviation.";
    sim_gps_p_tau "SIM_GPS_P_TAU": f64 = 0.455, [0.0, 1000.0], "s", "Correlation time of the GPS position noise (0 = white).";
    sim_gps_v_noise "SIM_GPS_V_NOISE": f64 = 0.0238, [0.0, 10.0], "m/s", "GPS horizontal velocity noise, stationary standard deviation.";
    sim_gps_vz_noise "SIM_GPS_VZ_NOISE": f64 = 0.0285, [0.0, 10.0], "m/s", "GPS vertical velocity noise, stationary standard deviation.";
    sim_gps_v_tau "SIM_GPS_V_TAU": f64 = 0.203, [0.0, 1000.0], "s", "Correlation time of the GPS velocity noise (0 = white).";
    sim_gps_eph "SIM_GPS_EPH": f64 = 0.9, [0.01, 100.0], "m", "Horizontal accuracy the GPS reports with a fix (PX4 SensorGpsSim: 0.9).";
    sim_gps_epv "SIM_GPS_EPV": f64 = 1.78, [0.01, 100.0], "m", "Vertical accuracy the GPS reports with a fix (PX4 SensorGpsSim: 1.78).";

    // --- The estimator (PX4's EKF2 names and defaults; see docs/estimator.md) ---
    ekf2_en "EKF2_EN": i32 = 0, [0, 1], "", "1 = the vehicle flies on the EKF's estimate from its simulated sensors (PX4 SITL); 0 = on the plant's truth, as the paper assumes (the default until the client suites are adapted to the estimate). This and the other SIM_ sensor and EKF2_ parameters take effect at reboot.";
    ekf2_predict_us "EKF2_PREDICT_US": i32 = 10000, [1000, 20000], "us", "Target interval of the EKF prediction on the down-sampled IMU (100 Hz).";
    ekf2_gyr_noise "EKF2_GYR_NOISE": f64 = 0.015, [0.0001, 0.1], "rad/s", "Rate gyro noise the covariance prediction assumes.";
    ekf2_acc_noise "EKF2_ACC_NOISE": f64 = 0.35, [0.01, 1.0], "m/s^2", "Accelerometer noise the covariance prediction assumes.";
    ekf2_gyr_b_noise "EKF2_GYR_B_NOISE": f64 = 0.001, [0.0, 0.01], "rad/s^2", "Process noise of the gyro bias.";
    ekf2_acc_b_noise "EKF2_ACC_B_NOISE": f64 = 0.003, [0.0, 0.01], "m/s^3", "Process noise of the accelerometer bias.";
    ekf2_angerr_init "EKF2_ANGERR_INIT": f64 = 0.1, [0.001, 0.5], "rad", "Initial attitude uncertainty (1 SD).";
    ekf2_gbias_init "EKF2_GBIAS_INIT": f64 = 0.1, [0.0, 0.2], "rad/s", "Initial gyro bias uncertainty (1 SD).";
    ekf2_abias_init "EKF2_ABIAS_INIT": f64 = 0.2, [0.0, 0.5], "m/s^2", "Initial accelerometer bias uncertainty (1 SD).";
    ekf2_gps_ctrl "EKF2_GPS_CTRL": i32 = 7, [0, 7], "", "GPS fusion, a bitmask: 1 horizontal position, 2 altitude, 4 3D velocity.";
    ekf2_gps_p_noise "EKF2_GPS_P_NOISE": f64 = 0.5, [0.01, 10.0], "m", "GPS position noise floor (the reported accuracy is used when larger).";
    ekf2_gps_v_noise "EKF2_GPS_V_NOISE": f64 = 0.3, [0.01, 5.0], "m/s", "GPS velocity noise floor (the reported speed accuracy is used when larger).";
    ekf2_gps_p_gate "EKF2_GPS_P_GATE": f64 = 5.0, [1.0, 100.0], "SD", "Gate of the GPS position innovation test.";
    ekf2_gps_v_gate "EKF2_GPS_V_GATE": f64 = 5.0, [1.0, 100.0], "SD", "Gate of the GPS velocity innovation test.";
    ekf2_gps_delay "EKF2_GPS_DELAY": f64 = 110.0, [0.0, 300.0], "ms", "GPS measurement delay relative to the IMU.";
    ekf2_baro_ctrl "EKF2_BARO_CTRL": i32 = 1, [0, 1], "", "Fuse barometric height.";
    ekf2_baro_noise "EKF2_BARO_NOISE": f64 = 3.5, [0.01, 15.0], "m", "Barometric height noise.";
    ekf2_baro_gate "EKF2_BARO_GATE": f64 = 5.0, [1.0, 100.0], "SD", "Gate of the barometric and GPS height innovation tests.";
    ekf2_head_noise "EKF2_HEAD_NOISE": f64 = 0.3, [0.01, 1.0], "rad", "Magnetic heading noise.";
    ekf2_hdg_gate "EKF2_HDG_GATE": f64 = 2.6, [1.0, 100.0], "SD", "Gate of the magnetic heading innovation test.";
    ekf2_hgt_ref "EKF2_HGT_REF": i32 = 1, [0, 1], "", "Height reference: 0 barometer, 1 GPS (the other is fused with a bias, and takes over when the reference is lost).";
    ekf2_noaid_tout "EKF2_NOAID_TOUT": i32 = 5000000, [500000, 10000000], "us", "Longest inertial dead reckoning before a held position is fused; also how long a rejected source is tolerated before a reset to it.";
    ekf2_noaid_noise "EKF2_NOAID_NOISE": f64 = 10.0, [0.5, 50.0], "m", "Noise of the held position fused in the air without aiding.";
    ekf2_req_eph "EKF2_REQ_EPH": f64 = 3.0, [2.0, 100.0], "m", "GPS check: largest horizontal accuracy.";
    ekf2_req_epv "EKF2_REQ_EPV": f64 = 5.0, [2.0, 100.0], "m", "GPS check: largest vertical accuracy.";
    ekf2_req_sacc "EKF2_REQ_SACC": f64 = 0.5, [0.5, 5.0], "m/s", "GPS check: largest speed accuracy.";
    ekf2_req_nsats "EKF2_REQ_NSATS": i32 = 6, [4, 12], "", "GPS check: fewest satellites.";
    ekf2_req_gps_h "EKF2_REQ_GPS_H": f64 = 10.0, [0.1, 300.0], "s", "How long the GPS checks must pass before GPS is used.";
}
