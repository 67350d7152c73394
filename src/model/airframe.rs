//! The airframe as constants in SI units: masses, inertias, motor table, plate travel.
//!
//! Built from the parameter set once (and again when parameters change), so the hot path
//! never looks a parameter up by name.

use crate::params::ParamSet;
use nalgebra::{Matrix3, Vector2, Vector3};

/// Mass properties, motor layout and limits of the vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct Airframe {
    /// Gravitational acceleration, m/s².
    pub gravity_mps2: f64,
    /// Shell mass, kg.
    pub mass_shell_kg: f64,
    /// EP1 and EP2 masses, kg.
    pub mass_plate_kg: [f64; 2],
    /// Shell inertia about its centre, FRD diagonal, kg·m².
    pub inertia_shell: Vector3<f64>,
    /// EP1 and EP2 inertia about their own centres, FRD diagonal, kg·m².
    pub inertia_plate: [Vector3<f64>; 2],
    /// Motor positions in the body frame (FRD, m): 1 front, 2 right, 3 rear, 4 left.
    pub motor_pos_frd: [Vector3<f64>; 4],
    /// Spin of each motor seen from above: +1 clockwise (1 and 3), −1 counter-clockwise.
    pub motor_spin: [f64; 4],
    /// Yaw reaction torque per newton of thrust, d/b, m.
    pub yaw_per_thrust_m: f64,
    /// Thrust factor b (thrust = b·n², n in rev/s), N·s².
    pub thrust_factor: f64,
    /// Smallest and largest thrust of one motor, N.
    pub thrust_min_n: f64,
    /// Largest thrust of one motor, N.
    pub thrust_max_n: f64,
    /// Plate travel to each stop, m.
    pub plate_travel_m: f64,
}

/// Plant options beyond the paper's model; all off by default.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelOptions {
    /// First-order motor time constant, s (0 = instantaneous).
    pub motor_tau_s: f64,
    /// Linear drag per unit mass on the air-relative velocity, 1/s.
    pub drag_lin_per_s: f64,
    /// Constant wind, NED, m/s.
    pub wind_ned: Vector3<f64>,
    /// Gust standard deviation per axis, m/s.
    pub gust_std_mps: f64,
    /// Gust correlation time, s.
    pub gust_tau_s: f64,
    /// Seed of the gust noise.
    pub seed: u64,
    /// Rotor inertia for the gyroscopic term, kg·m² (0 = off).
    pub rotor_inertia: f64,
}

impl Default for ModelOptions {
    fn default() -> Self {
        ModelOptions::from_params(&ParamSet::default())
    }
}

impl ModelOptions {
    /// Options from the `SIM_*` parameters.
    pub fn from_params(p: &ParamSet) -> ModelOptions {
        ModelOptions {
            motor_tau_s: p.motor_tau,
            drag_lin_per_s: p.drag_lin,
            wind_ned: Vector3::new(p.wind_n, p.wind_e, p.wind_d),
            gust_std_mps: p.gust_std,
            gust_tau_s: p.gust_tau,
            seed: p.seed as u64,
            rotor_inertia: p.rotor_j,
        }
    }
}

impl Default for Airframe {
    fn default() -> Self {
        Airframe::from_params(&ParamSet::default())
    }
}

impl Airframe {
    /// The airframe described by the `SV_*` parameters.
    pub fn from_params(p: &ParamSet) -> Airframe {
        let l = p.arm_length;
        Airframe {
            gravity_mps2: p.gravity,
            mass_shell_kg: p.mass_shell,
            mass_plate_kg: [p.mass_ep1, p.mass_ep2],
            inertia_shell: Vector3::new(p.i_shell_xx, p.i_shell_yy, p.i_shell_zz),
            inertia_plate: [
                Vector3::new(p.i_ep1_xx, p.i_ep1_yy, p.i_ep1_zz),
                Vector3::new(p.i_ep2_xx, p.i_ep2_yy, p.i_ep2_zz),
            ],
            motor_pos_frd: [
                Vector3::new(l, 0.0, 0.0),
                Vector3::new(0.0, l, 0.0),
                Vector3::new(-l, 0.0, 0.0),
                Vector3::new(0.0, -l, 0.0),
            ],
            motor_spin: [1.0, -1.0, 1.0, -1.0],
            yaw_per_thrust_m: p.drag_factor / p.thrust_factor,
            thrust_factor: p.thrust_factor,
            thrust_min_n: p.thrust_min,
            thrust_max_n: p.thrust_max.max(p.thrust_min),
            plate_travel_m: p.plate_travel,
        }
    }

    /// Whole-vehicle mass, kg.
    pub fn total_mass_kg(&self) -> f64 {
        self.mass_shell_kg + self.mass_plate_kg[0] + self.mass_plate_kg[1]
    }

    /// Per-motor thrust that holds a level hover with the plates retracted, N.
    pub fn hover_thrust_n(&self) -> f64 {
        self.total_mass_kg() * self.gravity_mps2 / 4.0
    }

