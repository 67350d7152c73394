use super::*;

fn zurich() -> GeoPoint {
    crate::vehicle::geo::DEFAULT_HOME
}

/// A point-mass vehicle that moves toward the guidance at its speed: enough to test the
/// executor's logic without the plant.
struct Toy {
    pos: Vector3<f64>,
    landed: bool,
    rtl: bool,
    time_s: f64,
}

const DT: f64 = 0.01;

impl Toy {
    fn new() -> Toy {
        Toy {
            pos: Vector3::zeros(),
            landed: true,
            rtl: false,
            time_s: 0.0,
        }
    }

    fn situation(&self) -> Situation {
        Situation {
            pos_ned: self.pos,
            yaw_rad: 0.0,
            landed: self.landed,
            frame: LocalFrame { origin: zurich() },
            home: zurich(),
            nav_acc_rad_m: 2.0,
            takeoff_alt_m: 2.5,
            cruise_mps: 5.0,
            yaw_err_rad: 12f64.to_radians(),
            dt_s: DT,
        }
    }

    fn toward(&mut self, target: Vector3<f64>, speed: f64) {
        let d = target - self.pos;
        let step = speed * DT;
        self.pos += if d.norm() <= step {
            d
        } else {
            d * (step / d.norm())
        };
    }

    fn step(&mut self, ex: &mut Executor) -> Guidance {
        let g = ex.update(&self.situation());
        match g {
            Guidance::Fly {
                pos_ned, speed_mps, ..
            } => self.toward(pos_ned, speed_mps),
            Guidance::Climb { pos_ned, .. } => {
                self.landed = false;
                self.toward(pos_ned, 1.5)
            }
            Guidance::Hold { pos_ned, .. } => self.toward(pos_ned, 1.0),
            Guidance::Land { ne_m, .. } => {
                let target = Vector3::new(ne_m.x, ne_m.y, 0.0);
                self.toward(target, 1.0);
                if self.pos.z >= -1e-9 {
                    self.landed = true;
                }
            }
            Guidance::ReturnToLaunch => self.rtl = true,
        }
        self.time_s += DT;
        g
    }

    /// Runs until the mission completes (or `limit_s`); returns every effect in order.
    fn fly(&mut self, ex: &mut Executor, limit_s: f64) -> Vec<Effect> {
        let mut effects = Vec::new();
        while self.time_s < limit_s && ex.progress() != Progress::Complete {
            self.step(ex);
            effects.extend(ex.take_effects());
        }
        effects
    }
}

fn local(n: f64, e: f64, d: f64) -> ItemPosition {
    ItemPosition::Local {
        north_m: n,
        east_m: e,
        down_m: Some(d),
    }
}

fn wp(n: f64, e: f64, d: f64) -> MissionItem {
    MissionItem::Waypoint {
        at: local(n, e, d),
        hold_s: 0.0,
        accept_radius_m: None,
        yaw_rad: None,
    }
}

fn takeoff(alt: f64) -> MissionItem {
    MissionItem::Takeoff {
        at: ItemPosition::Global {
            lat_lon_deg: None,
            alt_m: Some(alt),
            alt_ref: AltRef::Home,
        },
        yaw_rad: None,
    }
}

fn land_here() -> MissionItem {
    MissionItem::Land {
        at: ItemPosition::Global {
            lat_lon_deg: None,
            alt_m: None,
            alt_ref: AltRef::Home,
        },
        yaw_rad: None,
    }
}

fn reached(effects: &[Effect]) -> Vec<u16> {
    effects
        .iter()
        .filter_map(|e| match e {
            Effect::Reached(s) => Some(*s),
            _ => None,
        })
        .collect()
}

fn executor(items: Vec<MissionItem>) -> Executor {
    Executor::new(Mission::new(items).unwrap(), 0)
}

#[test]
fn takeoff_square_land_reaches_every_item_in_order_and_lands() {
    let mut ex = executor(vec![
        takeoff(10.0),
        wp(20.0, 0.0, -10.0),
        wp(20.0, 20.0, -10.0),
        wp(0.0, 20.0, -10.0),
        wp(0.0, 0.0, -10.0),
        land_here(),
    ]);
    assert!(ex.can_start_on_ground());
    let mut toy = Toy::new();
    let effects = toy.fly(&mut ex, 200.0);
    assert_eq!(reached(&effects), vec![0, 1, 2, 3, 4, 5]);
    assert_eq!(ex.progress(), Progress::Complete);
    assert!(toy.landed);
    assert!(toy.pos.xy().norm() < 2.0, "{:?}", toy.pos);
}

