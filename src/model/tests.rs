//! Physics invariants of both plant variants.

use super::*;
use nalgebra::Vector2;

const VARIANTS: [Variant; 2] = [Variant::Paper, Variant::Multibody];

fn plant(variant: Variant, dt: f64) -> Plant {
    Plant::new(Airframe::default(), ModelOptions::default(), variant, dt)
}

fn airborne(variant: Variant, dt: f64) -> Plant {
    let mut p = plant(variant, dt);
    p.place(Vector3::new(0.0, 0.0, -50.0), 0.0);
    p
}

fn run(p: &mut Plant, input: &PlantInput, seconds: f64) {
    let n = (seconds / p.dt_s()).round() as usize;
    for _ in 0..n {
        p.step(input);
    }
}

fn hover_input(p: &Plant) -> PlantInput {
    PlantInput {
        thrust_cmd_n: [p.airframe().hover_thrust_n(); 4],
        plate_force_n: [0.0; 2],
    }
}

#[test]
fn hover_needs_a_quarter_of_the_weight_per_motor() {
    for v in VARIANTS {
        let mut p = airborne(v, 1e-3);
        let hover = p.airframe().hover_thrust_n();
        assert!((hover - 1.887 * 9.81 / 4.0).abs() < 1e-9);
        let input = hover_input(&p);
        run(&mut p, &input, 10.0);
        let s = p.state();
        assert!(
            (s.pos_ned - Vector3::new(0.0, 0.0, -50.0)).norm() < 1e-9,
            "{v:?} {s:?}"
        );
        assert!(s.omega_frd.norm() < 1e-12);
    }
}

#[test]
fn free_fall_matches_half_g_t_squared() {
    for v in VARIANTS {
        let mut p = airborne(v, 1e-3);
        run(&mut p, &PlantInput::default(), 2.0);
        let s = p.state();
        let expected = -50.0 + 0.5 * 9.81 * 4.0;
        assert!(
            (s.pos_ned.z - expected).abs() < 1e-9,
            "{v:?}: {}",
            s.pos_ned.z
        );
        assert!((s.vel_ned.z - 9.81 * 2.0).abs() < 1e-9);
    }
}

#[test]
fn more_or_less_thrust_than_hover_climbs_or_sinks() {
    for v in VARIANTS {
        for (scale, climbs) in [(1.1, true), (0.9, false)] {
            let mut p = airborne(v, 1e-3);
            let mut input = hover_input(&p);
            input.thrust_cmd_n = input.thrust_cmd_n.map(|t| t * scale);
            run(&mut p, &input, 1.0);
            let s = p.state();
            assert_eq!(s.pos_ned.z < -50.0, climbs, "{v:?} x{scale}");
            let (roll, pitch, yaw) = s.euler();
            assert!(roll.abs() < 1e-12 && pitch.abs() < 1e-12 && yaw.abs() < 1e-12);
        }
    }
}

#[test]
fn extending_ep1_shifts_the_com_and_rolls_toward_the_plate_without_yaw() {
    for v in VARIANTS {
        let mut p = airborne(v, 1e-3);
        p.set_plates(Vector2::new(0.1, 0.0));
        let s = p.state();
        let w = p.airframe().mass_plate_kg[0];
        let m = p.airframe().total_mass_kg();
        assert!((s.com_frd - Vector3::new(0.0, w * 0.1 / m, 0.0)).norm() < 1e-15);
        let input = hover_input(&p);
        run(&mut p, &input, 0.2);
        let (roll, pitch, yaw) = p.state().euler();
        assert!(roll > 1e-3, "{v:?}: roll {roll}");
        assert!(
            pitch.abs() < 1e-9 && yaw.abs() < 1e-9,
            "{v:?}: {pitch} {yaw}"
        );
    }
}

