//! The referee's verdict on one run, as a study tabulates it: eight metrics read from the
//! run's `summary.json`, each named once here. The names are the columns of `study.csv`, the
//! words a study file's `metrics` lists, and the rows of `fleet compare`.

use fleet_protocol::results::Summary;

/// One metric of a run (a column of `study.csv`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Metric {
    /// Every robot's task done (`true`/`false`; a cell's mean is the fraction of its runs).
    AllDone,
    /// How many robots finished their task.
    Done,
    /// When the last robot that finished did (s); empty when none did.
    Makespan,
    /// The mean over the robots of the final distance to the goal (m).
    PositionErrorMean,
    /// The largest final distance to the goal (m).
    PositionErrorMax,
    /// The referee's tracking error over every tracking robot (RMS, m); empty without one.
    TrackingRms,
    /// Robot–robot contact starts.
    Collisions,
    /// The smallest clearance any robot kept to another (m); empty when never sampled.
    MinClearance,
}

impl Metric {
    /// Every metric, in the order of `study.csv`'s columns.
    pub const ALL: [Metric; 8] = [
        Metric::AllDone,
        Metric::Done,
        Metric::Makespan,
        Metric::PositionErrorMean,
        Metric::PositionErrorMax,
        Metric::TrackingRms,
        Metric::Collisions,
        Metric::MinClearance,
    ];

    /// The column's name (and the word a study file's `metrics` uses).
    pub fn name(self) -> &'static str {
        match self {
            Self::AllDone => "all_done",
            Self::Done => "done",
            Self::Makespan => "makespan_s",
            Self::PositionErrorMean => "position_error_mean_m",
            Self::PositionErrorMax => "position_error_max_m",
            Self::TrackingRms => "tracking_rms_m",
            Self::Collisions => "collisions",
            Self::MinClearance => "min_clearance_m",
        }
    }

    /// The metric named `name`, if there is one.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }

    /// How a picture labels it.
    pub fn label(self) -> &'static str {
        match self {
            Self::AllDone => "runs with every robot done (fraction)",
            Self::Done => "robots done",
            Self::Makespan => "makespan: last robot done (s)",
            Self::PositionErrorMean => "mean position error (m)",
            Self::PositionErrorMax => "max position error (m)",
            Self::TrackingRms => "tracking error RMS (m)",
            Self::Collisions => "collisions",
            Self::MinClearance => "smallest clearance (m)",
        }
    }

    /// Whether a smaller value is the better one (for a comparison's wording).
    pub fn lower_is_better(self) -> bool {
        !matches!(self, Self::AllDone | Self::Done | Self::MinClearance)
    }

    /// Whether it is a count or a yes/no, written without a fraction.
    pub fn is_whole(self) -> bool {
        matches!(self, Self::AllDone | Self::Done | Self::Collisions)
    }

    /// Its value for the run `s` summarises (`all_done` as 1 or 0); None when it does not
    /// apply (no robot done, no tracking robot, no clearance sampled).
    pub fn of(self, s: &Summary) -> Option<f64> {
        let robots = &s.per_robot;
        let finite = |v: f64| v.is_finite().then_some(v);
        match self {
            Self::AllDone => Some(if s.all_done { 1.0 } else { 0.0 }),
            Self::Done => Some(robots.iter().filter(|r| r.done).count() as f64),
            Self::Makespan => robots
                .iter()
                .filter_map(|r| r.done_at_s)
                .reduce(f64::max)
                .and_then(finite),
            Self::PositionErrorMean => (!robots.is_empty())
                .then(|| {
                    robots.iter().map(|r| r.position_error_m).sum::<f64>() / robots.len() as f64
                })
                .and_then(finite),
            Self::PositionErrorMax => robots
                .iter()
                .map(|r| r.position_error_m)
                .reduce(f64::max)
                .and_then(finite),
            Self::TrackingRms => s.tracking_rms_m.and_then(finite),
            Self::Collisions => Some(s.collisions as f64),
            Self::MinClearance => robots
                .iter()
                .filter_map(|r| r.min_clearance_m)
                .filter(|v| v.is_finite())
                .reduce(f64::min),
        }
    }

    /// The value as a table writes it: `true`/`false` for `all_done`, whole numbers without a
    /// fraction, other numbers in their shortest exact form (the same bits give the same
    /// text); empty when the metric does not apply.
    pub fn format(self, value: Option<f64>) -> String {
        match value {
            None => String::new(),
            Some(v) if self == Self::AllDone => (v != 0.0).to_string(),
            Some(v) if self.is_whole() => format!("{}", v as i64),
            Some(v) => format!("{v}"),
        }
    }
}

