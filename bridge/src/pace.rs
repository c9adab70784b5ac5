//! Real-time pacing, and the honest report of it.
//!
//! With `--realtime` the kernel thread sleeps at a tick boundary when simulated time is ahead
//! of wall time, and runs flat out when it is behind (so it catches up when it can). The lag
//! is wall time minus simulated time since the run started, never negative. Once a (wall)
//! second [`Pace::sample`] measures the real-time factor over that second and decides whether
//! the lag is *growing*: the first time the lag passes [`WARN_LAG_S`], and then every
//! [`WARN_EVERY_S`] while it has grown by at least [`WARN_LAG_S`] since the last warning, it
//! returns a [`LagEvent::Behind`] (the bridge prints it, sends it to `/rosout`, and
//! `/diagnostics` turns to WARN). When the lag falls back below [`CAUGHT_UP_S`] it says so once.
//! A scenario that cannot keep up is therefore never a silent drift.

use std::time::Duration;

/// Lag from which the bridge warns [s].
pub const WARN_LAG_S: f64 = 0.1;
/// Least wall time between two warnings while the lag keeps growing [s].
pub const WARN_EVERY_S: f64 = 10.0;
/// Lag below which a run that was behind counts as caught up [s].
pub const CAUGHT_UP_S: f64 = 0.01;
/// Longest sleep at a tick boundary [s] (commands and stops are looked at after it).
const MAX_SLEEP_S: f64 = 0.02;
/// Ahead by less than this, the kernel does not sleep [s].
const MIN_SLEEP_S: f64 = 0.001;

/// What [`Pace::sample`] has to say.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LagEvent {
    /// The lag is growing: `lag_s` now, growing by `growth` seconds per wall second over the
    /// last second (= 1 − real-time factor), real-time factor `rtf` over that second.
    Behind { lag_s: f64, rtf: f64, growth: f64 },
    /// The lag fell back below [`CAUGHT_UP_S`]; `max_lag_s` is the largest it was.
    CaughtUp { max_lag_s: f64 },
}

impl std::fmt::Display for LagEvent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            LagEvent::Behind { lag_s, rtf, growth } => write!(
                f,
                "falling behind real time: lag {lag_s:.3} s, growing {growth:.3} s per second \
                 (real-time factor {rtf:.3} over the last second); this scenario cannot keep up"
            ),
            LagEvent::CaughtUp { max_lag_s } => {
                write!(f, "caught up with real time again (the lag was at most {max_lag_s:.3} s)")
            }
        }
    }
}

/// Pacing state of one run. Times are seconds since the run started (wall) and simulated
/// seconds (sim).
#[derive(Clone, Debug)]
pub struct Pace {
    realtime: bool,
    /// Wall − sim at the last tick, ≥ 0 (only with real time).
    pub lag_s: f64,
    pub max_lag_s: f64,
    /// Real-time factor over the last sampled second.
    pub rtf_recent: f64,
    /// d(lag)/d(wall) over the last sampled second.
    pub lag_growth: f64,
    /// (wall, sim, lag) at the last sample.
    last: Option<(f64, f64, f64)>,
    warned_lag_s: Option<f64>,
    last_warn_wall_s: f64,
}

impl Pace {
    pub fn new(realtime: bool) -> Pace {
        Pace {
            realtime,
            lag_s: 0.0,
            max_lag_s: 0.0,
            rtf_recent: f64::NAN,
            lag_growth: 0.0,
            // The run starts at wall 0, sim 0, lag 0: the first sample covers the first second.
            last: Some((0.0, 0.0, 0.0)),
            warned_lag_s: None,
            last_warn_wall_s: f64::NEG_INFINITY,
        }
    }

    pub fn realtime(&self) -> bool {
        self.realtime
    }

    /// At a tick boundary: updates the lag; returns how long to sleep to stay on real time.
    pub fn tick(&mut self, wall_s: f64, sim_s: f64) -> Option<Duration> {
        if !self.realtime {
            return None;
        }
        let ahead = sim_s - wall_s;
        self.lag_s = (-ahead).max(0.0);
        self.max_lag_s = self.max_lag_s.max(self.lag_s);
        (ahead > MIN_SLEEP_S).then(|| Duration::from_secs_f64(ahead.min(MAX_SLEEP_S)))
    }

    /// Real-time factor of the whole run so far.
    pub fn rtf_total(wall_s: f64, sim_s: f64) -> f64 {
        sim_s / wall_s.max(1e-9)
    }

    /// Once a wall second (or so): the real-time factor since the last sample, and whether the
    /// lag grew enough to warn (or recovered).
    pub fn sample(&mut self, wall_s: f64, sim_s: f64) -> Option<LagEvent> {
        let lag = if self.realtime { (wall_s - sim_s).max(0.0) } else { 0.0 };
        if let Some((w0, s0, lag0)) = self.last {
            let dw = wall_s - w0;
            if dw > 0.0 {
                self.rtf_recent = (sim_s - s0) / dw;
                self.lag_growth = (lag - lag0) / dw;
            }
        }
        self.last = Some((wall_s, sim_s, lag));
        if !self.realtime {
            return None;
        }
        self.lag_s = lag;
        self.max_lag_s = self.max_lag_s.max(lag);
        match self.warned_lag_s {
            Some(_) if lag < CAUGHT_UP_S => {
                self.warned_lag_s = None;
                Some(LagEvent::CaughtUp { max_lag_s: self.max_lag_s })
            }
            None if lag >= WARN_LAG_S => self.warn(wall_s, lag),
            Some(w) if lag >= w + WARN_LAG_S && wall_s - self.last_warn_wall_s >= WARN_EVERY_S => {
                self.warn(wall_s, lag)
            }
            _ => None,
        }
    }