#[test]
fn extending_ep2_forward_pitches_nose_down_without_yaw() {
    for v in VARIANTS {
        let mut p = airborne(v, 1e-3);
        p.set_plates(Vector2::new(0.0, 0.1));
        let s = p.state();
        let w = p.airframe().mass_plate_kg[1];
        assert!((s.com_frd.x - w * 0.1 / p.airframe().total_mass_kg()).abs() < 1e-15);
        let input = hover_input(&p);
        run(&mut p, &input, 0.2);
        let (roll, pitch, yaw) = p.state().euler();
        assert!(pitch < -1e-3, "{v:?}: pitch {pitch}");
        assert!(roll.abs() < 1e-9 && yaw.abs() < 1e-9);
    }
}

#[test]
fn paper_roll_acceleration_is_the_com_torque_over_the_paper_inertia() {
    let mut p = airborne(Variant::Paper, 1e-4);
    p.set_plates(Vector2::new(0.1, 0.0));
    let af = p.airframe().clone();
    p.step(&hover_input(&p));
    let torque = af.com_frd(Vector2::new(0.1, 0.0)).y * 4.0 * af.hover_thrust_n();
    let expected = torque / af.inertia_paper(Vector2::new(0.1, 0.0)).x;
    let got = p.state().omega_frd.x / 1e-4;
    assert!(
        (got - expected).abs() / expected < 1e-3,
        "{got} vs {expected}"
    );
}

#[test]
fn multibody_plate_motion_leaves_the_system_com_in_place() {
    let opts = ModelOptions::default();
    let af = Airframe {
        gravity_mps2: 0.0,
        ..Airframe::default()
    };
    let mut p = Plant::new(af.clone(), opts, Variant::Multibody, 1e-3);
    p.place(Vector3::new(0.0, 0.0, -10.0), 0.3);
    let com_world = |p: &Plant| {
        let s = p.state();
        s.pos_ned + s.attitude * s.com_frd
    };
    let c0 = com_world(&p);
    let input = PlantInput {
        thrust_cmd_n: [0.0; 4],
        plate_force_n: [0.25, -0.2],
    };
    run(&mut p, &input, 0.5);
    let s = p.state();
    assert!(s.plate_pos_m[0] > 0.05 && s.plate_pos_m[1] < -0.05, "{s:?}");
    let drift = (com_world(&p) - c0).norm();
    assert!(drift < 1e-9, "system COM moved {drift} m");
    // The shell itself moved the other way.
    assert!(s.pos_ned.norm() > 0.01);
}

#[test]
fn multibody_stop_impact_conserves_momentum() {
    let af = Airframe {
        gravity_mps2: 0.0,
        ..Airframe::default()
    };
    let mut p = Plant::new(af, ModelOptions::default(), Variant::Multibody, 1e-3);
    p.place(Vector3::new(0.0, 0.0, -10.0), 0.0);
    let com_world = |p: &Plant| {
        let s = p.state();
        s.pos_ned + s.attitude * s.com_frd
    };
    let c0 = com_world(&p);
    let input = PlantInput {
        thrust_cmd_n: [0.0; 4],
        plate_force_n: [2.0, 0.0],
    };
    run(&mut p, &input, 1.0);
    let s = p.state();
    assert!(s.plate_at_stop[0] && s.plate_vel_mps[0] == 0.0);
    // With the plate pushed against its stop the system is one rigid body at rest again.
    assert!((com_world(&p) - c0).norm() < 1e-6);
}

#[test]
fn plates_stop_at_their_travel() {
    for v in VARIANTS {
        let mut p = airborne(v, 1e-3);
        let mut input = hover_input(&p);
        input.plate_force_n = [5.0, -5.0];
        run(&mut p, &input, 1.0);
        let s = p.state();
        assert_eq!(s.plate_pos_m, Vector2::new(0.15, -0.15), "{v:?}");
        assert_eq!(s.plate_vel_mps, Vector2::zeros());
        assert_eq!(s.plate_at_stop, [true, true]);
    }
}

#[test]
fn variants_agree_while_the_plates_are_still_and_retracted() {
    let mut a = airborne(Variant::Paper, 1e-3);
    let mut b = airborne(Variant::Multibody, 1e-3);
    let input = PlantInput {
        thrust_cmd_n: [4.8, 4.7, 4.5, 4.6],
        plate_force_n: [0.0; 2],
    };
    run(&mut a, &input, 1.0);
    run(&mut b, &input, 1.0);
    let (sa, sb) = (a.state(), b.state());
    assert!((sa.pos_ned - sb.pos_ned).norm() < 1e-9);
    assert!(sa.attitude.angle_to(&sb.attitude) < 1e-9);
}