/// The names of every metric, for messages ("one of all_done, done, …").
pub fn names() -> String {
    Metric::ALL.map(Metric::name).join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(robots: &[(bool, Option<f64>, f64, Option<f64>)]) -> Summary {
        let per_robot: Vec<String> = robots
            .iter()
            .enumerate()
            .map(|(i, (done, at, err, clearance))| {
                let opt = |v: &Option<f64>| v.map_or("null".to_owned(), |v| v.to_string());
                format!(
                    r#"{{"id":{i},"task":"park","start":[0,0,0],"goal":[0,0,0],
                    "final":[0,0,0],"position_error_m":{err},"heading_error_rad":0,
                    "done":{done},"done_at_s":{},"collisions":0,"min_clearance_m":{},
                    "group":"fleet"}}"#,
                    opt(at),
                    opt(clearance)
                )
            })
            .collect();
        let p = r#"{"p50":1,"p99":2,"max":3}"#;
        let text = format!(
            r#"{{"scenario":"s","robots":{n},"mode":"lockstep","physics_hz":200,
            "control_hz":50,"ticks":10,"sim_time_s":0.2,"wall_time_s":0.1,
            "realtime_factor":2,"deadline_misses":0,"sim_overruns":0,"watchdog_stops":0,
            "commands_rejected":0,"commands_clamped":0,
            "samples_ignored":{{"schema":0,"robot_count":0,"tick":0,"epoch":0}},
            "swaps":[],"round_trip_us":{p},"tick_jitter_us":{p},"collisions":3,
            "all_done":{all},"ended_by":"all-done","per_robot":[{robots}]}}"#,
            n = robots.len(),
            all = robots.iter().all(|r| r.0),
            robots = per_robot.join(",")
        );
        Summary::from_json(&text).unwrap()
    }

    #[test]
    fn each_metric_reads_its_own_field() {
        let s = summary(&[
            (true, Some(4.5), 0.02, Some(0.8)),
            (true, Some(6.25), 0.04, Some(0.5)),
            (false, None, 3.0, None),
        ]);
        let of = |m: Metric| m.of(&s);
        assert_eq!(of(Metric::AllDone), Some(0.0));
        assert_eq!(of(Metric::Done), Some(2.0));
        assert_eq!(of(Metric::Makespan), Some(6.25));
        assert_eq!(
            of(Metric::PositionErrorMean),
            Some((0.02 + 0.04 + 3.0) / 3.0)
        );
        assert_eq!(of(Metric::PositionErrorMax), Some(3.0));
        assert_eq!(of(Metric::TrackingRms), None, "no tracking robot");
        assert_eq!(of(Metric::Collisions), Some(3.0));
        assert_eq!(of(Metric::MinClearance), Some(0.5));
    }

    #[test]
    fn a_run_where_no_robot_finished_has_no_makespan() {
        let s = summary(&[(false, None, 1.0, None)]);
        assert_eq!(Metric::Makespan.of(&s), None);
        assert_eq!(Metric::MinClearance.of(&s), None);
        assert_eq!(Metric::Makespan.format(None), "");
    }

    #[test]
    fn values_are_written_plainly_and_exactly() {
        assert_eq!(Metric::AllDone.format(Some(1.0)), "true");
        assert_eq!(Metric::AllDone.format(Some(0.0)), "false");
        assert_eq!(Metric::Done.format(Some(36.0)), "36");
        assert_eq!(Metric::Makespan.format(Some(27.2)), "27.2");
        let x = 0.049_973_412_345_678_9;
        assert_eq!(
            Metric::PositionErrorMax.format(Some(x)).parse::<f64>(),
            Ok(x)
        );
    }

    #[test]
    fn names_round_trip_and_are_unique() {
        for m in Metric::ALL {
            assert_eq!(Metric::from_name(m.name()), Some(m));
        }
        assert_eq!(Metric::from_name("makespan"), None);
        let mut names: Vec<_> = Metric::ALL.map(Metric::name).to_vec();
        names.dedup();
        assert_eq!(names.len(), Metric::ALL.len());
    }
}
