//! cdsp's own message types (package `cdsp_msgs`, definitions in `contract/msg/*.msg`) for what it logs
//! that no standard ROS 2 message carries: fit progress in model.mcap and rollout events in rollouts.mcap.
//! Like every type cdsp writes they are CDR with their `ros2msg` definition in the file's schema, which is
//! all rosbag2 readers (Python rosbags, Foxglove, `mcap-ros2-support`) need; `ros2 bag play` publishes them
//! only where a `cdsp_msgs` package built from those `.msg` files is installed. Optional numbers are NaN
//! when absent, as in `sensor_msgs/msg/BatteryState`.

use super::RosMessage;
use crate::cdr::{CdrError, CdrReader, CdrWriter};

/// `cdsp_msgs/msg/TrainingProgress`: one iteration of a `cdsp-learn` fit.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrainingProgress {
    /// The fit phase: `lm`, `feasible`, `step` or `metric`.
    pub phase: String,
    /// The phase's own iteration number.
    pub iteration: u32,
    /// The value the phase minimises at this iterate.
    pub objective: f64,
    /// Training velocity RMSE in scaled units (1/s).
    pub data_error: f64,
    /// Verified certificate margin, negative = certified; NaN for unconstrained iterates.
    pub constraint_margin: f64,
    /// Largest change of a network parameter in this step.
    pub step_size: f64,
    /// Trust-region radius; NaN where the phase has none.
    pub trust_radius: f64,
    /// Whether the step was kept.
    pub accepted: bool,
}

impl RosMessage for TrainingProgress {
    const TYPE_NAME: &'static str = "cdsp_msgs/msg/TrainingProgress";
    const DEFINITION: &'static str = include_str!("../../msg/TrainingProgress.msg");
    fn write_cdr(&self, w: &mut CdrWriter) {
        w.string(&self.phase);
        w.u32(self.iteration);
        for x in [
            self.objective,
            self.data_error,
            self.constraint_margin,
            self.step_size,
            self.trust_radius,
        ] {
            w.f64(x);
        }
        w.bool(self.accepted);
    }
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            phase: r.string()?,
            iteration: r.u32()?,
            objective: r.f64()?,
            data_error: r.f64()?,
            constraint_margin: r.f64()?,
            step_size: r.f64()?,
            trust_radius: r.f64()?,
            accepted: r.bool()?,
        })
    }
}

/// `cdsp_msgs/msg/ReplayEvent`: something that happened to a rollout of `cdsp-replay`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReplayEvent {
    /// `k` of `/cdsp/rollouts/<k>/position`.
    pub rollout: u32,
    /// The rollout's label: `start 3` or a task segment's name.
    pub label: String,
    /// [`ReplayEvent::PERTURBATION`] or [`ReplayEvent::DWELL`].
    pub kind: u8,
    /// The first sample after the event.
    pub sample: u32,
    /// Perturbation: when it happened; dwell: when it began (seconds on the rollout's clock).
    pub start_s: f64,
    /// Dwell: when it ended; perturbation: `start_s`.
    pub end_s: f64,
    /// Perturbation: the jump of the state; dwell: empty.
    pub delta: Vec<f64>,
}

impl ReplayEvent {
    /// `kind` of an instant jump of the state.
    pub const PERTURBATION: u8 = 0;
    /// `kind` of a pause during which the state is held.
    pub const DWELL: u8 = 1;
}

impl RosMessage for ReplayEvent {
    const TYPE_NAME: &'static str = "cdsp_msgs/msg/ReplayEvent";
    const DEFINITION: &'static str = include_str!("../../msg/ReplayEvent.msg");
    fn write_cdr(&self, w: &mut CdrWriter) {
        w.u32(self.rollout);
        w.string(&self.label);
        w.u8(self.kind);
        w.u32(self.sample);
        w.f64(self.start_s);
        w.f64(self.end_s);
        w.f64_seq(&self.delta);
    }
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            rollout: r.u32()?,
            label: r.string()?,
            kind: r.u8()?,
            sample: r.u32()?,
            start_s: r.f64()?,
            end_s: r.f64()?,
            delta: r.f64_seq()?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_round_trip_with_nan_for_absent_numbers() {
        let p = TrainingProgress {
            phase: "step".into(),
            iteration: 7,
            objective: 0.25,
            data_error: 0.5,
            constraint_margin: -1e-6,
            step_size: 1e-3,
            trust_radius: f64::NAN,
            accepted: true,
        };
        // Debug text compares NaN with NaN, which `==` does not.
        let back = TrainingProgress::from_cdr(&p.to_cdr()).unwrap();
        assert!(back.trust_radius.is_nan());
        assert_eq!(format!("{back:?}"), format!("{p:?}"));
        let e = ReplayEvent {
            rollout: 1,
            label: "left_pick".into(),
            kind: ReplayEvent::DWELL,
            sample: 82,
            start_s: 2.7,
            end_s: 3.2,
            delta: Vec::new(),
        };
        assert_eq!(ReplayEvent::from_cdr(&e.to_cdr()).unwrap(), e);
    }
}