#[test]
fn rk4_at_1khz_agrees_with_rk4_at_4khz() {
    for v in VARIANTS {
        let mut coarse = airborne(v, 1e-3);
        let mut fine = airborne(v, 2.5e-4);
        for k in 0..700 {
            let t = k as f64 * 1e-3;
            let input = PlantInput {
                thrust_cmd_n: [
                    4.63 + 0.05 * (3.0 * t).cos(),
                    4.63 + 0.04 * (2.0 * t).cos(),
                    4.63,
                    4.63,
                ],
                // Cosine forces keep the plates inside their travel, away from the stops.
                plate_force_n: [0.2 * (4.0 * t).cos(), -0.15 * (3.0 * t).cos()],
            };
            coarse.step(&input);
            for _ in 0..4 {
                fine.step(&input);
            }
        }
        let (a, b) = (coarse.state(), fine.state());
        assert!(
            a.attitude.angle() > 0.05,
            "the input should turn the vehicle"
        );
        assert!(
            (a.pos_ned - b.pos_ned).norm() < 1e-9,
            "{v:?} {}",
            (a.pos_ned - b.pos_ned).norm()
        );
        assert!(a.attitude.angle_to(&b.attitude) < 1e-9, "{v:?}");
        assert!((a.plate_pos_m - b.plate_pos_m).norm() < 1e-9, "{v:?}");
    }
}

#[test]
fn the_ground_holds_the_vehicle_until_thrust_lifts_it() {
    for v in VARIANTS {
        let mut p = plant(v, 1e-3);
        let mut input = hover_input(&p);
        input.thrust_cmd_n = input.thrust_cmd_n.map(|t| t * 0.9);
        run(&mut p, &input, 1.0);
        assert!(p.state().on_ground && p.state().pos_ned.z == 0.0);
        input.thrust_cmd_n = input.thrust_cmd_n.map(|t| t * 1.3);
        run(&mut p, &input, 1.0);
        assert!(!p.state().on_ground && p.state().pos_ned.z < -0.5, "{v:?}");
    }
}

#[test]
fn a_vehicle_resting_on_the_ground_stays_put_in_wind_under_a_yaw_torque_and_while_its_plates_move()
{
    for v in VARIANTS {
        let opts = ModelOptions {
            drag_lin_per_s: 10.0,
            wind_ned: Vector3::new(30.0, -40.0, 0.0),
            ..ModelOptions::default()
        };
        let mut p = Plant::new(Airframe::default(), opts, v, 1e-3);
        p.place(Vector3::new(3.0, -2.0, 0.0), 0.7);
        let resting = p.state().attitude;
        let mut input = hover_input(&p);
        // Half the weight, with more on the counter-clockwise motors: a yaw torque.
        let h = 0.5 * p.airframe().hover_thrust_n();
        input.thrust_cmd_n = [h - 0.5, h + 0.5, h - 0.5, h + 0.5];
        input.plate_force_n = [2.0, -2.0];
        for _ in 0..5_000 {
            p.step(&input);
            let s = p.state();
            assert!(s.on_ground && s.vel_ned.norm() == 0.0, "{v:?}");
            assert_eq!(s.pos_ned, Vector3::new(3.0, -2.0, 0.0), "{v:?}");
            assert!(s.attitude == resting && s.omega_frd.norm() == 0.0, "{v:?}");
        }
        // The plates did move, and thrust still lifts the vehicle off.
        assert!(p.state().plate_at_stop.iter().all(|&b| b), "{v:?}");
        input.thrust_cmd_n = hover_input(&p).thrust_cmd_n.map(|t| t * 1.5);
        run(&mut p, &input, 0.5);
        assert!(!p.state().on_ground, "{v:?}");
    }
}

