//! One link's stream schedule: the interval of each registered stream and when it is next
//! due, on simulation time.

use super::{STREAMS, Stream};

/// One link's schedule: the interval of each stream and when it is next due (sim time),
/// indexed as [`STREAMS`].
#[derive(Clone, Debug)]
pub struct Schedule {
    interval_s: Vec<Option<f64>>,
    next_due_s: Vec<f64>,
    /// The earliest `next_due_s` of a stream that is on (infinite when none is): most steps
    /// come before it and need not look at each stream.
    earliest_due_s: f64,
}

/// The interval of a rate, s (None = off).
fn interval_of(hz: f64) -> Option<f64> {
    (hz > 0.0).then(|| 1.0 / hz)
}

impl Default for Schedule {
    fn default() -> Self {
        let mut s = Schedule {
            interval_s: STREAMS
                .iter()
                .map(|s| interval_of(s.default_hz.unwrap_or(0.0)))
                .collect(),
            next_due_s: vec![0.0; STREAMS.len()],
            earliest_due_s: 0.0,
        };
        s.find_earliest();
        s
    }
}

impl Schedule {
    /// A schedule with every stream off: replies and events only (the web view's link).
    pub fn silent() -> Schedule {
        let mut s = Schedule::default();
        s.interval_s.iter_mut().for_each(|iv| *iv = None);
        s.find_earliest();
        s
    }

    /// Sets stream `index` to `interval_s` (None = off), due at once.
    pub fn set_interval(&mut self, index: usize, interval_s: Option<f64>, now_s: f64) {
        self.interval_s[index] = interval_s;
        self.next_due_s[index] = now_s;
        self.find_earliest();
    }

    fn find_earliest(&mut self) {
        self.earliest_due_s = self
            .interval_s
            .iter()
            .zip(&self.next_due_s)
            .filter(|(iv, _)| iv.is_some())
            .fold(f64::INFINITY, |t, (_, &due)| t.min(due));
    }

    /// Resets stream `index` to its default rate.
    pub fn set_default(&mut self, index: usize, now_s: f64) {
        let hz = STREAMS[index].default_hz.unwrap_or(0.0);
        self.set_interval(index, interval_of(hz), now_s);
    }

    /// The interval of stream `index`, s (None = off).
    pub fn interval(&self, index: usize) -> Option<f64> {
        self.interval_s[index]
    }

    /// Calls `f` with every stream due at `now_s` and reschedules it. A stream that fell
    /// behind by more than one interval is not bursted: it resumes from now.
    pub fn due(&mut self, now_s: f64, mut f: impl FnMut(&'static Stream)) {
        if now_s + 1e-9 < self.earliest_due_s {
            return;
        }
        for (i, s) in STREAMS.iter().enumerate() {
            let Some(iv) = self.interval_s[i] else {
                continue;
            };
            if now_s + 1e-9 >= self.next_due_s[i] {
                f(s);
                let next = self.next_due_s[i] + iv;
                self.next_due_s[i] = if next <= now_s { now_s + iv } else { next };
            }
        }
        self.find_earliest();
    }
}

#[cfg(test)]
mod tests {
    use super::super::stream_index;
    use super::*;
    use crate::mavlink::dialect::mavlink_core::MessageData;
    use crate::mavlink::dialect::{
        ATTITUDE_DATA, GLOBAL_POSITION_INT_DATA, HEARTBEAT_DATA, HOME_POSITION_DATA, ODOMETRY_DATA,
    };

    #[test]
    fn default_schedule_sends_each_stream_at_its_rate() {
        let mut s = Schedule::default();
        let mut counts = std::collections::HashMap::new();
        for k in 0..10_000 {
            s.due(k as f64 * 1e-3, |st| *counts.entry(st.id).or_insert(0) += 1);
        }
        assert_eq!(counts[&HEARTBEAT_DATA::ID], 10);
        assert_eq!(counts[&ATTITUDE_DATA::ID], 500);
        assert_eq!(counts[&GLOBAL_POSITION_INT_DATA::ID], 300);
        assert_eq!(counts[&HOME_POSITION_DATA::ID], 5);
        assert!(!counts.contains_key(&ODOMETRY_DATA::ID));
    }

    /// Every stream checked at every call, as the schedule would do without its earliest
    /// due time: what it must agree with.
    struct EveryStream {
        interval_s: Vec<Option<f64>>,
        next_due_s: Vec<f64>,
    }

    impl EveryStream {
        fn due(&mut self, now_s: f64, out: &mut Vec<u32>) {
            for (i, s) in STREAMS.iter().enumerate() {
                if let Some(iv) = self.interval_s[i]
                    && now_s + 1e-9 >= self.next_due_s[i]
                {
                    out.push(s.id);
                    let next = self.next_due_s[i] + iv;
                    self.next_due_s[i] = if next <= now_s { now_s + iv } else { next };
                }
            }
        }
    }

    #[test]
    fn the_schedule_sends_what_checking_every_stream_at_every_step_would() {
        let mut s = Schedule::default();
        let mut every = EveryStream {
            interval_s: s.interval_s.clone(),
            next_due_s: s.next_due_s.clone(),
        };
        // Rates changed now and then, streams turned off and on, and some steps skipped.
        let mut rng = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            rng
        };
        let (mut got, mut want) = (Vec::new(), Vec::new());
        let mut sent = 0;
        let mut k = 0u64;
        while k < 200_000 {
            let now = k as f64 * 1e-3;
            if next() % 500 == 0 {
                let i = (next() % STREAMS.len() as u64) as usize;
                let iv = match next() % 4 {
                    0 => None,
                    r => Some(1e-3 * (next() % 2000 + 1) as f64 / r as f64),
                };
                s.set_interval(i, iv, now);
                every.interval_s[i] = iv;
                every.next_due_s[i] = now;
            }
            s.due(now, |st| got.push(st.id));
            every.due(now, &mut want);
            assert_eq!(got, want, "at {now} s");
            sent += got.len();
            got.clear();
            want.clear();
            k += 1 + next() % 3;
        }
        assert!(sent > 10_000, "{sent}");
    }

    #[test]
    fn a_changed_interval_takes_effect_and_off_stops_it() {
        let attitude = ATTITUDE_DATA::ID;
        let mut s = Schedule::default();
        let i = stream_index(attitude).unwrap_or_default();
        s.set_interval(i, Some(0.1), 0.0);
        let mut n = 0;
        for k in 0..10_000 {
            s.due(k as f64 * 1e-3, |st| n += usize::from(st.id == attitude));
        }
        assert_eq!(n, 100);
        s.set_interval(i, None, 10.0);
        let mut n = 0;
        for k in 10_000..11_000 {
            s.due(k as f64 * 1e-3, |st| n += usize::from(st.id == attitude));
        }
        assert_eq!(n, 0);
    }
}
