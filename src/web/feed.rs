//! What the page is shown: snapshots of the vehicles taken on the simulation thread at a
//! wall-clock rate, and the slot that keeps only the latest one for the page's connections.
//!
//! The simulation never waits here: a snapshot is taken only while a page is open, at most
//! [`VIEW_HZ`] times a wall second, and replaces the one before whether or not anyone read
//! it. Depends on [`crate::mavlink::Node`] and the vehicle's read-only accessors.

use crate::mavlink::Node;
use crate::vehicle::mission::{AltRef, ItemPosition, MissionItem};
use crate::vehicle::{Autopilot, LandedState};
use nalgebra::Vector3;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Snapshots a wall second, at most.
pub const VIEW_HZ: f64 = 60.0;

/// Every vehicle, as the fleet view draws it (f32: the page draws in single precision).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Pose {
    /// System id.
    pub sysid: u8,
    /// Shell-centre position north, east, down in the view's frame, m.
    pub ned: [f32; 3],
    /// Attitude, body FRD to NED, as w, x, y, z.
    pub q: [f32; 4],
    /// EP1 and EP2 positions, m.
    pub plates: [f32; 2],
    /// Thrust of motors 1…4, N.
    pub thrust: [f32; 4],
    /// Armed.
    pub armed: bool,
}

/// One geofence zone's outline in the view's frame (north, east), m.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ZoneOutline {
    /// True for an inclusion zone.
    pub inclusion: bool,
    /// The outline's vertices, in order.
    pub ne: Vec<[f64; 2]>,
}

/// Everything the HUD, the charts and the scene show of the selected vehicle.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Detail {
    /// Index of the vehicle in the fleet.
    pub index: usize,
    /// System id.
    pub sysid: u8,
    /// Velocity NED, m/s.
    pub vel_ned: [f64; 3],
    /// Roll, pitch, yaw, rad.
    pub rpy: [f64; 3],
    /// Their setpoints, rad (null while nothing flies them).
    pub rpy_sp: [f64; 3],
    /// Body rates p, q, r, rad/s.
    pub omega: [f64; 3],
    /// Plate positions, m (full precision).
    pub plates: [f64; 2],
    /// Plate setpoints flown, m.
    pub plates_sp: [f64; 2],
    /// Plate mode: manual, assist or locked.
    pub plate_mode: &'static str,
    /// The plate travel from neutral to either stop, m.
    pub plate_travel_m: f64,
    /// COM in the body frame, x and y (FRD), m.
    pub com_xy: [f64; 2],
    /// Whole-vehicle inertia about the COM, FRD diagonal, kg·m².
    pub inertia: [f64; 3],
    /// Arm length (shell centre to rotor), m.
    pub arm_length_m: f64,
    /// Altitude above home, m.
    pub alt_m: f64,
    /// Flight mode, PX4's name.
    pub mode: &'static str,
    /// Armed.
    pub armed: bool,
    /// Landed state: on_ground, takeoff, in_air, landing.
    pub landed: &'static str,
    /// Battery remaining, 0…1.
    pub battery: f64,
    /// Battery voltage, V.
    pub battery_v: f64,
    /// A failsafe is acting.
    pub failsafe: bool,
    /// The position the vehicle is flying to, NED m in the view's frame (null when it holds
    /// no position).
    pub target_ned: Option<[f64; 3]>,
    /// Home, NED m in the view's frame.
    pub home_ned: [f64; 3],
    /// Home latitude°, longitude°, altitude AMSL m.
    pub home_geo: [f64; 3],
    /// The local frame's origin: latitude°, longitude°, altitude AMSL m.
    pub origin_geo: [f64; 3],
    /// The local frame's origin in the view's frame, NED m (a `goto` from the page is in the
    /// local frame).
    pub origin_ned: [f64; 3],
    /// The mission's positions, NED m in the view's frame, in order (items without a position
    /// left out).
    pub mission: Vec<[f64; 3]>,
    /// The current mission item.
    pub mission_current: u16,
    /// The geofence.
    pub fence: Vec<ZoneOutline>,
    /// Inbound MAVLink must be signed.
    pub signing_required: bool,
}

/// One moment of the fleet, drawn in the view's frame: the first vehicle's local frame, in
/// which every other vehicle's local frame sits where that vehicle booted (see `--spacing`).
///
/// These types are the definition of the page's `snapshot` message: the page reads it in
/// `web/feed.js`, and `tests/python/test_web_view.py` fails on a field sent that the page
/// neither reads nor lists there as unused, and on a field read that is not sent.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Snapshot {
    /// Simulation time, s.
    pub t_s: f64,
    /// Every vehicle.
    pub poses: Vec<Pose>,
    /// The vehicles some page has selected.
    pub details: Vec<Detail>,
}