#[test]
fn on_the_ground_the_plates_slide_in_a_held_shell_and_a_torque_below_the_weight_lifts_nothing() {
    for v in VARIANTS {
        let mut p = plant(v, 1e-3);
        let af = p.airframe().clone();
        // 95 % of the weight, 3 N more of it on the right motor than on the left: a strong
        // roll torque.
        let h = 0.95 * af.hover_thrust_n();
        let mut input = hover_input(&p);
        input.thrust_cmd_n = [h, h + 1.5, h, h - 1.5];
        let force = [0.6, -0.4];
        input.plate_force_n = force;
        let steps = 200;
        for _ in 0..steps {
            p.step(&input);
            assert!(p.state().on_ground, "{v:?}: lifted off");
        }
        // The ground holds the shell, so each plate moves as r̈ = U/w, whichever the model.
        let t = steps as f64 * p.dt_s();
        for (k, f) in force.into_iter().enumerate() {
            let a = f / af.mass_plate_kg[k];
            let (r, rd) = (p.state().plate_pos_m[k], p.state().plate_vel_mps[k]);
            assert!(
                (r - 0.5 * a * t * t).abs() < 1e-12,
                "{v:?}: EP{} at {r}",
                k + 1
            );
            assert!((rd - a * t).abs() < 1e-12, "{v:?}: EP{} at {rd} m/s", k + 1);
        }
    }
}

#[test]
fn the_vehicle_leaves_the_ground_when_the_net_vertical_force_turns_upward() {
    for v in VARIANTS {
        let hover = plant(v, 1e-3).airframe().hover_thrust_n();
        let lifts = |share: f64, opts: ModelOptions| {
            let mut p = Plant::new(Airframe::default(), opts, v, 1e-3);
            let input = PlantInput {
                thrust_cmd_n: [hover * share; 4],
                plate_force_n: [0.0; 2],
            };
            p.step(&input);
            !p.state().on_ground && p.state().pos_ned.z < 0.0
        };
        assert!(!lifts(0.999, ModelOptions::default()), "{v:?}");
        assert!(lifts(1.001, ModelOptions::default()), "{v:?}");
        // Through a linear drag of 1 /s, an updraft of 0.98 m/s pushes up with a tenth of the
        // weight: 90 % of the hover thrust stays down in a weaker one and lifts in a stronger.
        let updraft = |w: f64| ModelOptions {
            drag_lin_per_s: 1.0,
            wind_ned: Vector3::new(0.0, 0.0, -w),
            ..ModelOptions::default()
        };
        assert!(!lifts(0.9, updraft(0.95)), "{v:?}");
        assert!(lifts(0.9, updraft(1.0)), "{v:?}");
    }
}

#[test]
fn a_landing_neither_bounces_nor_sinks() {
    for v in VARIANTS {
        let mut p = plant(v, 1e-3);
        p.place(Vector3::new(0.0, 0.0, -2.0), 0.5);
        let mut input = hover_input(&p);
        input.thrust_cmd_n = input.thrust_cmd_n.map(|t| t * 0.8);
        run(&mut p, &input, 2.0);
        for _ in 0..500 {
            p.step(&input);
            let s = p.state();
            assert!(
                s.on_ground && s.pos_ned.z == 0.0 && s.vel_ned.norm() == 0.0,
                "{v:?}"
            );
        }
        let (_, _, yaw) = p.state().euler();
        assert!((yaw - 0.5).abs() < 1e-9);
    }
}

#[test]
fn opposite_yaw_torques_cancel_and_unequal_ones_turn_the_vehicle() {
    for v in VARIANTS {
        let mut p = airborne(v, 1e-3);
        let h = p.airframe().hover_thrust_n();
        // More thrust on the counter-clockwise motors (2, 4): the body yaws clockwise (+).
        let input = PlantInput {
            thrust_cmd_n: [h - 0.2, h + 0.2, h - 0.2, h + 0.2],
            plate_force_n: [0.0; 2],
        };
        run(&mut p, &input, 0.5);
        let (roll, pitch, yaw) = p.state().euler();
        assert!(
            yaw > 1e-3 && roll.abs() < 1e-9 && pitch.abs() < 1e-9,
            "{v:?}"
        );
    }
}

