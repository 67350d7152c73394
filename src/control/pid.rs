//! A PID law with its derivative on the measurement and a bounded integral.

/// Proportional, integral and derivative gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// Proportional gain.
    pub p: f64,
    /// Integral gain.
    pub i: f64,
    /// Derivative gain.
    pub d: f64,
}

impl Gains {
    /// Gains from their three values.
    pub const fn new(p: f64, i: f64, d: f64) -> Gains {
        Gains { p, i, d }
    }
}

/// One PID channel. The derivative acts on a rate error supplied by the caller
/// (setpoint rate minus measured rate), so setpoint steps cause no derivative kick.
#[derive(Clone, Debug, PartialEq)]
pub struct Pid {
    gains: Gains,
    integral_limit: f64,
    /// The integral's own bound, `integral_limit / gains.i` (0 when `gains.i` is 0): kept
    /// with the gains, so that an update divides by nothing.
    integral_bound: f64,
    integral: f64,
}

impl Pid {
    /// A PID at rest with `gains` and an integral contribution bounded by `integral_limit`.
    pub fn new(gains: Gains, integral_limit: f64) -> Pid {
        let mut pid = Pid {
            gains,
            integral_limit,
            integral_bound: 0.0,
            integral: 0.0,
        };
        pid.configure(gains, integral_limit);
        pid
    }

    /// Takes new gains and a new bound of the integral term's contribution (in output
    /// units), keeping the integral.
    pub fn configure(&mut self, gains: Gains, integral_limit: f64) {
        self.gains = gains;
        self.integral_limit = integral_limit;
        self.integral_bound = if gains.i == 0.0 {
            0.0
        } else {
            integral_limit / gains.i
        };
    }

    /// The gains in use.
    pub fn gains(&self) -> Gains {
        self.gains
    }

    /// The bound of the integral term's contribution, in output units.
    pub fn integral_limit(&self) -> f64 {
        self.integral_limit
    }

    /// Output for `error` and `rate_error` after accumulating `error·dt` in the integral.
    pub fn update(&mut self, error: f64, rate_error: f64, dt_s: f64) -> f64 {
        self.integrate(error, dt_s);
        self.gains.p * error + self.integral_term() + self.gains.d * rate_error
    }

    /// Accumulates `error·dt` in the integral, keeping its contribution within the limit.
    pub fn integrate(&mut self, error: f64, dt_s: f64) {
        if self.gains.i == 0.0 {
            self.integral = 0.0;
            return;
        }
        let bound = self.integral_bound;
        self.integral = (self.integral + error * dt_s).clamp(-bound, bound);
    }

    /// The integral term's current contribution to the output.
    pub fn integral_term(&self) -> f64 {
        self.gains.i * self.integral
    }

    /// Forgets the integral.
    pub fn reset(&mut self) {
        self.integral = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_is_the_sum_of_the_three_terms() {
        let mut pid = Pid::new(Gains::new(2.0, 1.0, 0.5), 10.0);
        let out = pid.update(1.0, -2.0, 0.1);
        assert!((out - (2.0 + 0.1 - 1.0)).abs() < 1e-12);
    }

    #[test]
    fn integral_contribution_stays_within_its_limit() {
        let mut pid = Pid::new(Gains::new(0.0, 3.0, 0.0), 0.5);
        for _ in 0..1000 {
            pid.update(10.0, 0.0, 0.01);
        }
        assert!((pid.integral_term() - 0.5).abs() < 1e-12);
        pid.reset();
        assert_eq!(pid.integral_term(), 0.0);
    }

    #[test]
    fn new_gains_and_limits_move_the_integrals_bound() {
        let mut pid = Pid::new(Gains::new(0.0, 3.0, 0.0), 0.5);
        pid.configure(Gains::new(0.0, 2.0, 0.0), 1.0);
        for _ in 0..1000 {
            pid.update(-10.0, 0.0, 0.01);
        }
        assert!((pid.integral_term() + 1.0).abs() < 1e-12);
        assert_eq!(pid.integral_limit(), 1.0);
        // No integral gain: nothing accumulates.
        pid.configure(Gains::new(1.0, 0.0, 0.0), 1.0);
        assert_eq!(pid.update(2.0, 0.0, 0.01), 2.0);
        assert_eq!(pid.gains(), Gains::new(1.0, 0.0, 0.0));
    }
}
