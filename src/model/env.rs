//! The air around the vehicle: constant wind plus seeded, first-order filtered gusts.
//!
//! Gusts follow an Ornstein–Uhlenbeck process per axis, advanced exactly once per step from a
//! seeded generator, so the same seed always blows the same gusts.

use super::airframe::ModelOptions;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Wind state: the constant part and the current gust.
#[derive(Clone, Debug)]
pub struct Environment {
    wind_ned: Vector3<f64>,
    gust_std_mps: f64,
    gust_tau_s: f64,
    gust_ned: Vector3<f64>,
    rng: ChaCha8Rng,
}

impl Environment {
    /// Calm air plus the options' wind, gusts starting at zero.
    pub fn new(opts: &ModelOptions) -> Environment {
        Environment {
            wind_ned: opts.wind_ned,
            gust_std_mps: opts.gust_std_mps,
            gust_tau_s: opts.gust_tau_s,
            gust_ned: Vector3::zeros(),
            rng: ChaCha8Rng::seed_from_u64(opts.seed),
        }
    }

    /// Takes new wind settings, keeping the gust state and the noise sequence.
    pub fn reconfigure(&mut self, opts: &ModelOptions) {
        self.wind_ned = opts.wind_ned;
        self.gust_std_mps = opts.gust_std_mps;
        self.gust_tau_s = opts.gust_tau_s;
    }

    /// The wind now (the constant part plus the current gust), NED, m/s.
    #[inline]
    pub fn wind_ned(&self) -> Vector3<f64> {
        self.wind_ned + self.gust_ned
    }

    /// Advances the gusts by `dt_s` and returns the wind for that step, NED, m/s.
    #[inline]
    pub fn step(&mut self, dt_s: f64) -> Vector3<f64> {
        if self.gust_std_mps > 0.0 {
            self.advance_gusts(dt_s);
        }
        self.wind_ned()
    }

    /// One exact step of the gusts' Ornstein–Uhlenbeck process.
    fn advance_gusts(&mut self, dt_s: f64) {
        let a = (-dt_s / self.gust_tau_s).exp();
        let s = self.gust_std_mps * (1.0 - a * a).sqrt();
        for i in 0..3 {
            let n: f64 = StandardNormal.sample(&mut self.rng);
            self.gust_ned[i] = a * self.gust_ned[i] + s * n;
        }
    }
}
