//! The system commands: motor and actuator tests, the plates, failure injection, reboots
//! and parameter storage.

use super::{Context, Decision, Reply, Request};
use crate::mavlink::dialect::{
    self, ActuatorOutputFunction, FailureType, MavResult, MotorTestThrottleType,
};
use crate::mavlink::param;
use crate::mavlink::units;
use crate::vehicle::{Autopilot, Command};

/// A motor test of motor `instance` (1-based) at `fraction` of full thrust (NaN stops every
/// test) for `timeout_s`.
fn motor_test_of(instance: f32, fraction: f64, timeout_s: f32) -> Decision {
    if fraction.is_nan() {
        return Decision::Run(Command::MotorTest {
            motor: 0,
            fraction: None,
            duration_s: 0.0,
        });
    }
    let motor_ok =
        instance.is_finite() && (1.0..=255.0).contains(&instance) && instance.fract() == 0.0;
    if !(motor_ok && timeout_s.is_finite()) || fraction.is_infinite() {
        return Decision::Refuse(format!(
            "Motor test denied: motor {instance} for {timeout_s} s is not valid"
        ));
    }
    Decision::Run(Command::MotorTest {
        motor: instance as usize - 1,
        fraction: Some(fraction),
        duration_s: f64::from(timeout_s),
    })
}

/// DO_MOTOR_TEST: param1 the motor, param2 the throttle type (percent only), param3 the
/// throttle, param4 the timeout.
pub fn motor_test(req: &Request, _: &Autopilot) -> Decision {
    use dialect::num_traits::FromPrimitive;
    let p = req.p;
    if MotorTestThrottleType::from_f32(p[1])
        != Some(MotorTestThrottleType::MOTOR_TEST_THROTTLE_PERCENT)
    {
        return Decision::Unsupported(format!(
            "Motor test: throttle type {} is not supported (percent)",
            p[1]
        ));
    }
    motor_test_of(p[0], f64::from(p[2]) / 100.0, p[3])
}

/// ACTUATOR_TEST: param5 the output function (MOTOR1 … MOTOR16 are motors 1 … 16), param1
/// the value, param2 the timeout.
pub fn actuator_test(req: &Request, _: &Autopilot) -> Decision {
    let first = ActuatorOutputFunction::ACTUATOR_OUTPUT_FUNCTION_MOTOR1 as u32 as f64;
    let last = ActuatorOutputFunction::ACTUATOR_OUTPUT_FUNCTION_MOTOR16 as u32 as f64;
    if !(first..=last).contains(&req.p5) || req.p5.fract() != 0.0 {
        return Decision::Unsupported(format!(
            "Actuator test: output function {} is not a motor",
            req.p5
        ));
    }
    // PX4's actuator_test: for a motor 0 is the least thrust and 1 the most; a negative
    // value or NaN stops it.
    let value = f64::from(req.p[0]);
    let fraction = if value.is_nan() || value < 0.0 {
        f64::NAN
    } else {
        value
    };
    motor_test_of((req.p5 - first + 1.0) as f32, fraction, req.p[1])
}

/// DO_SET_PLATES: param1/param2 the plates' setpoints, param3 the PLATE_MODE (NaN keeps each).
pub fn set_plates(req: &Request, _: &Autopilot) -> Decision {
    let p = req.p;
    let mode = if p[2].is_nan() {
        None
    } else {
        match units::plate_mode(p[2]) {
            Ok(m) => Some(m),
            Err(e) => return Decision::Refuse(format!("Plates denied: {e}")),
        }
    };
    // NaN keeps a setpoint; infinities are refused by the autopilot.
    let keep_or = |v: f32| (!v.is_nan()).then_some(f64::from(v));
    Decision::Run(Command::SetPlates {
        ep1_m: keep_or(p[0]),
        ep2_m: keep_or(p[1]),
        mode,
    })
}

/// INJECT_FAILURE: param1 the unit, param2 the type, param3 the instance (0 = all).
pub fn inject_failure(req: &Request, _: &Autopilot) -> Decision {
    match failure_of(req.p) {
        Ok(cmd) => Decision::Run(cmd),
        Err(text) => Decision::Unsupported(text),
    }
}