    /// Position of each plate's centre in the body frame for plate positions `r`, m.
    pub fn plate_centres_frd(&self, r: Vector2<f64>) -> [Vector3<f64>; 2] {
        [Vector3::new(0.0, r[0], 0.0), Vector3::new(r[1], 0.0, 0.0)]
    }

    /// Whole-vehicle COM in the body frame: c = (w2·r2, w1·r1, 0) / m.
    pub fn com_frd(&self, r: Vector2<f64>) -> Vector3<f64> {
        let [w1, w2] = self.mass_plate_kg;
        Vector3::new(w2 * r[1], w1 * r[0], 0.0) / self.total_mass_kg()
    }

    /// Whole-vehicle inertia with the plates retracted, FRD diagonal, kg·m².
    pub fn inertia_retracted(&self) -> Vector3<f64> {
        self.inertia_shell + self.inertia_plate[0] + self.inertia_plate[1]
    }

    /// The paper's MOI (eqs 27–29): retracted MOI plus w·r² terms, about the shell centre.
    pub fn inertia_paper(&self, r: Vector2<f64>) -> Vector3<f64> {
        let [w1, w2] = self.mass_plate_kg;
        let (a, b) = (w1 * r[0] * r[0], w2 * r[1] * r[1]);
        self.inertia_retracted() + Vector3::new(a, b, a + b)
    }

    /// Whole-vehicle inertia about the shell centre, by the parallel-axis theorem, kg·m².
    pub fn inertia_about_shell(&self, r: Vector2<f64>) -> Matrix3<f64> {
        let mut j = Matrix3::from_diagonal(&self.inertia_retracted());
        for (rho, w) in self.plate_centres_frd(r).iter().zip(self.mass_plate_kg) {
            j += w * (rho.norm_squared() * Matrix3::identity() - rho * rho.transpose());
        }
        j
    }

    /// Whole-vehicle inertia about its moving COM, kg·m².
    pub fn inertia_about_com(&self, r: Vector2<f64>) -> Matrix3<f64> {
        let c = self.com_frd(r);
        let m = self.total_mass_kg();
        self.inertia_about_shell(r)
            - m * (c.norm_squared() * Matrix3::identity() - c * c.transpose())
    }
}

/// An airframe's mass constants in the form the equations of motion use them, derived once
/// per airframe rather than at every derivative evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct MassConstants {
    /// Whole-vehicle mass m, kg.
    pub mass_kg: f64,
    /// EP1 and EP2 masses w₁, w₂, kg.
    pub plate_kg: [f64; 2],
    /// 1 / m, 1/kg.
    pub inv_mass: f64,
    /// 1 / (m − w_k), 1/kg: the shell's translation once plate k's own row is eliminated.
    pub inv_mass_without_plate: [f64; 2],
    /// w_k / m: how far the COM moves per metre of plate k's travel.
    pub com_per_travel: [f64; 2],
    /// Whole-vehicle inertia with the plates retracted, FRD diagonal, kg·m².
    pub inertia_retracted: Vector3<f64>,
}

impl MassConstants {
    /// The constants of `af`.
    pub fn of(af: &Airframe) -> MassConstants {
        let m = af.total_mass_kg();
        let [w1, w2] = af.mass_plate_kg;
        MassConstants {
            mass_kg: m,
            plate_kg: [w1, w2],
            inv_mass: 1.0 / m,
            inv_mass_without_plate: [1.0 / (m - w1), 1.0 / (m - w2)],
            com_per_travel: [w1 / m, w2 / m],
            inertia_retracted: af.inertia_retracted(),
        }
    }

    /// The paper's MOI diagonal about the shell centre (as [`Airframe::inertia_paper`]). The
    /// plates lie on the body's x and y axes, so this is also the whole inertia about the
    /// shell centre of the multibody model, which has no products of inertia.
    #[inline]
    pub fn inertia_paper(&self, r: Vector2<f64>) -> Vector3<f64> {
        let [w1, w2] = self.plate_kg;
        let (a, b) = (w1 * r[0] * r[0], w2 * r[1] * r[1]);
        self.inertia_retracted + Vector3::new(a, b, a + b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_airframe_matches_the_spec_table() {
        let a = Airframe::default();
        assert!((a.total_mass_kg() - 1.887).abs() < 1e-3);
        let i = a.inertia_retracted();
        assert!((i.x - 1.453e-2).abs() < 1e-5 && (i.y - 1.453e-2).abs() < 1e-5);
        assert!((i.z - 2.884e-2).abs() < 1e-5);
        assert!((a.hover_thrust_n() - 4.63).abs() < 0.01);
    }

    #[test]
    fn paper_inertia_equals_parallel_axis_about_the_shell_centre() {
        let a = Airframe::default();
        let r = Vector2::new(0.1, -0.07);
        let j = a.inertia_about_shell(r);
        assert!((j.diagonal() - a.inertia_paper(r)).norm() < 1e-12);
        // The plates lie on different axes, so the products of inertia vanish.
        assert!(j.m12.abs() < 1e-15 && j.m13.abs() < 1e-15 && j.m23.abs() < 1e-15);
    }
}
