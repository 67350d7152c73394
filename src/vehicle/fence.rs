//! Geofences: inclusion and exclusion circles and polygons, and whether a position is allowed.
//!
//! Zones arrive in latitude and longitude and are turned once into the local frame, so the
//! per-step check is plain plane geometry. PX4's rule: a position is allowed when it is inside
//! at least one inclusion zone (if there are any) and outside every exclusion zone.
//! Knows nothing of MAVLink.

use super::geo::{GeoPoint, LocalFrame};
use nalgebra::{Vector2, Vector3};

/// A zone's shape, in degrees and metres.
#[derive(Clone, Debug, PartialEq)]
pub enum ZoneShape {
    /// A circle.
    Circle {
        /// Centre latitude and longitude, degrees.
        center_deg: (f64, f64),
        /// Radius, m.
        radius_m: f64,
    },
    /// A polygon (at least three vertices, in order, either direction).
    Polygon {
        /// Vertices' latitudes and longitudes, degrees.
        vertices_deg: Vec<(f64, f64)>,
    },
}

/// One geofence zone.
#[derive(Clone, Debug, PartialEq)]
pub struct FenceZone {
    /// Its shape.
    pub shape: ZoneShape,
    /// True: the vehicle must stay inside; false: it must stay out.
    pub inclusion: bool,
}

/// A zone in the local frame.
#[derive(Clone, Debug, PartialEq)]
enum Local {
    Circle { center: Vector2<f64>, radius_m: f64 },
    Polygon { vertices: Vec<Vector2<f64>> },
}

impl Local {
    fn contains(&self, p: Vector2<f64>) -> bool {
        match self {
            // Strictly inside, as PX4's insideCircle: a circle of radius 0 holds no point.
            Local::Circle { center, radius_m } => (p - center).norm() < *radius_m,
            Local::Polygon { vertices } => point_in_polygon(p, vertices),
        }
    }
}

/// A geofence in the local frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Fence {
    zones: Vec<(Local, bool)>,
}

impl Fence {
    /// The fence of `zones`, turned into the local frame `frame`.
    pub fn new(zones: &[FenceZone], frame: &LocalFrame) -> Fence {
        let ne = |(lat, lon): (f64, f64)| -> Vector2<f64> {
            let v: Vector3<f64> = frame.to_ned(&GeoPoint {
                lat_deg: lat,
                lon_deg: lon,
                alt_amsl_m: frame.origin.alt_amsl_m,
            });
            v.xy()
        };
        Fence {
            zones: zones
                .iter()
                .map(|z| {
                    let local = match &z.shape {
                        ZoneShape::Circle {
                            center_deg,
                            radius_m,
                        } => Local::Circle {
                            center: ne(*center_deg),
                            radius_m: *radius_m,
                        },
                        ZoneShape::Polygon { vertices_deg } => Local::Polygon {
                            vertices: vertices_deg.iter().map(|v| ne(*v)).collect(),
                        },
                    };
                    (local, z.inclusion)
                })
                .collect(),
        }
    }

    /// Drops the zones that home at `home_ne_m` violates (an inclusion zone without it, an
    /// exclusion zone around it), and those a flying vehicle at `flying_at_ne_m` violates, as
    /// PX4's navigator discards them when a fence is loaded. Returns how many of each kind were
    /// dropped.
    pub fn drop_invalid(
        &mut self,
        home_ne_m: Vector2<f64>,
        flying_at_ne_m: Option<Vector2<f64>>,
    ) -> (usize, usize) {
        let keeps = |zone: &Local, inclusion: bool, p: Vector2<f64>| zone.contains(p) == inclusion;
        let before = self.zones.len();
        self.zones.retain(|(z, inc)| keeps(z, *inc, home_ne_m));
        let without_home = before - self.zones.len();
        let before = self.zones.len();
        if let Some(p) = flying_at_ne_m {
            self.zones.retain(|(z, inc)| keeps(z, *inc, p));
        }
        (without_home, before - self.zones.len())
    }

    /// Each zone's outline in the local frame (north, east, m), with whether it is an
    /// inclusion zone; a circle is drawn as a polygon of 64 sides.
    pub fn outlines(&self) -> Vec<(bool, Vec<[f64; 2]>)> {
        self.zones
            .iter()
            .map(|(zone, inclusion)| {
                let ne = match zone {
                    Local::Circle { center, radius_m } => (0..64)
                        .map(|k| {
                            let a = f64::from(k) * std::f64::consts::TAU / 64.0;
                            [center.x + radius_m * a.cos(), center.y + radius_m * a.sin()]
                        })
                        .collect(),
                    Local::Polygon { vertices } => vertices.iter().map(|v| [v.x, v.y]).collect(),
                };
                (*inclusion, ne)
            })
            .collect()
    }

    /// True when the fence has no zones (nothing is enforced).
    pub fn is_empty(&self) -> bool {
        self.zones.is_empty()
    }

