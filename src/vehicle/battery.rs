//! A simple battery: capacity, series cells, and the current the rotors draw.
//!
//! Rotor power follows momentum theory, P = T^1.5 / sqrt(2·ρ·A) per rotor, over a fixed
//! electrical efficiency; the open-circuit voltage falls linearly with the charge used. Only an
//! armed vehicle draws from it: a disarmed one sits on the bench (as PX4's simulated battery
//! does not drain disarmed), so waiting on the ground at a large speed-up, hours of
//! simulation time in seconds of wall time, does not empty it before the flight.

/// Air density for the power model, kg/m³ (the spec's ρ).
const AIR_DENSITY: f64 = 1.255;
/// Propeller disc area for a 0.254 m propeller, m².
const DISC_AREA_M2: f64 = std::f64::consts::PI * 0.127 * 0.127;
/// Motor, controller and propeller efficiency.
const EFFICIENCY: f64 = 0.6;
/// Electronics draw, A.
const AVIONICS_A: f64 = 0.5;

/// Electrical power the four rotors draw at thrusts `thrust_n`, W (momentum theory over the
/// drive's efficiency; a reverse or zero thrust draws nothing).
pub fn rotor_power_w(thrust_n: &[f64; 4]) -> f64 {
    // T^1.5 as T·√T: a square root instead of a call to pow, every step and rotor.
    let per_rotor = (2.0 * AIR_DENSITY * DISC_AREA_M2).sqrt() * EFFICIENCY;
    thrust_n
        .iter()
        .map(|t| {
            let t = t.max(0.0);
            t * t.sqrt()
        })
        .sum::<f64>()
        / per_rotor
}

/// Battery state.
#[derive(Clone, Debug, PartialEq)]
pub struct Battery {
    capacity_mah: f64,
    cells: f64,
    v_full: f64,
    v_empty: f64,
    consumed_mah: f64,
    current_a: f64,
}

impl Battery {
    /// A full battery.
    pub fn new(capacity_mah: f64, cells: u32, v_full: f64, v_empty: f64) -> Battery {
        Battery {
            capacity_mah,
            cells: f64::from(cells),
            v_full,
            v_empty,
            consumed_mah: 0.0,
            current_a: 0.0,
        }
    }

    /// Takes new capacity and cell settings, keeping the charge used.
    pub fn reconfigure(&mut self, capacity_mah: f64, cells: u32, v_full: f64, v_empty: f64) {
        self.capacity_mah = capacity_mah;
        self.cells = f64::from(cells);
        self.v_full = v_full;
        self.v_empty = v_empty;
    }

    /// Draws the current for rotor thrusts `thrust_n` over `dt_s`, when `armed`; disarmed, it
    /// draws nothing.
    pub fn step(&mut self, thrust_n: &[f64; 4], dt_s: f64, armed: bool) {
        if !armed {
            self.current_a = 0.0;
            return;
        }
        let power_w = rotor_power_w(thrust_n);
        self.current_a = AVIONICS_A + power_w / self.voltage_v().max(1.0);
        self.consumed_mah =
            (self.consumed_mah + self.current_a * dt_s / 3.6).min(self.capacity_mah);
    }

    /// Fraction of charge left, 0…1.
    pub fn remaining(&self) -> f64 {
        (1.0 - self.consumed_mah / self.capacity_mah).clamp(0.0, 1.0)
    }

    /// Pack voltage, V.
    pub fn voltage_v(&self) -> f64 {
        self.cells * (self.v_empty + (self.v_full - self.v_empty) * self.remaining())
    }

    /// Cell voltage, V.
    pub fn cell_voltage_v(&self) -> f64 {
        self.voltage_v() / self.cells
    }

    /// Number of cells.
    pub fn cells(&self) -> u32 {
        self.cells as u32
    }

    /// Current drawn, A.
    pub fn current_a(&self) -> f64 {
        self.current_a
    }

    /// Charge used, mAh.
    pub fn consumed_mah(&self) -> f64 {
        self.consumed_mah
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_current_is_the_momentum_theory_power_over_the_pack_voltage() {
        let mut b = Battery::new(5000.0, 4, 4.2, 3.5);
        // A reverse thrust (a failed or idle motor's command) draws nothing.
        let thrust = [0.5, 4.63, 12.0, -1.0];
        let volts = b.voltage_v();
        b.step(&thrust, 1e-3, true);
        let power: f64 = thrust.iter().map(|t| t.max(0.0).powf(1.5)).sum::<f64>()
            / (2.0 * AIR_DENSITY * DISC_AREA_M2).sqrt()
            / EFFICIENCY;
        let expected = AVIONICS_A + power / volts;
        assert!(
            (b.current_a() - expected).abs() < 1e-13 * expected,
            "{} A against {expected} A",
            b.current_a()
        );
    }

    #[test]
    fn hover_drains_a_5000_mah_pack_in_tens_of_minutes() {
        let mut b = Battery::new(5000.0, 4, 4.2, 3.5);
        assert!((b.voltage_v() - 16.8).abs() < 1e-12);
        let mut minutes = 0;
        while b.remaining() > 0.0 && minutes < 600 {
            for _ in 0..60 {
                b.step(&[4.63; 4], 1.0, true);
            }
            minutes += 1;
        }
        assert!((15..40).contains(&minutes), "{minutes} min");
        assert!((b.voltage_v() - 14.0).abs() < 1e-9);
    }

    #[test]
    fn a_disarmed_vehicle_draws_nothing_however_long_it_waits() {
        let mut b = Battery::new(5000.0, 4, 4.2, 3.5);
        // Ten hours on the ground: ten seconds of wall time at 3,600x.
        for _ in 0..36_000 {
            b.step(&[0.0; 4], 1.0, false);
        }
        assert_eq!((b.remaining(), b.current_a()), (1.0, 0.0));
        b.step(&[0.0; 4], 1.0, true);
        assert_eq!(b.current_a(), AVIONICS_A, "armed, the electronics draw");
    }
}
