//! MAV_CMD_PREFLIGHT_CALIBRATION: which calibration a request asks for, read in the order
//! PX4's commander reads its parameters (param1 gyro, param2 magnetometer, param3 barometer,
//! param4 RC, param5 accelerometer or level horizon, param6 airspeed, param7 ESC), every
//! parameter 0 being a cancel. The procedures themselves are the vehicle's
//! ([`crate::vehicle::CalibrationRequest`]).

use super::{Decision, Request};
use crate::vehicle::{Autopilot, CalibrationKind, CalibrationRequest, Command};

/// A parameter as PX4 reads it, `(int)param`: NaN ("unset") and infinities count as 0.
fn int(v: f64) -> i64 {
    if v.is_finite() { v as i64 } else { 0 }
}

/// PREFLIGHT_CALIBRATION: gyro (param1 = 1), magnetometer (param2 = 1), accelerometer
/// (param5 = 1) and level horizon (param5 = 2) run; all parameters 0 cancel; the calibrations
/// of sensors svquad does not simulate, or that PX4 SITL does not run, are unsupported.
pub fn preflight_calibration(req: &Request, _: &Autopilot) -> Decision {
    let p = [
        int(f64::from(req.p[0])),
        int(f64::from(req.p[1])),
        int(f64::from(req.p[2])),
        int(f64::from(req.p[3])),
        int(req.p5),
        int(req.p6),
        int(f64::from(req.p7)),
    ];
    let start = |kind| Decision::Run(Command::Calibrate(CalibrationRequest::Start(kind)));
    // PX4_CALIBRATION_TEMPERATURE_CALIBRATION in param1, param5 or param7.
    const TEMPERATURE: i64 = 3;
    match p {
        [1, ..] => start(CalibrationKind::Gyro),
        [TEMPERATURE, ..] | [_, _, _, _, TEMPERATURE, _, _] | [.., TEMPERATURE] => {
            Decision::Unsupported("Temperature calibration is not simulated".into())
        }
        [_, 1, ..] => start(CalibrationKind::Mag),
        [_, 2, ..] => {
            Decision::Unsupported("Quick magnetometer calibration is not simulated".into())
        }
        [_, _, 1, ..] => Decision::Unsupported("Barometer calibration is not simulated".into()),
        [_, _, _, 1 | 2, ..] => Decision::Unsupported("RC calibration is not simulated".into()),
        [_, _, _, _, 1, _, _] => start(CalibrationKind::Accel),
        [_, _, _, _, 2, _, _] => start(CalibrationKind::Level),
        [_, _, _, _, 4, _, _] => {
            Decision::Unsupported("Quick accelerometer calibration is not simulated".into())
        }
        [_, _, _, _, _, 1 | 2, _] => {
            Decision::Unsupported("Airspeed calibration denied: no airspeed sensor".into())
        }
        [.., 1] => Decision::Unsupported("ESC calibration is not simulated".into()),
        [0, 0, 0, 0, 0, 0, _] => Decision::Run(Command::Calibrate(CalibrationRequest::Cancel)),
        _ => Decision::Unsupported(format!("Calibration {p:?} is not one PX4 runs")),
    }
}

#[cfg(test)]
mod tests {
    use crate::mavlink::command::client::{acks, command, node, send};
    use crate::mavlink::dialect::{MavCmd, MavMessage, MavResult};
    use crate::mavlink::{Node, Outgoing};

    const CAL: MavCmd = MavCmd::MAV_CMD_PREFLIGHT_CALIBRATION;

    fn texts(n: &mut Node) -> Vec<String> {
        n.drain()
            .filter_map(|q| match q.item {
                Outgoing::Msg(MavMessage::STATUSTEXT(s)) => Some(s.text.to_str().ok()?.to_string()),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn a_gyro_calibration_is_accepted_and_sets_the_offsets_the_samples_then_lose() {
        let params = crate::params::ParamSet {
            ekf2_en: 1,
            ..crate::params::ParamSet::default()
        };
        let mut n = crate::mavlink::test_node(params, 1);
        send(
            &mut n,
            command(CAL, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], (1, 1)),
        );
        let mut acked = Vec::new();
        let mut said = Vec::new();
        for q in n.drain() {
            match q.item {
                Outgoing::Msg(MavMessage::COMMAND_ACK(a)) => acked.push(a.result),
                Outgoing::Msg(MavMessage::STATUSTEXT(s)) => {
                    said.push(s.text.to_str().unwrap_or_default().to_string());
                }
                _ => {}
            }
        }
        assert_eq!(acked, [MavResult::MAV_RESULT_ACCEPTED]);
        for _ in 0..2000 {
            n.step();
            said.extend(texts(&mut n));
        }
        assert!(said.contains(&"[cal] calibration started: 2 gyro".to_string()));
        assert!(
            said.contains(&"[cal] calibration done: gyro".to_string()),
            "{said:?}"
        );
        let p = n.autopilot().params();
        let offset = [p.cal_gyro0_xoff, p.cal_gyro0_yoff, p.cal_gyro0_zoff];
        assert!(offset.iter().any(|v| *v != 0.0));
        let sensing = n.autopilot().flight().sensing().unwrap();
        let bias = sensing.sensors.imu.gyro_bias();
        for i in 0..3 {
            // The mean of 250 samples of the resting gyro: its bias, within the noise.
            assert!((offset[i] - bias[i]).abs() < 0.01, "{offset:?} {bias:?}");
        }
        // From now on the estimator gets the raw samples less the offsets.
        loop {
            n.step();
            let s = n.autopilot().flight().sensing().unwrap();
            if let (Some(raw), Some(got)) = (s.raw_imu(), s.samples().imu) {
                let (raw, got) = (raw.gyro_rad_s.unwrap(), got.gyro_rad_s.unwrap());
                for i in 0..3 {
                    assert!((got[i] - (raw[i] - offset[i])).abs() < 1e-12);
                }
                break;
            }
        }
    }

    #[test]
    fn calibration_is_refused_while_armed_and_while_another_runs() {
        let mut n = node();
        send(
            &mut n,
            command(CAL, [0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0], (1, 1)),
        );
        assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_ACCEPTED);
        send(
            &mut n,
            command(CAL, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], (1, 1)),
        );
        assert_eq!(
            acks(&mut n)[0].result,
            MavResult::MAV_RESULT_TEMPORARILY_REJECTED
        );
        for _ in 0..1000 {
            n.step();
        }
        send(
            &mut n,
            command(
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [1.0, 21196.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                (1, 1),
            ),
        );
        assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_ACCEPTED);
        send(
            &mut n,
            command(CAL, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], (1, 1)),
        );
        assert_eq!(
            acks(&mut n)[0].result,
            MavResult::MAV_RESULT_TEMPORARILY_REJECTED
        );
    }

    #[test]
    fn calibrations_svquad_does_not_simulate_are_unsupported() {
        let mut n = node();
        send(
            &mut n,
            command(CAL, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0], (1, 1)),
        );
        assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_UNSUPPORTED);
    }
}