/// MAV_CMD_INJECT_FAILURE's unit (param1), type (param2) and instance (param3, 0 = all) as
/// a command, or why the vehicle cannot simulate it.
fn failure_of(p: [f32; 4]) -> Result<Command, String> {
    use crate::vehicle::{FailureKind, FailureUnit};
    use dialect::num_traits::FromPrimitive;
    let instance = p[2];
    if !(0.0..=255.0).contains(&instance) || instance.fract() != 0.0 {
        return Err(format!(
            "Failure injection: instance {instance} is not a number 0…255"
        ));
    }
    let instance = instance as u8;
    // The numbers are the dialect's (common.xml's FAILURE_UNIT and FAILURE_TYPE, and
    // svquad.xml's plate unit), read from the enums rather than written again here.
    let whole = |v: f32| (v >= 0.0 && v.fract() == 0.0 && v <= 255.0).then_some(v as u32);
    let unit = match whole(p[0]).and_then(dialect::FailureUnit::from_u32) {
        Some(dialect::FailureUnit::FAILURE_UNIT_SENSOR_GYRO) => FailureUnit::Gyro,
        Some(dialect::FailureUnit::FAILURE_UNIT_SENSOR_ACCEL) => FailureUnit::Accel,
        Some(dialect::FailureUnit::FAILURE_UNIT_SENSOR_MAG) => FailureUnit::Mag,
        Some(dialect::FailureUnit::FAILURE_UNIT_SENSOR_BARO) => FailureUnit::Baro,
        Some(dialect::FailureUnit::FAILURE_UNIT_SENSOR_GPS) => FailureUnit::Gps,
        Some(dialect::FailureUnit::FAILURE_UNIT_SYSTEM_MOTOR) => FailureUnit::Motor(instance),
        Some(dialect::FailureUnit::FAILURE_UNIT_SVQUAD_PLATE) => FailureUnit::Plate(instance),
        _ => return Err(format!("Failure injection: unit {} is not simulated", p[0])),
    };
    let kind = match whole(p[1]).and_then(FailureType::from_u32) {
        Some(FailureType::FAILURE_TYPE_OK) => FailureKind::Ok,
        Some(FailureType::FAILURE_TYPE_OFF) => FailureKind::Off,
        Some(FailureType::FAILURE_TYPE_STUCK) => FailureKind::Stuck,
        Some(FailureType::FAILURE_TYPE_GARBAGE) => FailureKind::Garbage,
        Some(FailureType::FAILURE_TYPE_WRONG) => FailureKind::Wrong,
        Some(FailureType::FAILURE_TYPE_SLOW) => FailureKind::Slow,
        Some(FailureType::FAILURE_TYPE_DELAYED) => FailureKind::Delayed,
        Some(FailureType::FAILURE_TYPE_INTERMITTENT) => FailureKind::Intermittent,
        Some(FailureType::FAILURE_TYPE_DRIFT) => FailureKind::Drift,
        _ => return Err(format!("Failure injection: type {} is not simulated", p[1])),
    };
    Ok(Command::InjectFailure { unit, kind })
}

/// PREFLIGHT_REBOOT_SHUTDOWN: param1 0 asks nothing of the autopilot (PX4 accepts it), 1
/// reboots it; shutting down and the bootloader have nothing to simulate.
pub fn reboot_shutdown(req: &Request, _: &Autopilot) -> Decision {
    let p = req.p;
    match p[0] {
        // param2 asks the same of an onboard computer, which this vehicle does not have.
        0.0 if [1.0, 2.0, 3.0].contains(&p[1]) => {
            Decision::Answer(MavResult::MAV_RESULT_UNSUPPORTED)
        }
        0.0 => Decision::Answer(MavResult::MAV_RESULT_ACCEPTED),
        1.0 => Decision::Run(Command::Reboot),
        _ => Decision::Answer(MavResult::MAV_RESULT_UNSUPPORTED),
    }
}

/// PREFLIGHT_STORAGE: the parameter service's.
pub fn storage(ctx: &mut Context<'_>, req: &Request) -> Reply {
    let (result, then) = param::storage_command(ctx.ap, ctx.params, req.p[0]);
    Reply { result, then }
}

#[cfg(test)]
mod tests {
    use super::super::client::{acks, command4, node, send};
    use crate::mavlink::dialect::{MavCmd, MavResult};

    #[test]
    fn no_onboard_computer_can_be_rebooted_and_asking_nothing_is_accepted() {
        let mut n = node();
        for (p2, result) in [
            (1.0, MavResult::MAV_RESULT_UNSUPPORTED),
            (3.0, MavResult::MAV_RESULT_UNSUPPORTED),
            (0.0, MavResult::MAV_RESULT_ACCEPTED),
        ] {
            send(
                &mut n,
                command4(
                    MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
                    [0.0, p2, 0.0, 0.0],
                ),
            );
            assert_eq!(acks(&mut n)[0].result, result, "param2 = {p2}");
        }
    }

    #[test]
    fn a_plate_mode_that_is_no_plate_mode_is_denied_and_nan_keeps_the_mode() {
        let mut n = node();
        let plates = |mode: f32| command4(MavCmd::MAV_CMD_DO_SET_PLATES, [0.0, 0.0, mode, 0.0]);
        for (mode, result) in [
            (3.0, MavResult::MAV_RESULT_DENIED),
            (0.5, MavResult::MAV_RESULT_DENIED),
            (f32::NAN, MavResult::MAV_RESULT_ACCEPTED),
            (1.0, MavResult::MAV_RESULT_ACCEPTED),
        ] {
            send(&mut n, plates(mode));
            assert_eq!(acks(&mut n)[0].result, result, "mode {mode}");
        }
    }
}