#[test]
fn a_waypoint_is_reached_within_its_own_radius_and_held_for_its_hold_time() {
    let mut ex = executor(vec![
        MissionItem::Waypoint {
            at: local(30.0, 0.0, 0.0),
            hold_s: 3.0,
            accept_radius_m: Some(0.5),
            yaw_rad: None,
        },
        wp(30.0, 10.0, 0.0),
    ]);
    let mut toy = Toy::new();
    toy.landed = false;
    let mut reached_at = None;
    let mut left_at = None;
    while toy.time_s < 100.0 && ex.progress() != Progress::Complete {
        toy.step(&mut ex);
        for e in ex.take_effects() {
            if e == Effect::Reached(0) {
                reached_at = Some((toy.time_s, toy.pos));
            }
        }
        if reached_at.is_some() && left_at.is_none() && ex.current() == 1 {
            left_at = Some(toy.time_s);
        }
    }
    let (t0, p0) = reached_at.expect("waypoint 0 reached");
    assert!((p0.xy() - Vector2::new(30.0, 0.0)).norm() <= 0.5 + 1e-9);
    let held = left_at.expect("went on") - t0;
    assert!((held - 3.0).abs() < 2.0 * DT, "held {held} s");
}

#[test]
fn do_jump_repeats_its_target_the_given_number_of_times() {
    let mut ex = executor(vec![
        wp(5.0, 0.0, 0.0),
        wp(0.0, 0.0, 0.0),
        MissionItem::Jump {
            target: 0,
            repeat: 2,
        },
        wp(0.0, 5.0, 0.0),
    ]);
    let mut toy = Toy::new();
    toy.landed = false;
    let effects = toy.fly(&mut ex, 100.0);
    assert_eq!(reached(&effects), vec![0, 1, 0, 1, 0, 1, 3]);
}

#[test]
fn a_jump_loop_without_flight_stops_the_mission_with_a_warning() {
    let mut ex = executor(vec![
        MissionItem::ChangeSpeed(SpeedChange::Keep),
        MissionItem::Jump {
            target: 0,
            repeat: -1,
        },
    ]);
    let mut toy = Toy::new();
    toy.landed = false;
    let effects = toy.fly(&mut ex, 1.0);
    assert_eq!(ex.progress(), Progress::Complete);
    assert!(effects.iter().any(|e| matches!(e, Effect::Warn(_))));
}

#[test]
fn do_items_act_at_once_and_change_speed_sets_the_cruise_speed() {
    let mut ex = executor(vec![
        takeoff(5.0),
        MissionItem::ChangeSpeed(SpeedChange::To(11.0)),
        MissionItem::SetPlates {
            ep1_m: Some(0.1),
            ep2_m: None,
            mode: Some(PlateMode::Assist),
        },
        wp(100.0, 0.0, -5.0),
    ]);
    let mut toy = Toy::new();
    let mut seen_speed = None;
    let mut effects = Vec::new();
    while toy.time_s < 100.0 && ex.progress() != Progress::Complete {
        if let Guidance::Fly { speed_mps, .. } = toy.step(&mut ex) {
            seen_speed = Some(speed_mps);
        }
        effects.extend(ex.take_effects());
    }
    assert_eq!(seen_speed, Some(11.0));
    assert_eq!(reached(&effects), vec![0, 1, 2, 3]);
    assert!(effects.contains(&Effect::SetPlates {
        ep1_m: Some(0.1),
        ep2_m: None,
        mode: Some(PlateMode::Assist)
    }));
}

#[test]
fn rtl_item_hands_over_and_completes_the_mission() {
    let mut ex = executor(vec![takeoff(5.0), MissionItem::ReturnToLaunch]);
    let mut toy = Toy::new();
    let effects = toy.fly(&mut ex, 60.0);
    assert!(toy.rtl);
    assert_eq!(reached(&effects), vec![0, 1]);
    assert_eq!(ex.progress(), Progress::Complete);
}

#[test]
fn a_mission_starting_with_a_waypoint_climbs_first_from_the_ground() {
    let mut ex = executor(vec![wp(10.0, 0.0, -1.0), land_here()]);
    assert!(ex.can_start_on_ground() && !ex.starts_with_takeoff());
    let mut toy = Toy::new();
    let mut rose_before_leaving = false;
    let mut effects = Vec::new();
    while toy.time_s < 100.0 && ex.progress() != Progress::Complete {
        let before = toy.pos;
        toy.step(&mut ex);
        effects.extend(ex.take_effects());
        if toy.pos.x > before.x && before.x < 0.1 {
            // Climbed to MIS_TAKEOFF_ALT (above the item's 1 m) before moving away.
            rose_before_leaving = before.z <= -2.5 + ALT_ACCEPT_M;
        }
    }
    assert!(rose_before_leaving);
    assert_eq!(reached(&effects), vec![0, 1], "the climb is not an item");
}