#[test]
fn same_seed_same_gusts() {
    let mut opts = ModelOptions {
        gust_std_mps: 2.0,
        drag_lin_per_s: 0.3,
        ..ModelOptions::default()
    };
    let mk = |o: &ModelOptions| {
        let mut p = Plant::new(Airframe::default(), o.clone(), Variant::Paper, 1e-3);
        p.place(Vector3::new(0.0, 0.0, -20.0), 0.0);
        let input = hover_input(&p);
        run(&mut p, &input, 2.0);
        p.state().pos_ned
    };
    let a = mk(&opts);
    assert_eq!(a, mk(&opts));
    assert!(a.xy().norm() > 1e-3, "gusts should push the vehicle");
    opts.seed = 7;
    assert_ne!(a, mk(&opts));
}

#[test]
fn motor_lag_is_a_first_order_response_with_its_time_constant() {
    let opts = ModelOptions {
        motor_tau_s: 0.05,
        ..ModelOptions::default()
    };
    let mut p = Plant::new(Airframe::default(), opts, Variant::Paper, 1e-3);
    p.place(Vector3::new(0.0, 0.0, -50.0), 0.0);
    let h = p.airframe().hover_thrust_n();
    let input = PlantInput {
        thrust_cmd_n: [h + 1.0; 4],
        plate_force_n: [0.0; 2],
    };
    run(&mut p, &input, 0.05);
    // After one time constant: 1 − e⁻¹ of the step.
    let t = p.state().thrust_n[0] - h;
    assert!((t - (1.0 - (-1.0f64).exp())).abs() < 1e-9, "{t}");
}

#[test]
fn with_drag_the_wind_carries_the_vehicle_toward_the_wind_speed() {
    for v in VARIANTS {
        let opts = ModelOptions {
            drag_lin_per_s: 0.5,
            wind_ned: Vector3::new(0.0, 3.0, 0.0),
            ..ModelOptions::default()
        };
        // Free plates would slide under the drag's push (multibody) and tip the vehicle over;
        // here they are fixed to the shell (massless) so that only the drag acts.
        let af = Airframe {
            mass_plate_kg: [0.0; 2],
            ..Airframe::default()
        };
        let mut p = Plant::new(af, opts, v, 1e-3);
        p.place(Vector3::new(0.0, 0.0, -50.0), 0.0);
        let input = hover_input(&p);
        run(&mut p, &input, 20.0);
        let s = p.state();
        // Level hover: the only horizontal force is drag on the air-relative velocity.
        assert!((s.vel_ned.y - 3.0).abs() < 0.01, "{v:?} {}", s.vel_ned.y);
        assert!((s.pos_ned.z + 50.0).abs() < 1e-6);
        assert!(s.vel_ned.x.abs() < 1e-9);
    }
}

