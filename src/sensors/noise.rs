//! Seeded noise for the sensors: one generator per sensor channel, white Gaussian samples and
//! first-order Gauss–Markov processes advanced exactly on their own step.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The streams of `SIM_SEED` the sensors draw from: the gusts (model::env) use stream 0.
pub(crate) mod stream {
    pub const GYRO: u64 = 1;
    pub const ACCEL: u64 = 2;
    pub const BARO: u64 = 3;
    pub const MAG: u64 = 4;
    pub const GPS: u64 = 5;
}

/// A generator of its own for one sensor channel.
#[derive(Clone, Debug)]
pub(crate) struct Noise(ChaCha8Rng);

impl Noise {
    /// Stream `stream` of seed `seed`.
    pub(crate) fn new(seed: u64, stream: u64) -> Noise {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Noise(rng)
    }

    /// One standard normal sample.
    #[inline]
    pub(crate) fn gauss(&mut self) -> f64 {
        StandardNormal.sample(&mut self.0)
    }

    /// Three independent normal samples of standard deviation `std`.
    #[inline]
    pub(crate) fn gauss3(&mut self, std: f64) -> Vector3<f64> {
        Vector3::new(self.gauss(), self.gauss(), self.gauss()) * std
    }
}

/// A first-order Gauss–Markov process of stationary standard deviation `std` and correlation
/// time `tau_s`, stepped every `dt_s`: x ← a·x + std·√(1−a²)·w with a = e^(−dt/τ), exact at
/// any step (τ = 0 makes it white).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct GaussMarkov {
    a: f64,
    drive: f64,
}

impl GaussMarkov {
    pub(crate) fn new(std: f64, tau_s: f64, dt_s: f64) -> GaussMarkov {
        let a = if tau_s > 0.0 {
            (-dt_s / tau_s).exp()
        } else {
            0.0
        };
        GaussMarkov {
            a,
            drive: std * (1.0 - a * a).sqrt(),
        }
    }

    /// The next value after `x`.
    #[inline]
    pub(crate) fn next(&self, x: f64, noise: &mut Noise) -> f64 {
        self.a * x + self.drive * noise.gauss()
    }
}
