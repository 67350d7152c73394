//! Geodetic positions and the local NED frame around home.
//!
//! An azimuthal equidistant projection on a spherical Earth, accurate to centimetres within
//! tens of kilometres of home, which is all a multicopter flight needs.

use nalgebra::Vector3;

/// Mean Earth radius, m.
const EARTH_RADIUS_M: f64 = 6_371_000.0;

/// A point on the Earth: latitude and longitude in degrees, altitude above mean sea level in m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeoPoint {
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Altitude above mean sea level, m.
    pub alt_amsl_m: f64,
}

impl From<GeoPoint> for crate::sensors::Home {
    fn from(p: GeoPoint) -> crate::sensors::Home {
        crate::sensors::Home {
            lat_deg: p.lat_deg,
            lon_deg: p.lon_deg,
            alt_amsl_m: p.alt_amsl_m,
        }
    }
}

impl GeoPoint {
    /// True when every coordinate is finite and latitude/longitude are in range.
    pub fn is_valid(&self) -> bool {
        self.lat_deg.is_finite()
            && self.lon_deg.is_finite()
            && self.alt_amsl_m.is_finite()
            && self.lat_deg.abs() <= 90.0
            && self.lon_deg.abs() <= 180.0
    }
}

/// The default home: PX4 SITL's, beside Zurich, heading north (the `--home` default).
pub const DEFAULT_HOME: GeoPoint = GeoPoint {
    lat_deg: crate::sensors::Home::PX4_SITL.lat_deg,
    lon_deg: crate::sensors::Home::PX4_SITL.lon_deg,
    alt_amsl_m: crate::sensors::Home::PX4_SITL.alt_amsl_m,
};

/// The local frame: NED metres around a reference point on the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalFrame {
    /// The origin.
    pub origin: GeoPoint,
}

impl LocalFrame {
    /// NED offset of `p` from the origin, m (down = origin altitude − altitude).
    pub fn to_ned(&self, p: &GeoPoint) -> Vector3<f64> {
        let (lat0, lon0) = (
            self.origin.lat_deg.to_radians(),
            self.origin.lon_deg.to_radians(),
        );
        let (lat, lon) = (p.lat_deg.to_radians(), p.lon_deg.to_radians());
        let (sin_lat0, cos_lat0) = lat0.sin_cos();
        let (sin_lat, cos_lat) = lat.sin_cos();
        let dlon = lon - lon0;
        let cos_c = (sin_lat0 * sin_lat + cos_lat0 * cos_lat * dlon.cos()).clamp(-1.0, 1.0);
        let c = cos_c.acos();
        let k = if c.abs() < 1e-12 { 1.0 } else { c / c.sin() };
        let north = k * (cos_lat0 * sin_lat - sin_lat0 * cos_lat * dlon.cos()) * EARTH_RADIUS_M;
        let east = k * cos_lat * dlon.sin() * EARTH_RADIUS_M;
        Vector3::new(north, east, self.origin.alt_amsl_m - p.alt_amsl_m)
    }

    /// The point at NED offset `ned` from the origin.
    pub fn to_geo(&self, ned: &Vector3<f64>) -> GeoPoint {
        let (lat0, lon0) = (
            self.origin.lat_deg.to_radians(),
            self.origin.lon_deg.to_radians(),
        );
        let (x, y) = (ned.x / EARTH_RADIUS_M, ned.y / EARTH_RADIUS_M);
        let c = (x * x + y * y).sqrt();
        let (lat, lon) = if c < 1e-15 {
            // The origin itself, exactly: through radians and back it would move by 1e-14°.
            return GeoPoint {
                alt_amsl_m: self.origin.alt_amsl_m - ned.z,
                ..self.origin
            };
        } else {
            let (sin_c, cos_c) = c.sin_cos();
            let (sin_lat0, cos_lat0) = lat0.sin_cos();
            let lat = (cos_c * sin_lat0 + x * sin_c * cos_lat0 / c).asin();
            let lon = lon0 + (y * sin_c).atan2(c * cos_lat0 * cos_c - x * sin_lat0 * sin_c);
            (lat, lon)
        };
        GeoPoint {
            lat_deg: lat.to_degrees(),
            lon_deg: (lon.to_degrees() + 540.0).rem_euclid(360.0) - 180.0,
            alt_amsl_m: self.origin.alt_amsl_m - ned.z,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn zurich() -> LocalFrame {
        LocalFrame {
            origin: DEFAULT_HOME,
        }
    }

    #[test]
    fn local_offsets_round_trip_through_lat_lon() {
        let f = zurich();
        for ned in [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(50.0, 0.0, -10.0),
            Vector3::new(-1234.5, 987.25, -60.0),
            Vector3::new(20_000.0, -15_000.0, 3.0),
        ] {
            let back = f.to_ned(&f.to_geo(&ned));
            assert!((back - ned).norm() < 1e-6, "{ned:?} -> {back:?}");
        }
    }

    #[test]
    fn a_degree_of_latitude_is_about_111_km_north() {
        let f = zurich();
        let mut p = f.origin;
        p.lat_deg += 1.0;
        let ned = f.to_ned(&p);
        assert!((ned.x - 111_195.0).abs() < 10.0 && ned.y.abs() < 1e-6);
    }
}
