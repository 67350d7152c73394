//! The '+' mixer of the paper's eq 56, written for FRD and motors 1 front, 2 right, 3 rear,
//! 4 left (1 and 3 clockwise).

/// Motor thrusts from collective U1 and the roll, pitch, yaw corrections U2..U4, each clamped
/// to `[min, max]`: T1 = U1 + U3 − U4, T2 = U1 − U2 + U4, T3 = U1 − U3 − U4, T4 = U1 + U2 + U4.
pub fn mix(u1: f64, u2: f64, u3: f64, u4: f64, min: f64, max: f64) -> [f64; 4] {
    [u1 + u3 - u4, u1 - u2 + u4, u1 - u3 - u4, u1 + u2 + u4].map(|t| t.clamp(min, max))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positive_roll_command_lifts_the_left_motor() {
        let t = mix(5.0, 1.0, 0.0, 0.0, 0.0, 12.0);
        assert!(t[3] > t[1] && t[0] == t[2]);
    }

    #[test]
    fn positive_pitch_command_lifts_the_front_motor() {
        let t = mix(5.0, 0.0, 1.0, 0.0, 0.0, 12.0);
        assert!(t[0] > t[2] && t[1] == t[3]);
    }

    #[test]
    fn outputs_are_clamped_to_the_motor_range() {
        assert_eq!(mix(11.0, 0.0, 3.0, 0.0, 0.0, 12.0), [12.0, 11.0, 8.0, 11.0]);
        assert_eq!(mix(0.5, 0.0, 0.0, 1.0, 0.0, 12.0), [0.0, 1.5, 0.0, 1.5]);
    }
}