#[test]
fn the_rotor_gyroscopic_term_turns_the_roll_rate_into_pitch_as_eulers_equations_say() {
    // An axisymmetric airframe (I_xx = I_yy = I) with its plates retracted and still.
    // Clockwise rotors (1, 3) faster than the others give a constant yaw torque τ_z and rotor
    // momentum h along z, and no roll or pitch torque. Euler's equations with h then have
    // r = r₀ + τ_z·t/I_zz and (p, q) turning at Λ = ((I_zz − I)·r + h)/I without changing
    // length: by Φ(t) = ((I_zz − I)·(r₀·t + τ_z·t²/(2·I_zz)) + h·t)/I.
    let (ixy, iz) = (0.03, 0.05);
    let af = Airframe {
        inertia_shell: Vector3::new(ixy, ixy, iz),
        inertia_plate: [Vector3::zeros(); 2],
        ..Airframe::default()
    };
    let j_rotor = 6e-5;
    let opts = ModelOptions {
        rotor_inertia: j_rotor,
        ..ModelOptions::default()
    };
    let (hover, dt, t) = (af.hover_thrust_n(), 1e-3, 1.0);
    let (fast, slow) = (hover + 0.8, hover - 0.8);
    let tau_z = -af.yaw_per_thrust_m * 2.0 * (fast - slow);
    let spin = |thrust: f64| std::f64::consts::TAU * (thrust / af.thrust_factor).sqrt();
    let h = j_rotor * 2.0 * (spin(fast) - spin(slow));
    let (p0, r0) = (0.5, 0.2);
    let turned = |h: f64| {
        let phi = ((iz - ixy) * (r0 * t + tau_z * t * t / (2.0 * iz)) + h * t) / ixy;
        (p0 * phi.cos(), p0 * phi.sin())
    };
    for v in VARIANTS {
        let mut p = Plant::new(af.clone(), opts.clone(), v, dt);
        p.place(Vector3::new(0.0, 0.0, -50.0), 0.0);
        let mut x = *p.raw();
        x.set_omega(&Vector3::new(p0, 0.0, r0));
        p.set_raw(x);
        let input = PlantInput {
            thrust_cmd_n: [fast, slow, fast, slow],
            plate_force_n: [0.0; 2],
        };
        run(&mut p, &input, t);
        let w = p.state().omega_frd;
        let (pe, qe) = turned(h);
        assert!(
            (w.x - pe).abs() < 1e-9 && (w.y - qe).abs() < 1e-9,
            "{v:?}: {w} against ({pe}, {qe})"
        );
        assert!(
            (w.z - (r0 + tau_z * t / iz)).abs() < 1e-9,
            "{v:?}: r = {}",
            w.z
        );
        // Without the rotors' momentum the rates would have turned elsewhere.
        let (pn, qn) = turned(0.0);
        assert!(
            (w.x - pn).hypot(w.y - qn) > 1e-3,
            "{v:?}: the term is too small to tell"
        );
    }
}

/// Spinning at 9,000 rad/s about z, the gyroscopic coupling of roll and pitch oscillates
/// faster than RK4 at 1 kHz can follow, and the integration blows up within a few steps.
fn spinning_too_fast(variant: Variant) -> Plant {
    let mut p = airborne(variant, 1e-3);
    let mut x = *p.raw();
    x.set_omega(&Vector3::new(0.5, -0.5, 9_000.0));
    p.set_raw(x);
    p
}

#[test]
fn a_diverging_integration_freezes_at_the_last_sane_state_and_says_so() {
    for variant in VARIANTS {
        let mut p = spinning_too_fast(variant);
        let input = hover_input(&p);
        let mut steps = 0;
        let mut last_sane = *p.raw();
        while p.diverged().is_none() && steps < 100 {
            last_sane = *p.raw();
            p.step(&input);
            steps += 1;
        }
        let d = *p
            .diverged()
            .unwrap_or_else(|| panic!("{variant:?} did not diverge"));
        assert_eq!(d.cause, DivergenceCause::BodyRate, "{variant:?}");
        assert_eq!(d.rate_hz, 1000.0);
        assert!(
            (d.time_s - (steps - 1) as f64 * 1e-3).abs() < 1e-12,
            "{d:?}"
        );
        let frozen = *p.raw();
        assert_eq!(frozen, last_sane, "{variant:?}");
        assert!(frozen.insane().is_none(), "{variant:?}: {frozen:?}");
        assert!(frozen.omega().norm() <= MAX_BODY_RATE_RADPS);
        assert_eq!(p.state().thrust_n, [0.0; 4]);
        // Later steps move only the clock.
        let t = p.state().time_s;
        run(&mut p, &input, 0.5);
        assert_eq!(*p.raw(), frozen);
        assert!((p.state().time_s - t - 0.5).abs() < 1e-9);
        let message = d.to_string();
        assert!(message.contains("SIM_RATE_HZ"), "{message}");
        // Placing the vehicle again starts a fresh integration.
        p.place(Vector3::new(0.0, 0.0, -10.0), 0.0);
        assert!(p.diverged().is_none());
        let hover = hover_input(&p);
        run(&mut p, &hover, 0.1);
        assert!(p.diverged().is_none());
        assert!(p.state().vel_ned.norm() < 1e-6);
    }
}