/// The slot between the simulation thread and the page's connections.
pub struct Feed {
    latest: tokio::sync::watch::Sender<Arc<Snapshot>>,
    viewers: AtomicUsize,
    /// How many pages show each vehicle in detail.
    selected: Mutex<BTreeMap<usize, usize>>,
    /// Fleet size.
    vehicles: usize,
}

impl Feed {
    /// A feed for a fleet of `vehicles`.
    pub fn new(vehicles: usize) -> Arc<Feed> {
        Arc::new(Feed {
            latest: tokio::sync::watch::Sender::new(Arc::new(Snapshot::default())),
            viewers: AtomicUsize::new(0),
            selected: Mutex::new(BTreeMap::new()),
            vehicles,
        })
    }

    /// Fleet size.
    pub fn vehicles(&self) -> usize {
        self.vehicles
    }

    /// A page's subscription: counted as a viewer until dropped, showing vehicle 0 in detail.
    pub fn subscribe(self: &Arc<Feed>) -> Viewer {
        self.viewers.fetch_add(1, Ordering::Relaxed);
        let mut v = Viewer {
            feed: self.clone(),
            rx: self.latest.subscribe(),
            selected: None,
        };
        // A fleet has at least one vehicle.
        let _ = v.select(0);
        v
    }

    /// True while some page is open.
    pub fn watched(&self) -> bool {
        self.viewers.load(Ordering::Relaxed) > 0
    }

    /// Replaces the latest snapshot (never waits for a reader).
    pub fn publish(&self, s: Snapshot) {
        self.latest.send_replace(Arc::new(s));
    }

    fn selected(&self) -> Vec<usize> {
        // A page changing its selection at this moment only delays the detail by a frame.
        match self.selected.try_lock() {
            Ok(s) => s.keys().copied().collect(),
            Err(_) => Vec::new(),
        }
    }
}

/// One page's subscription to the feed.
pub struct Viewer {
    feed: Arc<Feed>,
    /// The latest snapshot.
    pub rx: tokio::sync::watch::Receiver<Arc<Snapshot>>,
    selected: Option<usize>,
}

impl Viewer {
    /// Shows vehicle `index` in detail (out of range: refused with the reason).
    pub fn select(&mut self, index: usize) -> Result<(), String> {
        if index >= self.feed.vehicles {
            return Err(format!(
                "vehicle {index} does not exist: the fleet has {} (0…{})",
                self.feed.vehicles,
                self.feed.vehicles - 1
            ));
        }
        let mut s = self.feed.selected.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(old) = self.selected.replace(index) {
            unselect(&mut s, old);
        }
        *s.entry(index).or_insert(0) += 1;
        Ok(())
    }

    /// The vehicle shown in detail.
    pub fn selected(&self) -> usize {
        self.selected.unwrap_or(0)
    }
}

impl Drop for Viewer {
    fn drop(&mut self) {
        self.feed.viewers.fetch_sub(1, Ordering::Relaxed);
        if let Some(old) = self.selected {
            let mut s = self.feed.selected.lock().unwrap_or_else(|e| e.into_inner());
            unselect(&mut s, old);
        }
    }
}

/// One page fewer shows vehicle `index`; another page may still show it.
fn unselect(s: &mut BTreeMap<usize, usize>, index: usize) {
    if let Some(n) = s.get_mut(&index) {
        *n -= 1;
        if *n == 0 {
            s.remove(&index);
        }
    }
}

/// Takes snapshots on the simulation thread for a [`Feed`], at [`VIEW_HZ`] of wall time.
pub struct Camera {
    feed: Arc<Feed>,
    last: Option<Instant>,
}

impl Camera {
    /// A camera filling `feed`.
    pub fn new(feed: Arc<Feed>) -> Camera {
        Camera { feed, last: None }
    }

