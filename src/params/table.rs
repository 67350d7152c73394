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
    failure_en "SYS_FAILURE_EN": i32 = 0, [0, 1], "", "Allow MAV_CMD_INJECT_FAILURE (motor off, GPS off, plate stuck); 0 denies it.";
    fd_fail_r "FD_FAIL_R": f64 = 60.0, [0.0, 180.0], "deg", "Roll beyond which the failure detector reports an attitude failure (0 = off).";
    fd_fail_p "FD_FAIL_P": f64 = 60.0, [0.0, 180.0], "deg", "Pitch beyond which the failure detector reports an attitude failure (0 = off).";
    act_fail_act "COM_ACT_FAIL_ACT": i32 = 4, [0, 4], "", "Motor failure in flight: 0 warn only, 1 hold, 2 land, 3 return, 4 terminate (a '+' quadrotor cannot fly on three rotors; PX4's default is 0).";
    fd_act_en "FD_ACT_EN": i32 = 1, [0, 1], "", "Attitude failure in flight (not ACRO): 1 terminates the flight (motors off), 0 only reports it.";
}