#[test]
fn a_state_value_that_is_not_finite_makes_the_state_insane() {
    let sane = *airborne(Variant::Paper, 1e-3).raw();
    assert_eq!(sane.insane(), None);
    for i in 0..17 {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut x = sane;
            x.0[i] = bad;
            assert_eq!(
                x.insane(),
                Some(DivergenceCause::NotFinite),
                "x[{i}] = {bad}"
            );
        }
    }
    let mut fast = sane;
    fast.set_omega(&Vector3::new(0.0, 0.0, -MAX_BODY_RATE_RADPS * 1.01));
    assert_eq!(fast.insane(), Some(DivergenceCause::BodyRate));
    fast.set_omega(&Vector3::new(0.0, 0.0, -MAX_BODY_RATE_RADPS * 0.99));
    assert_eq!(fast.insane(), None);
}

/// [`Plant::state`] as it would be taken afresh from the integrator's state, with the
/// attitude's angles from nalgebra.
fn assert_state_is_current(p: &Plant, what: &str) {
    let (s, x, af) = (p.state(), p.raw(), p.airframe());
    assert_eq!(s.time_s, p.steps as f64 * p.dt_s(), "{what}: time");
    assert_eq!(
        (s.pos_ned, s.vel_ned, s.omega_frd),
        (x.pos(), x.vel(), x.omega()),
        "{what}: motion"
    );
    assert_eq!(
        (s.plate_pos_m, s.plate_vel_mps),
        (x.plate_pos(), x.plate_vel()),
        "{what}: plates"
    );
    assert!(
        s.attitude.angle_to(&x.attitude()) < 1e-15,
        "{what}: attitude"
    );
    let (roll, pitch, yaw) = x.attitude().euler_angles();
    assert!(
        (s.angles.rad - Vector3::new(roll, pitch, yaw)).amax() < 1e-13,
        "{what}: angles {} against {roll} {pitch} {yaw}",
        s.angles.rad
    );
    assert!(
        (s.com_frd - af.com_frd(x.plate_pos())).norm() < 1e-15,
        "{what}: COM"
    );
    let inertia = match p.variant() {
        Variant::Paper => af.inertia_paper(x.plate_pos()),
        Variant::Multibody => af.inertia_about_com(x.plate_pos()).diagonal(),
    };
    assert!((s.inertia_diag - inertia).norm() < 1e-15, "{what}: inertia");
}

#[test]
fn the_state_is_current_after_every_step_and_every_change_from_outside() {
    let mut p = plant(Variant::Paper, 1e-3);
    assert_state_is_current(&p, "new");
    p.place(Vector3::new(3.0, -2.0, -20.0), 1.2);
    assert_state_is_current(&p, "placed");
    // Unequal thrusts and a plate on the move: every angle changes.
    let input = PlantInput {
        thrust_cmd_n: [4.7, 4.6, 4.65, 4.62],
        plate_force_n: [0.4, -0.3],
    };
    run(&mut p, &input, 0.5);
    assert_state_is_current(&p, "flown");
    assert!(p.state().angles.rad.iter().all(|a| a.abs() > 1e-4));
    p.set_plates(Vector2::new(0.12, -0.08));
    assert_state_is_current(&p, "plates moved");
    let before = p.state().inertia_diag;
    p.reconfigure(
        Airframe::default(),
        ModelOptions::default(),
        Variant::Multibody,
    );
    assert_state_is_current(&p, "variant changed");
    assert_ne!(p.state().inertia_diag, before);
    run(&mut p, &input, 0.1);
    assert_state_is_current(&p, "flown as a multibody");
    // Frozen by a divergence, the clock still runs.
    let mut p = spinning_too_fast(Variant::Paper);
    run(&mut p, &PlantInput::default(), 0.05);
    assert!(p.diverged().is_some());
    assert_state_is_current(&p, "diverged");
}

#[test]
fn each_variant_is_selected_by_its_sim_model_value() {
    for v in VARIANTS {
        assert_eq!(Variant::from_index(v.index()), v);
    }
}