    /// Takes a snapshot of `nodes` if a page is open and one is due at wall time `now`.
    fn take<'a>(&mut self, now: Instant, nodes: impl Iterator<Item = &'a Node>) {
        if !self.feed.watched() {
            return;
        }
        let every = Duration::from_secs_f64(1.0 / VIEW_HZ);
        if self.last.is_some_and(|t| now.duration_since(t) < every) {
            return;
        }
        self.last = Some(now);
        let selected = self.feed.selected();
        let mut s = Snapshot::default();
        let mut view = None;
        for (i, node) in nodes.enumerate() {
            let ap = node.autopilot();
            let frame = ap.local_frame();
            let origin = view.get_or_insert(frame).to_ned(&frame.origin);
            s.t_s = ap.time_s();
            s.poses.push(pose(node.sysid(), ap, origin));
            if selected.binary_search(&i).is_ok() {
                s.details.push(detail(i, node, origin));
            }
        }
        self.feed.publish(s);
    }
}

impl crate::server::pacing::Observer for Camera {
    fn look(&mut self, now: Instant, nodes: &mut dyn Iterator<Item = &Node>) {
        self.take(now, nodes);
    }
}

fn f32s<const N: usize>(v: [f64; N]) -> [f32; N] {
    v.map(|x| x as f32)
}

/// Vehicle `ap`'s pose, its local frame's origin at `origin` in the view's frame.
fn pose(sysid: u8, ap: &Autopilot, origin: Vector3<f64>) -> Pose {
    let s = ap.state();
    let q = s.attitude.quaternion();
    Pose {
        sysid,
        ned: f32s((s.pos_ned + origin).into()),
        q: f32s([q.w, q.i, q.j, q.k]),
        plates: f32s(s.plate_pos_m.into()),
        thrust: f32s(s.thrust_n),
        armed: ap.armed(),
    }
}

/// The detail of vehicle `index`, its local frame's origin at `origin` in the view's frame.
fn detail(index: usize, node: &Node, origin: Vector3<f64>) -> Detail {
    use crate::control::{Horizontal, PlateMode, Vertical};
    let ap = node.autopilot();
    let s = ap.state();
    let out = ap.flight().last_output();
    let sp = ap.controller_setpoint();
    let p = ap.params();
    let home = ap.home();
    let home_ned: [f64; 3] = (ap.home_ned() + origin).into();
    let target_ne = match sp.horizontal {
        Horizontal::Position { ne_m, .. } => Some(ne_m),
        _ => None,
    };
    let target_d = match sp.vertical {
        Vertical::Altitude { alt_m, .. } => home_ned[2] - alt_m,
        _ => s.pos_ned.z + origin.z,
    };
    Detail {
        index,
        sysid: node.sysid(),
        vel_ned: s.vel_ned.into(),
        rpy: s.angles.rad.into(),
        rpy_sp: if ap.armed() {
            out.attitude_sp_rad
        } else {
            [f64::NAN; 3]
        },
        omega: s.omega_frd.into(),
        plates: s.plate_pos_m.into(),
        plates_sp: out.plate_sp_m,
        plate_mode: match ap.plate_setpoint().mode {
            PlateMode::Manual => "manual",
            PlateMode::Assist => "assist",
            PlateMode::Locked => "locked",
        },
        plate_travel_m: p.plate_travel,
        com_xy: [s.com_frd.x, s.com_frd.y],
        inertia: s.inertia_diag.into(),
        arm_length_m: p.arm_length,
        alt_m: ap.alt_above_home_m(),
        mode: ap.mode().name(),
        armed: ap.armed(),
        landed: match ap.landed_state() {
            LandedState::OnGround => "on_ground",
            LandedState::Takeoff => "takeoff",
            LandedState::InAir => "in_air",
            LandedState::Landing => "landing",
        },
        battery: ap.battery().remaining(),
        battery_v: ap.battery().voltage_v(),
        failsafe: ap.in_failsafe(),
        target_ned: target_ne.map(|ne| [ne.x + origin.x, ne.y + origin.y, target_d]),
        home_ned,
        home_geo: [home.lat_deg, home.lon_deg, home.alt_amsl_m],
        origin_geo: {
            let o = ap.local_frame().origin;
            [o.lat_deg, o.lon_deg, o.alt_amsl_m]
        },
        origin_ned: origin.into(),
        mission: mission_points(ap)
            .into_iter()
            .map(|p| (Vector3::from(p) + origin).into())
            .collect(),
        mission_current: ap.mission().current(),
        fence: ap
            .fence()
            .outlines()
            .into_iter()
            .map(|(inclusion, ne)| ZoneOutline {
                inclusion,
                ne: ne
                    .into_iter()
                    .map(|[n, e]| [n + origin.x, e + origin.y])
                    .collect(),
            })
            .collect(),
        signing_required: node.signing_required(),
    }
}