#[test]
fn a_mission_of_do_items_only_cannot_start_on_the_ground() {
    let ex = executor(vec![
        MissionItem::ChangeSpeed(SpeedChange::To(3.0)),
        MissionItem::Jump {
            target: 0,
            repeat: 2,
        },
    ]);
    assert!(!ex.can_start_on_ground());
    let ex = executor(vec![
        MissionItem::ChangeSpeed(SpeedChange::To(3.0)),
        takeoff(5.0),
    ]);
    assert!(ex.can_start_on_ground() && ex.starts_with_takeoff());
    assert!(!Executor::default().can_start_on_ground());
}

#[test]
fn set_current_skips_ahead_and_an_unknown_item_is_refused() {
    let mut ex = executor(vec![
        wp(5.0, 0.0, 0.0),
        wp(0.0, 5.0, 0.0),
        wp(0.0, 0.0, 0.0),
    ]);
    assert_eq!(
        ex.set_current(3),
        Err("item 3 does not exist (the mission has 3)".into())
    );
    assert_eq!(
        executor(Vec::new()).set_current(0),
        Err("there is no mission".into())
    );
    ex.set_current(2).unwrap();
    let mut toy = Toy::new();
    toy.landed = false;
    toy.pos = Vector3::new(0.0, 0.0, 0.0);
    let effects = toy.fly(&mut ex, 30.0);
    assert_eq!(reached(&effects), vec![2]);
    // A complete mission resumes where it is told to.
    ex.set_current(0).unwrap();
    assert_eq!(ex.progress(), Progress::Started);
    let effects = toy.fly(&mut ex, 60.0);
    assert_eq!(reached(&effects), vec![0, 1, 2]);
}

#[test]
fn a_paused_hold_keeps_its_place_and_is_not_reported_twice() {
    let mut ex = executor(vec![
        MissionItem::LoiterTime {
            at: local(3.0, 0.0, 0.0),
            time_s: 5.0,
        },
        wp(0.0, 0.0, 0.0),
    ]);
    let mut toy = Toy::new();
    toy.landed = false;
    let mut effects = Vec::new();
    while reached(&effects).is_empty() {
        toy.step(&mut ex);
        effects.extend(ex.take_effects());
    }
    // Pause: the vehicle drifts away; on resume it flies back and goes on.
    toy.pos = Vector3::new(-5.0, 0.0, 0.0);
    ex.resume();
    effects.extend(toy.fly(&mut ex, 60.0));
    assert_eq!(reached(&effects), vec![0, 1]);
}

#[test]
fn global_items_resolve_against_home_and_the_local_frame() {
    let toy = Toy::new();
    let s = toy.situation();
    let frame = s.frame;
    let north_20 = frame.to_geo(&Vector3::new(20.0, 0.0, 0.0));
    let at = ItemPosition::Global {
        lat_lon_deg: Some((north_20.lat_deg, north_20.lon_deg)),
        alt_m: Some(15.0),
        alt_ref: AltRef::Home,
    };
    let p = resolve(&at, &s);
    assert!((p - Vector3::new(20.0, 0.0, -15.0)).norm() < 1e-6, "{p:?}");
    let amsl = ItemPosition::Global {
        lat_lon_deg: None,
        alt_m: Some(498.0),
        alt_ref: AltRef::Amsl,
    };
    assert!((resolve(&amsl, &s) - Vector3::new(0.0, 0.0, -10.0)).norm() < 1e-6);
}

#[test]
fn a_jump_past_the_end_or_too_many_items_are_not_a_mission() {
    assert_eq!(
        Mission::new(vec![MissionItem::Jump {
            target: 1,
            repeat: 1
        }]),
        Err(MissionError::JumpTarget { seq: 0, target: 1 })
    );
    assert!(matches!(
        Mission::new(vec![MissionItem::Delay { time_s: 1.0 }; MAX_ITEMS + 1]),
        Err(MissionError::TooMany(_))
    ));
}

#[test]
fn delay_holds_in_place_for_its_time() {
    let mut ex = executor(vec![MissionItem::Delay { time_s: 2.0 }]);
    let mut toy = Toy::new();
    toy.landed = false;
    toy.pos = Vector3::new(1.0, 2.0, -3.0);
    let effects = toy.fly(&mut ex, 10.0);
    assert_eq!(reached(&effects), vec![0]);
    assert!((toy.time_s - 2.0).abs() < 2.0 * DT, "{}", toy.time_s);
    assert!((toy.pos - Vector3::new(1.0, 2.0, -3.0)).norm() < 1e-9);
}