    fn warn(&mut self, wall_s: f64, lag: f64) -> Option<LagEvent> {
        self.warned_lag_s = Some(lag);
        self.last_warn_wall_s = wall_s;
        Some(LagEvent::Behind { lag_s: lag, rtf: self.rtf_recent, growth: self.lag_growth })
    }

    /// Is the run behind real time by more than [`WARN_LAG_S`] (what `/diagnostics` calls WARN)?
    pub fn behind(&self) -> bool {
        self.realtime && self.lag_s >= WARN_LAG_S
    }

    /// One line: "real-time factor 0.52 (last second 0.50), lag 3.2 s, growing 0.48 s/s".
    pub fn describe(&self, wall_s: f64, sim_s: f64) -> String {
        let mut s = format!("real-time factor {:.3}", Pace::rtf_total(wall_s, sim_s));
        if self.rtf_recent.is_finite() {
            s += &format!(" (last second {:.3})", self.rtf_recent);
        }
        if self.realtime {
            s += &format!(", lag {:.3} s", self.lag_s);
            if self.lag_s >= WARN_LAG_S && self.lag_growth > 0.0 {
                s += &format!(", growing {:.3} s/s: BEHIND real time", self.lag_growth);
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run whose kernel does `rtf` simulated seconds per wall second, sampled each second.
    fn drive(p: &mut Pace, rtf: f64, from_s: f64, seconds: u32, sim0: f64) -> (Vec<(f64, LagEvent)>, f64) {
        let mut events = Vec::new();
        let mut sim = sim0;
        for k in 1..=seconds {
            let wall = from_s + k as f64;
            sim += rtf;
            p.tick(wall, sim);
            if let Some(e) = p.sample(wall, sim) {
                events.push((wall, e));
            }
        }
        (events, sim)
    }

    #[test]
    fn a_scenario_at_half_real_time_warns_and_keeps_warning_while_the_lag_grows() {
        let mut p = Pace::new(true);
        let (ev, _) = drive(&mut p, 0.5, 0.0, 60, 0.0);
        assert!(matches!(ev[0].1, LagEvent::Behind { rtf, .. } if (rtf - 0.5).abs() < 1e-9), "{:?}", ev[0]);
        // First warning as soon as the lag passed 0.1 s (after 1 s: lag 0.5 s), then every 10 s.
        let walls: Vec<f64> = ev.iter().map(|e| e.0).collect();
        assert_eq!(walls, vec![1.0, 11.0, 21.0, 31.0, 41.0, 51.0]);
        match ev[1].1 {
            LagEvent::Behind { lag_s, rtf, growth } => {
                assert!((lag_s - 5.5).abs() < 1e-9 && (rtf - 0.5).abs() < 1e-9 && (growth - 0.5).abs() < 1e-9)
            }
            e => panic!("{e:?}"),
        }
        assert!(p.behind());
        assert!(p.describe(60.0, 30.0).contains("BEHIND"), "{}", p.describe(60.0, 30.0));
    }

    #[test]
    fn a_steady_lag_is_not_repeated_and_catching_up_is_said_once() {
        let mut p = Pace::new(true);
        let (ev, sim) = drive(&mut p, 0.8, 0.0, 1, 0.0);
        assert_eq!(ev.len(), 1, "lag 0.2 s after a second at 0.8");
        // Holding real time with a constant lag: no more warnings.
        let (ev, sim) = drive(&mut p, 1.0, 1.0, 30, sim);
        assert!(ev.is_empty(), "{ev:?}");
        // Faster than real time (catching up): one CaughtUp, no warnings.
        let (ev, _) = drive(&mut p, 1.1, 31.0, 5, sim);
        assert_eq!(ev.len(), 1, "{ev:?}");
        assert!(matches!(ev[0].1, LagEvent::CaughtUp { max_lag_s } if (max_lag_s - 0.2).abs() < 1e-9));
        assert!(!p.behind());
    }

    #[test]
    fn keeping_up_never_warns_and_free_running_has_no_lag() {
        let mut p = Pace::new(true);
        assert!(drive(&mut p, 1.0, 0.0, 100, 0.0).0.is_empty());
        // Ahead of the clock: sleep, at most 20 ms.
        assert_eq!(p.tick(1.0, 1.5), Some(Duration::from_millis(20)));
        assert_eq!(p.tick(1.0, 1.0005), None);
        let mut f = Pace::new(false);
        assert!(drive(&mut f, 0.1, 0.0, 100, 0.0).0.is_empty());
        assert_eq!(f.lag_s, 0.0);
        assert_eq!(f.tick(10.0, 0.0), None);
        assert!((f.rtf_recent - 0.1).abs() < 1e-9);
        assert!(!f.describe(10.0, 1.0).contains("lag"));
    }
}