/// The positions of the mission's items, NED m; an item at "here" is drawn where the one
/// before it was.
fn mission_points(ap: &Autopilot) -> Vec<[f64; 3]> {
    let frame = ap.local_frame();
    let home_d = ap.home_ned().z;
    let mut last = ap.home_ned();
    let mut out = Vec::new();
    for item in ap.mission().mission().items() {
        let at = match item {
            MissionItem::Waypoint { at, .. }
            | MissionItem::Takeoff { at, .. }
            | MissionItem::Land { at, .. }
            | MissionItem::LoiterTime { at, .. }
            | MissionItem::LoiterUnlimited { at, .. } => at,
            _ => continue,
        };
        let p = match *at {
            ItemPosition::Local {
                north_m,
                east_m,
                down_m,
            } => Vector3::new(north_m, east_m, down_m.unwrap_or(last.z)),
            ItemPosition::Global {
                lat_lon_deg,
                alt_m,
                alt_ref,
            } => {
                let ne = match lat_lon_deg {
                    Some((lat, lon)) => frame
                        .to_ned(&crate::vehicle::geo::GeoPoint {
                            lat_deg: lat,
                            lon_deg: lon,
                            alt_amsl_m: frame.origin.alt_amsl_m,
                        })
                        .xy(),
                    None => last.xy(),
                };
                let d = match (alt_m, alt_ref) {
                    (Some(a), AltRef::Home) => home_d - a,
                    (Some(a), AltRef::Amsl) => frame.origin.alt_amsl_m - a,
                    (None, _) => last.z,
                };
                Vector3::new(ne.x, ne.y, d)
            }
        };
        last = p;
        out.push(p.into());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_snapshot_is_taken_only_while_a_page_watches_and_at_most_at_the_view_rate() {
        let feed = Feed::new(2);
        let nodes = [
            crate::mavlink::test_node(Default::default(), 1),
            crate::mavlink::test_node(Default::default(), 1),
        ];
        let mut cam = Camera::new(feed.clone());
        let t0 = Instant::now();
        cam.take(t0, nodes.iter());
        assert!(feed.latest.borrow().poses.is_empty(), "nobody watches");
        let mut viewer = feed.subscribe();
        cam.take(t0, nodes.iter());
        let s = viewer.rx.borrow_and_update().clone();
        assert_eq!(s.poses.len(), 2);
        assert_eq!(s.details.len(), 1);
        assert_eq!(s.details[0].index, 0);
        // Within a frame's time nothing new is taken.
        cam.take(t0 + Duration::from_millis(5), nodes.iter());
        assert!(!viewer.rx.has_changed().unwrap());
        viewer.select(1).unwrap();
        cam.take(t0 + Duration::from_millis(20), nodes.iter());
        let s = viewer.rx.borrow_and_update().clone();
        assert_eq!(s.details.iter().map(|d| d.index).collect::<Vec<_>>(), [1]);
        assert!(viewer.select(2).unwrap_err().contains("fleet has 2"));
        drop(viewer);
        assert!(!feed.watched());
    }

    #[test]
    fn the_fleet_is_drawn_in_the_first_vehicles_frame_where_each_vehicle_booted() {
        use crate::vehicle::geo::{DEFAULT_HOME, LocalFrame};
        let at = |north_m: f64| {
            let mut n = Node::new(crate::mavlink::NodeConfig {
                home: LocalFrame {
                    origin: DEFAULT_HOME,
                }
                .to_geo(&Vector3::new(north_m, 0.0, 0.0)),
                ..Default::default()
            });
            n.drain().for_each(drop);
            n
        };
        let nodes = [at(0.0), at(6.0)];
        let feed = Feed::new(2);
        let mut viewer = feed.subscribe();
        viewer.select(1).unwrap();
        Camera::new(feed.clone()).take(Instant::now(), nodes.iter());
        let s = viewer.rx.borrow_and_update().clone();
        let d =
            |a: [f32; 3], b: [f64; 3]| (0..3).map(|k| (f64::from(a[k]) - b[k]).abs()).sum::<f64>();
        assert!(
            d(s.poses[0].ned, [0.0, 0.0, 0.0]) < 1e-3,
            "{:?}",
            s.poses[0]
        );
        assert!(
            d(s.poses[1].ned, [6.0, 0.0, 0.0]) < 1e-3,
            "{:?}",
            s.poses[1]
        );
        let detail = &s.details[0];
        for p in [detail.home_ned, detail.origin_ned] {
            assert!(d([6.0, 0.0, 0.0], p) < 1e-6, "{detail:?}");
        }
    }
}