    /// True when a vehicle at `ne_m` (north, east of the local origin, m) is where the fence
    /// allows it to be.
    pub fn allows(&self, ne_m: Vector2<f64>) -> bool {
        let mut has_inclusion = false;
        let mut in_inclusion = false;
        for (zone, inclusion) in &self.zones {
            let inside = zone.contains(ne_m);
            if *inclusion {
                has_inclusion = true;
                in_inclusion |= inside;
            } else if inside {
                return false;
            }
        }
        !has_inclusion || in_inclusion
    }
}

/// Even-odd ray casting: true when `p` is inside the polygon `v`.
fn point_in_polygon(p: Vector2<f64>, v: &[Vector2<f64>]) -> bool {
    let n = v.len();
    if n < 3 {
        return false;
    }
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (v[i], v[j]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if p.x < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> LocalFrame {
        LocalFrame {
            origin: crate::vehicle::geo::DEFAULT_HOME,
        }
    }

    fn deg(f: &LocalFrame, n: f64, e: f64) -> (f64, f64) {
        let g = f.to_geo(&Vector3::new(n, e, 0.0));
        (g.lat_deg, g.lon_deg)
    }

    #[test]
    fn an_inclusion_circle_allows_inside_and_refuses_outside() {
        let f = frame();
        let fence = Fence::new(
            &[FenceZone {
                shape: ZoneShape::Circle {
                    center_deg: deg(&f, 0.0, 0.0),
                    radius_m: 50.0,
                },
                inclusion: true,
            }],
            &f,
        );
        assert!(fence.allows(Vector2::new(30.0, 30.0)));
        assert!(!fence.allows(Vector2::new(40.0, 40.0)));
    }

    #[test]
    fn an_exclusion_polygon_refuses_inside_and_allows_outside() {
        let f = frame();
        let square = vec![
            deg(&f, 10.0, 10.0),
            deg(&f, 10.0, 20.0),
            deg(&f, 20.0, 20.0),
            deg(&f, 20.0, 10.0),
        ];
        let fence = Fence::new(
            &[FenceZone {
                shape: ZoneShape::Polygon {
                    vertices_deg: square,
                },
                inclusion: false,
            }],
            &f,
        );
        assert!(!fence.allows(Vector2::new(15.0, 15.0)));
        assert!(fence.allows(Vector2::new(5.0, 15.0)));
        assert!(fence.allows(Vector2::new(25.0, 25.0)));
    }

    #[test]
    fn inside_any_inclusion_but_in_an_exclusion_is_refused() {
        let f = frame();
        let circle = |n, e, r, inclusion| FenceZone {
            shape: ZoneShape::Circle {
                center_deg: deg(&f, n, e),
                radius_m: r,
            },
            inclusion,
        };
        let fence = Fence::new(
            &[
                circle(0.0, 0.0, 20.0, true),
                circle(100.0, 0.0, 20.0, true),
                circle(100.0, 0.0, 5.0, false),
            ],
            &f,
        );
        assert!(fence.allows(Vector2::new(0.0, 10.0)));
        assert!(fence.allows(Vector2::new(110.0, 0.0)));
        assert!(!fence.allows(Vector2::new(100.0, 1.0)));
        assert!(!fence.allows(Vector2::new(50.0, 0.0)));
        assert!(Fence::default().allows(Vector2::new(1e6, 1e6)));
    }

    #[test]
    fn zones_that_home_or_a_flying_vehicle_violate_are_dropped_as_px4_drops_them() {
        let f = frame();
        let circle = |n: f64, e: f64, radius_m: f64, inclusion: bool| FenceZone {
            shape: ZoneShape::Circle {
                center_deg: deg(&f, n, e),
                radius_m,
            },
            inclusion,
        };
        let zones = [
            circle(0.0, 0.0, 100.0, true),
            // Radius 0: contains nothing, not even its centre at home.
            circle(0.0, 0.0, 0.0, true),
            // An exclusion around home.
            circle(0.0, 0.0, 10.0, false),
            // An exclusion where the vehicle flies.
            circle(50.0, 0.0, 10.0, false),
        ];
        let mut fence = Fence::new(&zones, &f);
        assert_eq!(
            fence.drop_invalid(Vector2::zeros(), Some(Vector2::new(50.0, 0.0))),
            (2, 1)
        );
        assert!(fence.allows(Vector2::new(50.0, 0.0)));
        assert!(!fence.allows(Vector2::new(150.0, 0.0)));
    }

    #[test]
    fn a_concave_polygon_is_handled() {
        // An L shape: the notch at the top right is outside.
        let v = [
            Vector2::new(0.0, 0.0),
            Vector2::new(0.0, 20.0),
            Vector2::new(10.0, 20.0),
            Vector2::new(10.0, 10.0),
            Vector2::new(20.0, 10.0),
            Vector2::new(20.0, 0.0),
        ];
        assert!(point_in_polygon(Vector2::new(5.0, 15.0), &v));
        assert!(point_in_polygon(Vector2::new(15.0, 5.0), &v));
        assert!(!point_in_polygon(Vector2::new(15.0, 15.0), &v));
    }
}
